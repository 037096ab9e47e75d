#pragma once
/// @file SurfaceScene.h
/// @brief Meshes and hair in an Embree scene, traced from the light with every hit collected.
///
/// This header does not include Embree: the scene and its tracers hide it behind pimpl, so the
/// bake and the command line compile without Embree's headers.

#include "core/Ray.h"
#include "core/SurfaceSource.h"
#include "core/SurfaceTransmittance.h"
#include "surface/Geometry.h"

#include <cstdint>
#include <memory>
#include <vector>

namespace dsm {

class SurfaceScene;

/// @brief Per-thread tracing state. Never shared between threads.
class SurfaceTracer final : public SurfaceHitTracer
{
public:
    ~SurfaceTracer() override;
    SurfaceTracer(const SurfaceTracer&) = delete;
    SurfaceTracer& operator=(const SurfaceTracer&) = delete;

    /// @brief Traces @a count <= PACKET_SIZE rays in one coherent 16-wide Embree packet, with
    /// an intersection filter that records and rejects every hit (one traversal, no
    /// re-casting). Opaque meshes have no filter, so traversal stops at them. Then each ray's
    /// hits are sorted by (t, object, primitive) and Embree's duplicate reports removed.
    void trace(const Ray* rays, int count, std::vector<SurfaceHit>* hits) override;

    /// trace() and surfaceTransmittanceOfSortedHits() in one pass: kept hits go straight into
    /// each ray's function, and a ray's remaining hits are skipped once it is at the cutoff.
    void traceTransmittance(const Ray* rays, int count, int channels, float cutoff,
                            TransmittanceFunction* out) override;

    /// @brief trace(), also giving each kept hit's unit geometric normal (normals[k][h] for
    /// hits[k][h], facing either way): for shading camera rays in `dsm render`.
    void traceWithNormals(const Ray* rays, int count, std::vector<SurfaceHit>* hits, std::vector<Vec3>* normals);

    const SurfaceTraceStats& stats() const override { return mStats; }

private:
    friend class SurfaceScene;
    struct Impl;
    SurfaceTracer(const SurfaceScene& scene, const SurfaceTraceSettings& settings);
    std::unique_ptr<Impl> mImpl;
    SurfaceTraceStats mStats;
};

/// @brief The surfaces of a scene: add meshes and curves, commit, then trace from many threads.
///
/// Embree is given the geometry at commit(), relative to the centre of the scene's bounds
/// (translated in double, then rounded to float), and every ray's origin likewise, so that
/// scenes far from the world's origin keep their precision; bounds() and the hits' depths
/// are in world terms.
///
/// @code
/// SurfaceScene scene;
/// scene.addMesh(makeQuad({0, 1, 0}, {0, 1, 0}, {4, 4}, {0.5f, 0.5f, 0.5f}));
/// scene.commit();
/// auto tracer = scene.makeSurfaceTracer();
/// std::vector<SurfaceHit> hits[16];
/// tracer->trace(rays, 16, hits);
/// @endcode
class SurfaceScene final : public SurfaceSource
{
public:
    SurfaceScene();
    ~SurfaceScene() override;
    SurfaceScene(const SurfaceScene&) = delete;
    SurfaceScene& operator=(const SurfaceScene&) = delete;

    /// @throw SceneError if the mesh is invalid (see validate()) or the scene is committed
    void addMesh(TriangleMesh mesh);
    /// @throw SceneError if the curves are invalid or the scene is committed
    void addCurves(CurveSet curves);
    /// Embree sphere or disc points; a sphere's entry and exit are one crossing.
    /// @throw SceneError if the points are invalid or the scene is committed
    void addPoints(PointSet points);

    /// Builds the acceleration structure. Call once, after adding everything.
    void commit();

    bool empty() const;
    /// 3 if some object's opacity is coloured, else 1.
    int channels() const override;
    std::size_t meshCount() const;
    std::size_t curveSetCount() const;
    std::size_t primitiveCount() const;
    void bounds(Vec3& lo, Vec3& hi) const override;
    /// True if some object has a Motion: tracers then place it at each ray's time.
    bool moving() const override;

    /// A tracer for the calling thread.
    /// @throw SceneError if the scene is not committed
    std::unique_ptr<SurfaceHitTracer> makeTracer(const SurfaceTraceSettings& settings) const override;
    std::unique_ptr<SurfaceTracer> makeSurfaceTracer(const SurfaceTraceSettings& settings = {}) const;

private:
    friend class SurfaceTracer;
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

} // namespace dsm
