// dsm example and dsm demo: the built-in example scene written out (scene/Example.h), and one
// pixel's visibility before and after compression.

#include "apps/Command.h"
#include "apps/Console.h"
#include "core/Compressor.h"
#include "core/ProductMerge.h"
#include "core/SurfaceTransmittance.h"
#include "core/VisibilityMerge.h"
#include "core/VolumeTransmittance.h"
#include "scene/Example.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <vector>

namespace dsm::cli {

namespace {

// One pixel, N x N sample rays: a semi-transparent card covering the left half of the pixel
// at z = 2, a smoke slab between z = 3 and z = 5 whose density rises across the pixel, and an
// opaque wall at z = 8 covering the top row of samples. Prints the pixel's visibility before
// and after compression.
int runDemo(int samples, float epsilon, float step)
{
    std::vector<TransmittanceFunction> rays;
    std::vector<float> weights;
    for (int sy = 0; sy < samples; ++sy) {
        for (int sx = 0; sx < samples; ++sx) {
            const float u = (static_cast<float>(sx) + 0.5f) / static_cast<float>(samples);
            const float v = (static_cast<float>(sy) + 0.5f) / static_cast<float>(samples);
            std::vector<SurfaceHit> hits;
            if (u < 0.5f) {
                hits.push_back({2.0f, {0.6f, 0.6f, 0.6f}});
            }
            if (sy == 0) {
                hits.push_back({8.0f, {1.0f, 1.0f, 1.0f}});
            }
            const TransmittanceFunction surface = surfaceTransmittance(hits, 1);
            VolumeTransmittanceBuilder volume(1);
            volume.beginSegment();
            const float sigma = 0.2f + 0.6f * v;
            const int steps = static_cast<int>(std::ceil(2.0f / step));
            for (int i = 0; i <= steps; ++i) {
                volume.addSample(std::min(3.0 + i * static_cast<double>(step), 5.0), &sigma);
            }
            rays.push_back(multiply(surface, volume.finish()));
            weights.push_back(1.0f);
        }
    }
    const VisibilityFunction visibility = mergeVisibility(rays, weights);
    const VisibilityFunction compressed = compress(visibility, epsilon);
    std::cout << "Visibility of one pixel from " << samples * samples << " sample rays (a card of opacity 0.6 over half\n"
              << "the pixel at z = 2, smoke between z = 3 and 5, an opaque wall over one sample row at z = 8).\n\n"
              << "Before compression: " << visibility << "\n\n"
              << "After compression with epsilon " << epsilon << ": " << compressed << "\n\n"
              << "Nodes: " << visibility.size() << " -> " << compressed.size()
              << ", largest error " << maxAbsDifference(visibility, compressed) << " (bound " << epsilon << ")\n";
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
    auto folder = std::make_shared<std::string>("example");
    CLI::App* cmd = app.add_subcommand("example", "Write the built-in example scene (procedural smoke)");
    cmd->add_option("-o,--output", *folder, "folder to write it into");
    return {cmd, [folder] {
                const std::string scene = writeExample(*folder);
                std::printf("wrote the example scene %s\n", scene.c_str());
                return 0;
            }};
}

} // namespace dsm::cli
