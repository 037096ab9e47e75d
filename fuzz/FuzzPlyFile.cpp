// libFuzzer target for the native PLY reader: any bytes load or throw dsm::Error, never a
// crash, a read out of bounds or a huge allocation (header counts are checked against the
// file's size before anything is allocated).

#include "core/Error.h"
#include "surface/PlyReader.h"

#include "FuzzUtil.h"

#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    const std::string path = dsm::fuzz::writeScratchFile("ply", ".ply", data, size);
    if (path.empty()) {
        return 0;
    }
    try {
        const dsm::TriangleMesh mesh = dsm::readPly(path);
        (void)mesh.faceCount();
    } catch (const dsm::Error&) {
    }
    try { // the same file as a point cloud
        const dsm::PointSet points = dsm::readPlyPoints(path);
        (void)points.count();
    } catch (const dsm::Error&) {
    }
    return 0;
}
