// libFuzzer target: a DTEX map, however malformed, through `dsm mipmap` (every pixel read,
// averaged into levels, compressed, written as an image set), then the result opened with its
// levels and looked up with footprints. A map the reader accepts must mip-map into a file the
// reader accepts, with every level there.

#include "core/Error.h"
#include "io/DeepShadowMap.h"
#include "io/MipMap.h"

#include "FuzzMapUtil.h"
#include "FuzzUtil.h"

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    const std::string path = dsm::fuzz::writeScratchFile("mip-in", ".dtex", data, size);
    if (path.empty()) {
        return 0;
    }
    const std::string out = "/tmp/dsm-fuzz-mip-out-" + std::to_string(::getpid()) + ".dtex";
    try {
        if (!dsm::fuzz::smallValidMap(path)) {
            return 0;
        }
        dsm::MipMapOptions options;
        options.durable = false;
        options.threads = 1;
        const dsm::MipMapSummary summary = dsm::writeMipMap(path, out, options);
        const dsm::DeepShadowMap mip(out);
        if (mip.mipLevels() + 1 != static_cast<int>(summary.sizes.size())) {
            std::fprintf(stderr, "a mip-mapped map reopened with %d levels, written with %zu\n", mip.mipLevels(),
                         summary.sizes.size());
            std::abort();
        }
        mip.validateAllTiles();
        for (int level = 1; level <= mip.mipLevels(); ++level) {
            mip.mipLevel(level).validateAllTiles();
        }
        dsm::LookupOptions lookup;
        for (const double footprint : {0.0, 0.7, 3.0, 40.0}) {
            lookup.footprint = footprint;
            (void)mip.visibility(dsm::Vec3{0.3, 0.2, 0.1}, lookup);
        }
    } catch (const dsm::Error&) {
    }
    std::remove(out.c_str());
    return 0;
}
