// libFuzzer target for the DTEX reader: any bytes must open cleanly or throw dsm::Error, and
// every lookup on a map that opened must work; in an image set (DTEX 1.1), the set opened
// whole (mip levels, a point light's cube) and each of its first 8 images. Build with
// -DDSM_BUILD_FUZZ=ON and clang.

#include "core/Error.h"
#include "io/DeepShadowMap.h"
#include "io/DtexImageSet.h"

#include <algorithm>
#include <string>

#include "FuzzUtil.h"

#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    const std::string path = dsm::fuzz::writeScratchFile("dtex", ".dtex", data, size);
    if (path.empty()) {
        return 0;
    }
    std::size_t images = 1;
    try {
        images = std::min<std::size_t>(8, dsm::readDtexImages(path).size());
    } catch (const dsm::Error&) {
        return 0;
    }
    // An image set opened whole: a mip-mapped map with its levels, or a point light's cube
    // map with its faces; world lookups in every direction, with a footprint and a filter
    // wider than any face's room.
    if (images > 1) {
        try {
            dsm::DeepShadowMapOptions options;
            options.cacheBytes = 1 << 20;
            const dsm::DeepShadowMap map(path, options);
            dsm::LookupContext context;
            dsm::LookupOptions lookup;
            lookup.filter = dsm::PixelFilter(dsm::FilterType::Box, 40.0);
            lookup.footprint = 0.5;
            lookup.autoBias = true;
            lookup.normal = dsm::Vec3{0, 1, 0};
            for (int x = -1; x <= 1; ++x) {
                for (int y = -1; y <= 1; ++y) {
                    for (int z = -1; z <= 1; ++z) {
                        const dsm::Vec3 p{0.3 + 2.0 * x, 0.2 + 2.0 * y, -0.1 + 2.0 * z};
                        (void)map.visibilityRgb(p, lookup, context);
                        (void)map.worldToRaster(p);
                    }
                }
            }
        } catch (const dsm::Error&) {
        }
    }
    for (std::size_t image = 0; image < images; ++image) {
        try {
            dsm::DeepShadowMapOptions options;
            options.cacheBytes = 1 << 20;
            options.image = images > 1 ? std::to_string(image) : "";
            const dsm::DeepShadowMap map(path, options);
            map.validateAllTiles();
            dsm::LookupContext context;
            dsm::LookupOptions lookup;
            lookup.filter = dsm::PixelFilter(dsm::FilterType::Gaussian, 3.0);
            float out[3];
            for (int j = 0; j < map.height() && j < 8; ++j) {
                for (int i = 0; i < map.width() && i < 8; ++i) {
                    map.pixelVisibility(i, j, 1.0, out, context);
                    map.lookupRaster(i + 0.5, j + 0.5, 2.0, lookup, context, out);
                }
            }
            (void)map.visibility(dsm::Vec3{0.1, 0.2, 0.3}, lookup, context);
        } catch (const dsm::Error&) {
            // Rejected with a message: what a bad file must do.
        }
    }
    return 0;
}
