// dsm example and dsm demo: the built-in example scene written out (scene/Example.h), and one
// pixel's visibility before and after compression.

#include "apps/Command.h"
#include "apps/Console.h"
#include "core/TransmittanceFunction.h"
#include "scene/Example.h"

#include <cstdio>
#include <iostream>
#include <memory>

namespace dsm::cli {

namespace {

// Prints the demo pixel's visibility before and after compression (scene/Example.h).
int runDemo(int samples, float epsilon, float step)
{
    const DemoPixel pixel = demoPixel(samples, epsilon, step);
    std::cout << "Visibility of one pixel from " << samples * samples
              << " sample rays (a card of opacity 0.6 over half\n"
              << "the pixel at z = 2, smoke between z = 3 and 5, an opaque wall over one sample row at z = 8).\n\n"
              << "Before compression: " << pixel.visibility << "\n\n"
              << "After compression with epsilon " << epsilon << ": " << pixel.compressed << "\n\n"
              << "Nodes: " << pixel.visibility.size() << " -> " << pixel.compressed.size() << ", largest error "
              << maxAbsDifference(pixel.visibility, pixel.compressed) << " (bound " << epsilon << ")\n";
    return 0;
}

} // namespace

Command addDemoCommand(CLI::App& app)
{
    struct Args
    {
        int samples = 4;
        float epsilon = 0.01f;
        float step = 0.25f;
    };
    auto a = std::make_shared<Args>();
    CLI::App* cmd = app.add_subcommand("demo", "Print one pixel's visibility before and after compression");
    cmd->add_option("--samples", a->samples, "N: N x N sample rays")->check(CLI::Range(1, 64));
    cmd->add_option("--epsilon", a->epsilon, "compression tolerance")->check(finiteRange(0.0, 1.0));
    cmd->add_option("--step", a->step, "volume step")->check(finiteRange(1e-3, 10.0));
    return {cmd, [a] { return runDemo(a->samples, a->epsilon, a->step); }};
}

Command addExampleCommand(CLI::App& app)
{
    struct Args
    {
        std::string folder = "example";
        bool force = false;
    };
    auto a = std::make_shared<Args>();
    CLI::App* cmd = app.add_subcommand("example", "Write the built-in example scene (procedural smoke)");
    cmd->add_option("-o,--output", a->folder, "folder to write it into");
    cmd->add_flag("--force", a->force, "replace a scene.json or smoke.vdb there that differs from the example's");
    return {cmd, [a] {
                const std::string scene = writeExample(a->folder, true, 512, a->force);
                std::printf("wrote the example scene %s\n", scene.c_str());
                return 0;
            }};
}

} // namespace dsm::cli
