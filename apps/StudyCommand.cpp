// dsm study: what samples, volume step and epsilon cost and buy on a scene (tune/Study.h),
// its table printed and its files written.

#include "apps/Command.h"
#include "apps/Console.h"
#include "scene/SceneFile.h"
#include "tune/Study.h"

#include <cstdio>
#include <memory>

namespace dsm::cli {

namespace {

struct StudyArgs
{
    std::string scene;
    StudyOptions options;
    std::string filter = "triangle";
    double width = 2.0;
    bool quiet = false;
};

int runStudyCommand(StudyArgs& a)
{
    Scene scene = loadScene(a.scene);
    scene.settings.cancel = interruptFlag();
    for (const std::string& line : scene.notes) {
        note(line);
    }
    a.options.lookupFilter = PixelFilter::parse(a.filter, a.width);
    const StudyLog log = [&](const std::string& line) {
        if (!a.quiet) {
            std::fprintf(stderr, "study: %s\n", line.c_str());
        }
    };
    const StudyResult result = runStudy(scene, a.options, log);
    writeStudy(result, a.options, log);
    if (!a.quiet) {
        std::printf("%s", studyTable(result).c_str());
        std::printf("wrote %s/study.json and study.csv\n", a.options.outputDir.c_str());
    }
    return 0;
}

} // namespace

Command addStudyCommand(CLI::App& app)
{
    auto a = std::make_shared<StudyArgs>();
    StudyOptions& o = a->options;
    CLI::App* cmd =
        app.add_subcommand("study", "Measure what samples, volume step and epsilon cost and buy on a scene");
    cmd->add_option("scene", a->scene, "scene file")->required();
    cmd->add_option("-o,--output", o.outputDir, "folder for study.json, study.csv, pareto.png")->required();
    cmd->add_flag("--quick", o.quick, "each knob alone, no joint grid");
    cmd->add_option("--threads", o.threads, "bake threads (0: all)")->check(CLI::Range(0, 1024));
    cmd->add_option("--probes", o.probes, "probe points")->capture_default_str()->check(CLI::Range(10, 10000000));
    cmd->add_option("--reference-samples", o.referenceSamples, "N: the reference's N x N samples")
        ->capture_default_str()
        ->check(CLI::Range(1, 64));
    cmd->add_option("--reference-step-divisor", o.referenceStepDivisor,
                    "the reference's volume step is the scene's divided by this")
        ->capture_default_str()
        ->check(CLI::Range(1, 1024));
    cmd->add_option("--reference-epsilon", o.referenceEpsilon,
                    "the reference's compression tolerance (0: keep every node)")
        ->capture_default_str()
        ->check(finiteRange(0.0, 0.01));
    cmd->add_option("--filter", a->filter, "lookup filter: box, triangle or gaussian (default triangle)")
        ->check(filterNames())
        ->capture_default_str();
    cmd->add_option("--width", a->width, "lookup filter width in pixels")
        ->capture_default_str()
        ->check(finiteRange(1e-3, 64.0));
    cmd->add_flag("--keep-maps", o.keepMaps, "keep the reference's and every run's map in DIR/maps");
    cmd->add_option("--reference", o.referenceMap,
                    "MAP: measure against this map of the same light instead of baking a reference");
    cmd->add_flag("--scene-only", o.sceneOnly, "one run: the scene's own settings");
    cmd->add_flag("-q,--quiet", a->quiet, "print nothing but errors");
    return {cmd, [a] { return runStudyCommand(*a); }, true};
}

} // namespace dsm::cli
