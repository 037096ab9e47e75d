// libFuzzer target for the Embree XML loader, its curves (of every kind), meshes (triangles,
// quads, grids, subdivision faces, moving ones) and points: any bytes load or throw
// dsm::Error, never a crash, a hang or a huge allocation. What loads is then handed to Embree
// (a SurfaceScene, committed and traced by a few rays), so that a file the loader accepts
// cannot crash the tracer either (subdivision topology, degenerate ribbons). The binary data
// file beside it does not exist, so inputs exercise the XML itself and its inline data.

#include "core/Error.h"
#include "surface/EmbreeXmlReader.h"
#include "surface/SurfaceScene.h"

#include "FuzzUtil.h"

#include <cstdint>
#include <vector>

namespace {

// Small scenes only: the point is the tracer's robustness, not its speed.
constexpr std::size_t MAX_PRIMITIVES = 20000;

void traceSome(dsm::SurfaceScene& scene)
{
    scene.commit();
    dsm::Vec3 lo, hi;
    scene.bounds(lo, hi);
    if (!(lo.x <= hi.x)) {
        return;
    }
    auto tracer = scene.makeSurfaceTracer();
    dsm::Ray rays[dsm::SurfaceHitTracer::PACKET_SIZE];
    std::vector<dsm::SurfaceHit> hits[dsm::SurfaceHitTracer::PACKET_SIZE];
    for (int k = 0; k < dsm::SurfaceHitTracer::PACKET_SIZE; ++k) {
        const double u = (k % 4 + 0.5) / 4, v = (k / 4 + 0.5) / 4;
        rays[k].origin = dsm::Vec3(lo.x + u * (hi.x - lo.x), hi.y + 1.0, lo.z + v * (hi.z - lo.z));
        rays[k].direction = dsm::Vec3(0, -1, 0);
        rays[k].time = static_cast<float>(k) / dsm::SurfaceHitTracer::PACKET_SIZE;
    }
    tracer->trace(rays, dsm::SurfaceHitTracer::PACKET_SIZE, hits);
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    const std::string path = dsm::fuzz::writeScratchFile("embree", ".xml", data, size);
    if (path.empty()) {
        return 0;
    }
    try {
        dsm::SurfaceScene scene;
        std::size_t primitives = 0;
        for (dsm::CurveSet& curves : dsm::loadEmbreeXmlCurveSets(path)) {
            primitives += curves.segmentCount();
            if (primitives <= MAX_PRIMITIVES) {
                scene.addCurves(std::move(curves));
            }
        }
        traceSome(scene);
    } catch (const dsm::Error&) {
    }
    try {
        dsm::SurfaceScene scene;
        std::size_t primitives = 0;
        for (dsm::TriangleMesh& mesh : dsm::loadEmbreeXmlMeshes(path)) {
            primitives += mesh.faceCount();
            if (primitives <= MAX_PRIMITIVES) {
                scene.addMesh(std::move(mesh));
            }
        }
        traceSome(scene);
    } catch (const dsm::Error&) {
    }
    try {
        dsm::SurfaceScene scene;
        std::size_t primitives = 0;
        for (dsm::PointSet& points : dsm::loadEmbreeXmlPoints(path)) {
            primitives += points.count();
            if (primitives <= MAX_PRIMITIVES) {
                scene.addPoints(std::move(points));
            }
        }
        traceSome(scene);
    } catch (const dsm::Error&) {
    }
    return 0;
}
