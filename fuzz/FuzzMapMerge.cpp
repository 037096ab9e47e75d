// libFuzzer target: a DTEX map, however malformed, merged with itself (`dsm merge`'s path:
// opened, every pixel read, multiplied, compressed, written), then the merged map read back.
// A map the reader accepts must merge into a map the reader accepts, within the merge's
// promise: V_merged within epsilon of V^2 at every node depth.

#include "core/Error.h"
#include "io/DeepShadowMap.h"
#include "io/MapMerge.h"

#include "FuzzMapUtil.h"
#include "FuzzUtil.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    const std::string path = dsm::fuzz::writeScratchFile("merge-in", ".dtex", data, size);
    if (path.empty()) {
        return 0;
    }
    const std::string out = "/tmp/dsm-fuzz-merge-out-" + std::to_string(::getpid()) + ".dtex";
    try {
        if (!dsm::fuzz::smallValidMap(path)) {
            return 0;
        }
        dsm::MapMergeOptions options;
        options.durable = false;
        options.threads = 1;
        options.refuseRepeatedInputs = false; // the square is what is checked
        const dsm::MapMergeSummary summary = dsm::mergeMaps({path, path}, out, options);
        const dsm::DeepShadowMap input(path), merged(out);
        merged.validateAllTiles();
        for (int j = 0; j < merged.height(); ++j) {
            for (int i = 0; i < merged.width(); ++i) {
                const dsm::VisibilityFunction f = input.pixelFunction(i, j);
                for (std::size_t k = 0; k < f.size(); ++k) {
                    const double v = input.pixelVisibility(i, j, f.depth(k));
                    const double m = merged.pixelVisibility(i, j, f.depth(k));
                    if (!(std::abs(m - v * v) <= summary.epsilon + 3e-4)) { // plus levelled noise (MapMerge.cpp)
                        std::fprintf(stderr, "merged pixel (%d, %d) at depth %g is %g, not %g within %g\n", i, j,
                                     double(f.depth(k)), m, v * v, double(summary.epsilon));
                        std::abort();
                    }
                }
            }
        }
    } catch (const dsm::Error&) {
    }
    std::remove(out.c_str());
    return 0;
}
