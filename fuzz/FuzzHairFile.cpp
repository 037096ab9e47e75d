// libFuzzer target for the cyHair .hair loader: any bytes load or throw dsm::Error, never a
// crash or a huge allocation.

#include "core/Error.h"
#include "surface/CyHairReader.h"

#include "FuzzUtil.h"

#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    const std::string path = dsm::fuzz::writeScratchFile("hair", ".hair", data, size);
    if (path.empty()) {
        return 0;
    }
    try {
        const dsm::CurveSet curves = dsm::loadCyHair(path);
        (void)curves.segmentCount();
    } catch (const dsm::Error&) {
    }
    return 0;
}
