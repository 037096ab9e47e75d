// dsm: the deep shadow map command line. The only place that reads argv, prints usage or exits.

#include "core/Compressor.h"
#include "core/Error.h"
#include "core/ProductMerge.h"
#include "core/SurfaceTransmittance.h"
#include "core/VisibilityMerge.h"
#include "core/VolumeTransmittance.h"

#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <vector>

namespace {

// One pixel, N x N sample rays: a semi-transparent card covering the left half of the pixel
// at z = 2, a smoke slab between z = 3 and z = 5 whose density rises across the pixel, and an
// opaque wall at z = 8 covering the top row of samples. Prints the pixel's visibility before
// and after compression.
int runDemo(int samples, float epsilon, float step)
{
    using namespace dsm;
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
                const double z = std::min(3.0 + i * static_cast<double>(step), 5.0);
                volume.addSample(z, &sigma);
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

int main(int argc, char** argv)
{
    CLI::App app{"dsm: bake, inspect and look up deep shadow maps"};
    app.require_subcommand(1);

    int samples = 4;
    float epsilon = 0.01f;
    float step = 0.25f;
    CLI::App* demo = app.add_subcommand("demo", "Print one pixel's visibility before and after compression");
    demo->add_option("--samples", samples, "N: N x N sample rays")->check(CLI::Range(1, 64));
    demo->add_option("--epsilon", epsilon, "compression tolerance")->check(CLI::Range(0.0, 1.0));
    demo->add_option("--step", step, "volume step")->check(CLI::Range(1e-3, 10.0));

    try {
        app.parse(argc, argv);
        if (demo->parsed()) {
            return runDemo(samples, epsilon, step);
        }
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
    } catch (const dsm::Error& e) {
        std::fprintf(stderr, "dsm: %s\n", e.what());
        return 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "dsm: unexpected error: %s\n", e.what());
        return 1;
    }
    return 0;
}
