#pragma once
/// @file SurfaceSource.h
/// @brief The interface through which surfaces (meshes, hair) give the bake their hits.
///
/// The bake knows surfaces only through this interface, so it never includes Embree;
/// `surface/` implements it. A scene without surfaces has no SurfaceSource.

#include "core/Math.h"
#include "core/Ray.h"
#include "core/SurfaceTransmittance.h"

#include <cstdint>
#include <memory>
#include <vector>

namespace dsm {

/// How a light ray gathers its surface hits.
struct SurfaceTraceSettings
{
    /// At most this many hits are kept per ray (the nearest ones); rays that reach the cap
    /// are counted, and the bake warns. Dense fur can need thousands.
    std::size_t maxHitsPerRay = 4096;
    /// A ray through an edge or vertex shared by several faces of one mesh reports each of
    /// them: hits of faces sharing a vertex (by index or position) whose t differ by at most
    /// this, relative to max(|t|, the farthest corner of the two faces from the ray's origin),
    /// are one: Embree computes t in float from those differences, and 1e-6 is 8 to 17 float
    /// steps of them. Other faces of the mesh always count.
    /// The same window widens the curve crossing below (at t = 1e6 a float step exceeds a hair).
    double meshDuplicateTolerance = 1e-6;
    /// A curve crossing is one hit: hits of one strand within this many radii along the ray
    /// (a round curve's entry and exit, two segments meeting at a joint) are merged.
    double curveCrossingRadii = 2.5;
    /// Also hit the objects that only receive shadows (`"casts_shadows": false`): for camera
    /// rays. Light rays (the default) see the shadow casters alone.
    bool receivers = false;
};

/// Counters of one tracer; summed over threads for the bake's summary.
struct SurfaceTraceStats
{
    std::uint64_t rays = 0;
    std::uint64_t rawHits = 0;     ///< hits the ray tracer reported
    std::uint64_t hits = 0;        ///< hits kept after removing duplicates
    std::uint64_t duplicates = 0;  ///< hits removed as duplicates
    std::uint64_t cappedRays = 0;  ///< rays that reached maxHitsPerRay
    std::uint64_t opaqueStops = 0; ///< rays whose traversal an opaque hit cut short

    SurfaceTraceStats& operator+=(const SurfaceTraceStats& o)
    {
        rays += o.rays;
        rawHits += o.rawHits;
        hits += o.hits;
        duplicates += o.duplicates;
        cappedRays += o.cappedRays;
        opaqueStops += o.opaqueStops;
        return *this;
    }
};

/// @brief Per-thread tracing state. Never shared between threads.
class SurfaceHitTracer
{
public:
    /// Maximum rays per trace() call: one 16-wide packet.
    static constexpr int PACKET_SIZE = 16;

    virtual ~SurfaceHitTracer() = default;

    /// @brief Traces @a count <= PACKET_SIZE rays together. hits[k] receives ray k's hits as
    /// depths (ray.depth(t)) with their opacity, sorted by depth, duplicates removed, ready
    /// for surfaceTransmittance(). A ray's hits do not depend on the other rays traced with it.
    virtual void trace(const Ray* rays, int count, std::vector<SurfaceHit>* hits) = 0;

    /// @brief Traces @a count <= PACKET_SIZE rays and builds each one's surface transmittance
    /// (surfaceTransmittanceOfSortedHits of its hits) into out[k], reusing out[k]'s memory.
    /// Tracers may do this without a list of hits and stop a ray's work at the cutoff; this
    /// default calls trace().
    virtual void traceTransmittance(const Ray* rays, int count, int channels, float cutoff, TransmittanceFunction* out);

    virtual const SurfaceTraceStats& stats() const = 0;
};

/// @brief All the surfaces of a scene, ready to be traced from many threads.
class SurfaceSource
{
public:
    virtual ~SurfaceSource() = default;

    /// 3 if some surface has a coloured opacity, else 1.
    virtual int channels() const = 0;

    /// A tracer for the calling thread.
    virtual std::unique_ptr<SurfaceHitTracer> makeTracer(const SurfaceTraceSettings& settings) const = 0;

    /// @brief World-space bounds of all surfaces; empty (lo > hi) if none. A ray started
    /// anywhere outside them (the bake starts rays where they enter them) sees every hit.
    virtual void bounds(Vec3& lo, Vec3& hi) const = 0;
    /// True if some surface moves over the shutter (motion blur): rays then carry a time.
    virtual bool moving() const { return false; }
};

} // namespace dsm
