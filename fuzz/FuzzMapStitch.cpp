// libFuzzer target: two region bakes, however malformed, stitched (`dsm stitch`'s path: both
// parts opened and checked against each other, their regions against the map, every tile
// copied or decoded and encoded again), then the stitched map read back. The input is the
// first part's size (4 bytes, little-endian), the first part, then the second. Whatever the
// stitch accepts must be a map the reader accepts whose every pixel is its owner part's.

#include "core/Error.h"
#include "io/DeepShadowMap.h"
#include "io/MapStitch.h"

#include "FuzzMapUtil.h"
#include "FuzzUtil.h"

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>

namespace {

dsm::PixelRect regionOf(const dsm::DeepShadowMap& map)
{
    std::istringstream in(map.header().metadataValue("region"));
    dsm::PixelRect r;
    in >> r.x0 >> r.y0 >> r.x1 >> r.y1;
    return r;
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    if (size < 4) {
        return 0;
    }
    const std::size_t first = std::size_t(data[0]) | std::size_t(data[1]) << 8 | std::size_t(data[2]) << 16 |
                              std::size_t(data[3]) << 24;
    if (first > size - 4) {
        return 0;
    }
    const std::string a = dsm::fuzz::writeScratchFile("stitch-a", ".dtex", data + 4, first);
    const std::string b = dsm::fuzz::writeScratchFile("stitch-b", ".dtex", data + 4 + first, size - 4 - first);
    if (a.empty() || b.empty()) {
        return 0;
    }
    const std::string out = "/tmp/dsm-fuzz-stitch-out-" + std::to_string(::getpid()) + ".dtex";
    try {
        if (!dsm::fuzz::smallValidMap(a) || !dsm::fuzz::smallValidMap(b)) {
            return 0;
        }
        dsm::MapStitchOptions options;
        options.durable = false;
        options.threads = 1;
        dsm::stitchMaps({a, b}, out, options);
        const dsm::DeepShadowMap partA(a), partB(b), stitched(out);
        stitched.validateAllTiles();
        const dsm::PixelRect ra = regionOf(partA);
        for (int j = 0; j < stitched.height(); ++j) {
            for (int i = 0; i < stitched.width(); ++i) {
                const dsm::DeepShadowMap& owner = ra.contains(i, j) ? partA : partB;
                if (stitched.pixelFunction(i, j) != owner.pixelFunction(i, j)) {
                    std::fprintf(stderr, "stitched pixel (%d, %d) is not its part's\n", i, j);
                    std::abort();
                }
            }
        }
    } catch (const dsm::Error&) {
    }
    std::remove(out.c_str());
    return 0;
}
