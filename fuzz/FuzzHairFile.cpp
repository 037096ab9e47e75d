// libFuzzer target for the cyHair .hair loader: any bytes load or throw dsm::Error, never a
// crash or a huge allocation.

#include "core/Error.h"
#include "surface/HairLoader.h"

#include <cstdint>
#include <cstdio>
#include <string>
#include <unistd.h>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    static const std::string path = "/tmp/dsm-fuzz-hair-" + std::to_string(::getpid()) + ".hair";
    FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) {
        return 0;
    }
    std::fwrite(data, 1, size, f);
    std::fclose(f);
    try {
        const dsm::CurveSet curves = dsm::loadCyHair(path);
        (void)curves.segmentCount();
    } catch (const dsm::Error&) {
    }
    return 0;
}
