// libFuzzer target for the Embree XML loader, its curves (of every kind), meshes and points: any
// bytes load or throw dsm::Error, never a crash, a hang or a huge allocation. The binary data
// file beside it does not exist, so inputs exercise the XML itself and its inline data.

#include "core/Error.h"
#include "surface/HairLoader.h"

#include "FuzzUtil.h"

#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    const std::string path = dsm::fuzz::writeScratchFile("embree", ".xml", data, size);
    if (path.empty()) {
        return 0;
    }
    try {
        for (const dsm::CurveSet& curves : dsm::loadEmbreeXmlCurveSets(path)) {
            (void)curves.segmentCount();
        }
    } catch (const dsm::Error&) {
    }
    try {
        const dsm::TriangleMesh mesh = dsm::loadEmbreeXmlMesh(path);
        (void)mesh.faceCount();
    } catch (const dsm::Error&) {
    }
    try {
        for (const dsm::PointSet& points : dsm::loadEmbreeXmlPoints(path)) {
            (void)points.count();
        }
    } catch (const dsm::Error&) {
    }
    return 0;
}
