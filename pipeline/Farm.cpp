#include "pipeline/Farm.h"

#include "bake/Bake.h"
#include "core/Error.h"
#include "core/Strings.h"
#include "io/TemporaryFile.h"
#include "scene/SceneFile.h"

#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

namespace dsm {

namespace fs = std::filesystem;

namespace {

// @a text as one shell word: in single quotes, a quote inside as '\''.
std::string quoted(const std::string& text)
{
    std::string out = "'";
    for (const char c : text) {
        out += c == '\'' ? std::string("'\\''") : std::string(1, c);
    }
    return out + "'";
}

std::string absolute(const std::string& path) { return fs::absolute(fs::path(path)).lexically_normal().string(); }

// "map.0001.dtex" -> "map.0001.part2of4.dtex"
std::string partPath(const std::string& map, int part, int parts)
{
    const fs::path p(map);
    return (p.parent_path() / (p.stem().string() + ".part" + std::to_string(part) + "of" + std::to_string(parts) +
                               p.extension().string()))
        .string();
}

// The farm's folder for scripts and logs: the map's name without its frame or extension.
std::string farmFolder(const std::string& output)
{
    const fs::path p(output);
    std::string name = p.stem().string(), clean;
    for (std::size_t i = 0; i < name.size(); ++i) {
        if (name[i] == '$' && i + 1 < name.size() && name[i + 1] == 'F') {
            i += (i + 2 < name.size() && name[i + 2] >= '2' && name[i + 2] <= '9') ? 2 : 1;
            continue;
        }
        clean += name[i];
    }
    while (!clean.empty() && (clean.back() == '.' || clean.back() == '_' || clean.back() == '-')) {
        clean.pop_back();
    }
    return (p.parent_path() / ((clean.empty() ? "map" : clean) + ".farm")).string();
}

std::string frameLabel(const std::optional<int>& frame) { return frame ? std::to_string(*frame) : "map"; }

// Runs @a command in a shell; its standard output and error together, and its exit status.
int runCommand(const std::string& command, std::string& output)
{
    FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
    if (!pipe) {
        DSM_THROW(IoError, "cannot run " << command);
    }
    char buffer[4096];
    std::size_t n = 0;
    while ((n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) {
        output.append(buffer, n);
    }
    const int status = ::pclose(pipe);
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

void writeFile(const std::string& path, const std::string& text, bool executable)
{
    const std::string temporary = temporaryPathFor(path);
    {
        std::ofstream out(temporary, std::ios::binary);
        out << text;
        if (!out.flush()) {
            std::remove(temporary.c_str());
            DSM_THROW(IoError, "cannot write " << path);
        }
    }
    if (executable) {
        fs::permissions(temporary, fs::perms::owner_exec | fs::perms::group_exec | fs::perms::others_exec,
                        fs::perm_options::add);
    }
    renameIntoPlace(temporary, path);
}

// The Slurm array of the plan's tasks: one `case` branch per array index.
std::string arrayScript(const FarmOptions& o, const FarmPlan& plan)
{
    std::ostringstream os;
    os << "#!/bin/bash\n"
       << "# dsm farm: " << plan.tasks.size() << " bake tasks of " << absolute(o.output) << "\n"
       << "#SBATCH --job-name=dsm-bake\n"
       << "#SBATCH --output=" << plan.folder << "/bake-%A_%a.log\n"
       << "#SBATCH --array=0-" << plan.tasks.size() - 1 << "\n";
    if (o.threads > 0) {
        os << "#SBATCH --cpus-per-task=" << o.threads << "\n";
    }
    os << "set -eu\ncase \"$SLURM_ARRAY_TASK_ID\" in\n";
    for (std::size_t i = 0; i < plan.tasks.size(); ++i) {
        os << i << ") exec " << bakeCommand(o, plan.tasks[i], "\"${SLURM_CPUS_PER_TASK:-0}\"") << " ;;\n";
    }
    os << "*) echo \"dsm farm: this array has no task $SLURM_ARRAY_TASK_ID\" >&2; exit 1 ;;\nesac\n";
    return os.str();
}

// One frame's stitch: refuses, with a readable log, when a part is missing (its task failed).
std::string stitchScript(const FarmOptions& o, const FarmPlan& plan, const FarmFrame& frame, const std::string& arrayJob)
{
    std::ostringstream os;
    os << "#!/bin/bash\n"
       << "# dsm farm: stitches frame " << frameLabel(frame.frame) << "'s " << frame.parts.size() << " parts into "
       << frame.map << "\n"
       << "#SBATCH --job-name=dsm-stitch\n"
       << "#SBATCH --output=" << plan.folder << "/stitch-" << frameLabel(frame.frame) << "-%j.log\n"
       << "set -u\nmissing=\"\"\n"
       << "for part in";
    for (const std::string& p : frame.parts) {
        os << " " << quoted(p);
    }
    os << "; do\n  [ -e \"$part\" ] || missing=\"$missing $part\"\ndone\n"
       << "if [ -n \"$missing\" ]; then\n"
       << "  echo \"dsm farm: frame " << frameLabel(frame.frame)
       << " cannot be stitched: these parts were not baked (their tasks failed):$missing\" >&2\n";
    for (const int t : frame.pendingTasks) {
        os << "  echo \"dsm farm:   part " << plan.tasks[static_cast<std::size_t>(t)].part << ": task " << t
           << ", log " << plan.folder << "/bake-" << arrayJob << "_" << t << ".log\" >&2\n";
    }
    os << "  echo \"dsm farm: to bake and stitch only what is missing, run the same command again:\" >&2\n"
       << "  echo " << quoted("  " + o.commandLine) << " >&2\n"
       << "  exit 1\nfi\n"
       << "exec " << stitchCommand(o, frame) << "\n";
    return os.str();
}

std::vector<std::string> sbatchOptions(const FarmOptions& o)
{
    std::vector<std::string> args;
    if (!o.partition.empty()) {
        args.push_back("--partition=" + o.partition);
    }
    args.insert(args.end(), o.sbatchArgs.begin(), o.sbatchArgs.end());
    return args;
}

std::string sbatchCommand(const FarmOptions& o, const std::string& dependency, const std::string& script)
{
    std::string command = "sbatch --parsable";
    for (const std::string& a : sbatchOptions(o)) {
        command += " " + quoted(a);
    }
    if (!dependency.empty()) {
        command += " --dependency=" + dependency;
    }
    return command + " " + quoted(script);
}

// afterany: the stitch runs when its frame's tasks have ended, failed or not, and says which
// parts are missing (afterok would leave it pending for ever, with no log).
std::string dependencyOn(const std::string& arrayJob, const FarmFrame& frame)
{
    if (frame.pendingTasks.empty()) {
        return "";
    }
    std::string d = "afterany";
    for (const int t : frame.pendingTasks) {
        d += ":" + arrayJob + "_" + std::to_string(t);
    }
    return d;
}

std::string submit(const std::string& command)
{
    std::string out;
    const int code = runCommand(command, out);
    std::string id = out.substr(0, out.find_first_of(";\n"));
    if (code != 0 || id.empty() || id.find_first_not_of("0123456789") != std::string::npos) {
        DSM_THROW(IoError, "submitting to Slurm failed: " << command << ": " << (out.empty() ? "no output" : out));
    }
    return id;
}

} // namespace

FarmPlan planFarm(const FarmOptions& o)
{
    if (o.regions < 1 || o.regions > 65536) {
        DSM_THROW(ValueError, "--regions is " << o.regions << "; expected 1 to 65536");
    }
    std::vector<std::optional<int>> frames;
    if (o.frames.empty()) {
        if (namesFrame(o.output)) {
            DSM_THROW(ValueError, "-o " << o.output << " names a frame ($F); give the frames with --frames A-B");
        }
        frames.push_back(std::nullopt);
    } else {
        for (const int f : parseFrameRange(o.frames).frames()) {
            frames.push_back(f);
        }
        if (frames.size() > 1 && !namesFrame(o.output)) {
            DSM_THROW(ValueError, "-o " << o.output << " is one file for " << frames.size()
                                        << " frames; name each frame's map with $F or $F4 (map.$F4.dtex)");
        }
    }
    // Before anything is submitted: the scene's light and map as the bake reads them, and
    // every data file at every frame (a missing frame found now, not by a task hours later).
    const SceneOutline scene = outlineScene(o.scene, frames);
    if (o.regions > 1) {
        if (scene.lightType == LightType::Point) {
            DSM_THROW(ValueError, "--regions " << o.regions << ": a point light's map has six cube faces, which are "
                                              "not cut into regions; farm it with --regions 1 (a task per frame)");
        }
        const BakeSettings& s = scene.settings;
        mapPart(s.width, s.height, s.tileSize, 0, o.regions); // refuses a map with too few tiles
    }
    FarmPlan plan;
    plan.folder = farmFolder(absolute(o.output));
    for (const std::optional<int>& f : frames) {
        FarmFrame frame;
        frame.frame = f;
        frame.map = absolute(f ? substituteFrame(o.output, *f) : o.output);
        std::error_code ec;
        if (fs::exists(frame.map, ec)) {
            ++plan.doneFrames;
            plan.doneTasks += static_cast<std::size_t>(o.regions);
            continue;
        }
        for (int k = 1; k <= o.regions; ++k) {
            FarmTask task{f, o.regions > 1 ? k : 0, o.regions > 1 ? partPath(frame.map, k, o.regions) : frame.map};
            if (o.regions > 1) {
                frame.parts.push_back(task.output);
            }
            if (fs::exists(task.output, ec)) {
                ++plan.doneTasks;
                continue;
            }
            frame.pendingTasks.push_back(static_cast<int>(plan.tasks.size()));
            plan.tasks.push_back(task);
        }
        plan.frames.push_back(std::move(frame));
    }
    return plan;
}

std::string bakeCommand(const FarmOptions& o, const FarmTask& task, const std::string& threads)
{
    std::string c = quoted(o.dsm) + " bake " + quoted(absolute(o.scene));
    if (task.frame) {
        c += " --frames " + std::to_string(*task.frame);
    }
    if (task.part > 0) {
        c += " --part " + std::to_string(task.part) + "/" + std::to_string(o.regions);
    }
    return c + " -o " + quoted(task.output) + " --threads " + threads + " -q";
}

std::string stitchCommand(const FarmOptions& o, const FarmFrame& frame)
{
    std::string c = quoted(o.dsm) + " stitch";
    for (const std::string& p : frame.parts) {
        c += " " + quoted(p);
    }
    return c + " -o " + quoted(frame.map) + " --remove-parts -q";
}

int runFarm(const FarmOptions& o, std::ostream& out, const std::function<void(const std::string&)>& tell)
{
    const FarmPlan plan = planFarm(o);
    const bool stitching = o.regions > 1;
    if (plan.doneTasks > 0 || plan.doneFrames > 0) {
        if (tell) {
            tell(formatted("already done: %zu of %zu frames' maps, %zu tasks; only the rest is given", plan.doneFrames,
                           plan.doneFrames + plan.frames.size(), plan.doneTasks));
        }
    }
    if (plan.frames.empty()) {
        out << formatted("nothing to do: every map exists\n");
        return 0;
    }
    if (o.mode == FarmOptions::Mode::Jobs) {
        std::string lines;
        for (const FarmTask& t : plan.tasks) {
            lines += bakeCommand(o, t, std::to_string(o.threads)) + "\n";
        }
        for (const FarmFrame& f : plan.frames) {
            if (stitching) {
                lines += stitchCommand(o, f) + "\n";
            }
        }
        writeFile(o.jobsFile, lines, false);
        const std::size_t stitches = stitching ? plan.frames.size() : 0;
        out << formatted("wrote %s: %zu bake command%s, then %zu stitch command%s\n", o.jobsFile.c_str(),
                         plan.tasks.size(), plan.tasks.size() == 1 ? "" : "s", stitches, stitches == 1 ? "" : "s");
        return 0;
    }
    const std::string arrayPath = plan.folder + "/bake.sbatch";
    if (o.mode == FarmOptions::Mode::DryRun) {
        if (!plan.tasks.empty()) {
            out << formatted("# %s\n%s\n# submitted with:\n%s\n\n", arrayPath.c_str(), arrayScript(o, plan).c_str(),
                             sbatchCommand(o, "", arrayPath).c_str());
        }
        for (const FarmFrame& f : plan.frames) {
            if (stitching) {
                const std::string path = plan.folder + "/stitch-" + frameLabel(f.frame) + ".sbatch";
                out << formatted("# %s\n%s\n# submitted with:\n%s\n\n", path.c_str(),
                                 stitchScript(o, plan, f, "BAKE_JOB").c_str(),
                                 sbatchCommand(o, dependencyOn("BAKE_JOB", f), path).c_str());
            }
        }
        return 0;
    }
    // Slurm: the array first, then each frame's stitch, depending on that frame's tasks.
    std::error_code ec;
    fs::create_directories(plan.folder, ec);
    if (ec) {
        DSM_THROW(IoError, "cannot create " << plan.folder << " for the farm's scripts and logs: " << ec.message());
    }
    std::string arrayJob;
    if (!plan.tasks.empty()) {
        writeFile(arrayPath, arrayScript(o, plan), true);
        arrayJob = submit(sbatchCommand(o, "", arrayPath));
        out << formatted("bake job %s: %zu tasks, logs %s/bake-%s_*.log\n", arrayJob.c_str(), plan.tasks.size(),
                         plan.folder.c_str(), arrayJob.c_str());
    }
    for (const FarmFrame& f : plan.frames) {
        if (!stitching) {
            continue;
        }
        const std::string path = plan.folder + "/stitch-" + frameLabel(f.frame) + ".sbatch";
        writeFile(path, stitchScript(o, plan, f, arrayJob), true);
        const std::string job = submit(sbatchCommand(o, dependencyOn(arrayJob, f), path));
        out << formatted("stitch job %s: frame %s into %s\n", job.c_str(), frameLabel(f.frame).c_str(), f.map.c_str());
    }
    out.flush();
    return 0;
}

} // namespace dsm
