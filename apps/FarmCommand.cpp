// dsm farm: a bake cut into farm jobs (pipeline/Farm.h): a Slurm job array and a stitch job per
// frame, their scripts printed (--dry-run), or shell commands for other farm managers (--jobs).

#include "apps/Command.h"
#include "apps/Console.h"
#include "core/Strings.h"
#include "pipeline/Farm.h"
#include "pipeline/OutputPath.h"
#include "scene/SceneFile.h"

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>

namespace dsm::cli {

namespace {

struct FarmArgs
{
    FarmOptions options;
    std::string jobs, sbatchArgs;
    bool slurm = false, dryRun = false;
};

// This command as a shell line anyone can paste again, from this folder, to submit what is
// missing: the binary the jobs run, and --slurm for a --dry-run (whose scripts it prints).
std::string commandLine(int argc, char** argv, const std::string& dsm)
{
    std::string line;
    for (int i = 0; i < argc; ++i) {
        std::string a = i == 0 ? dsm : std::string(argv[i]) == "--dry-run" ? std::string("--slurm") : argv[i];
        const bool plain = !a.empty() && a.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                                             "0123456789-_./=:,+") == std::string::npos;
        std::string word = "'";
        for (const char c : a) {
            word += c == '\'' ? std::string("'\\''") : std::string(1, c);
        }
        line += (i ? " " : "") + (plain ? a : word + "'");
    }
    return "cd '" + std::filesystem::current_path().string() + "' && " + line;
}

int runFarmCommand(FarmArgs& a, int argc, char** argv)
{
    FarmOptions& o = a.options;
    if (int(a.slurm) + int(a.dryRun) + int(!a.jobs.empty()) != 1) {
        DSM_USAGE("dsm farm needs one of --slurm, --dry-run or --jobs FILE");
    }
    o.mode = a.slurm ? FarmOptions::Mode::Slurm : a.dryRun ? FarmOptions::Mode::DryRun : FarmOptions::Mode::Jobs;
    o.jobsFile = a.jobs;
    std::istringstream words(a.sbatchArgs);
    for (std::string w; words >> w;) {
        o.sbatchArgs.push_back(w);
    }
    std::error_code ec;
    o.dsm = std::filesystem::read_symlink("/proc/self/exe", ec).string();
    if (ec || o.dsm.empty()) {
        o.dsm = std::filesystem::absolute(argv[0]).string();
    }
    o.commandLine = commandLine(argc, argv, o.dsm);
    if (!o.jobsFile.empty()) {
        checkOutputPath(o.jobsFile, {".sh", ".txt", ".jobs"}, "job lists");
    }
    // The maps' folder, now rather than in every task; a dry run writes nothing, so only the
    // name is checked then (the folder may be made before the real run).
    const std::string firstMap =
        o.frames.empty() ? o.output : substituteFrame(o.output, parseFrameRange(o.frames).first);
    if (o.mode == FarmOptions::Mode::DryRun) {
        if (lowerExtension(firstMap) != ".dtex") {
            DSM_USAGE("-o " << firstMap << ": maps are written as .dtex files");
        }
    } else {
        checkOutputPath(firstMap, {".dtex"}, "maps");
    }
    return runFarm(o, std::cout, [](const std::string& line) {
        std::fprintf(stderr, "dsm farm: %s\n", line.c_str());
    });
}

} // namespace

Command addFarmCommand(CLI::App& app, int argc, char** argv)
{
    auto a = std::make_shared<FarmArgs>();
    FarmOptions& o = a->options;
    CLI::App* cmd = app.add_subcommand(
        "farm", "Cut a bake into jobs for a farm: Slurm job arrays, or shell commands (docs/FARM.md)");
    cmd->add_option("scene", o.scene, "scene file, on a file system every node shares")->required();
    cmd->add_option("-o,--output", o.output, "the map ($F or $F4 in it for several frames)")->required();
    cmd->add_option("--frames", o.frames, "A-B[:STEP] or A: the frames to bake");
    cmd->add_option("--regions", o.regions, "N: parts per frame, stitched by a job of their own")
        ->capture_default_str()
        ->check(CLI::Range(1, 65536));
    cmd->add_option("--threads", o.threads, "threads per task (0: the CPUs Slurm gives the task, or all)")
        ->check(CLI::Range(0, 1024));
    cmd->add_flag("--slurm", a->slurm, "submit a Slurm job array and a stitch job per frame (sbatch)");
    cmd->add_option("--partition", o.partition, "the Slurm partition");
    cmd->add_option("--sbatch-args", a->sbatchArgs, "more sbatch options for every job, e.g. \"--mem=8G\"");
    cmd->add_flag("--dry-run", a->dryRun, "print the batch scripts and sbatch commands, submit nothing");
    cmd->add_option("--jobs", a->jobs, "write one shell command per line (bakes, then stitches) to this file");
    return {cmd, [a, argc, argv] { return runFarmCommand(*a, argc, argv); }};
}

} // namespace dsm::cli
