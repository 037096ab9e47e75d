// libFuzzer target: a DTEX map, however malformed, through `dsm export`'s path: opened,
// every tile validated, written as a deep scanline OpenEXR, and read back by OpenEXR's own
// checker. A map the reader accepts must export to a file OpenEXR accepts.

#include "render/MapExport.h"
#include "core/Error.h"
#include "io/DeepShadowMap.h"

#include "FuzzMapUtil.h"
#include "FuzzUtil.h"

#include <ImfCheckFile.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    const std::string path = dsm::fuzz::writeScratchFile("exr-in", ".dtex", data, size);
    if (path.empty()) {
        return 0;
    }
    const std::string exr = "/tmp/dsm-fuzz-exr-out-" + std::to_string(::getpid()) + ".exr";
    try {
        const std::unique_ptr<dsm::DeepShadowMap> map = dsm::fuzz::smallValidMap(path);
        if (!map) {
            return 0;
        }
        dsm::exportDeepExr(*map, exr);
        if (Imf::checkOpenEXRFile(exr.c_str())) {
            std::fprintf(stderr, "dsm export wrote a deep EXR that OpenEXR's checker refuses\n");
            std::abort();
        }
    } catch (const dsm::Error&) {
    }
    std::remove(exr.c_str());
    return 0;
}
