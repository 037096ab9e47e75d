// The only translation unit that talks to Embree for tracing.

#include "surface/SurfaceScene.h"

#include "core/Error.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <deque>
#include <limits>
#include <string>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace dsm {

namespace {

// What the tracer needs to know about one Embree geometry, by geomID.
struct GeometryInfo
{
    bool isCurve = false;
    bool opaque = false;            // opacity 1 everywhere: Embree may stop at it
    Rgb opacity{1, 1, 1};
    bool vertexOpacity = false;     // an interpolated attribute in slot 0
    bool plainOpacity = true;       // `opacity` is every hit's: no vertex or strand factor
    bool stopsLight = false;        // plainOpacity and 1 in every channel
    RTCGeometry geometry = nullptr;
    const CurveSet* curves = nullptr;
    unsigned curveVertices = 2;     // control vertices per segment
    const PointSet* points = nullptr; // a point set: isCurve is false, no mesh
    const TriangleMesh* mesh = nullptr; // for face normals
    bool quads = false;
    // A mesh's subdivision faces (mesh is set too): each face's first index in
    // mesh->subdivision.indices (faceStarts, one more than the faces).
    const std::vector<std::uint32_t>* faceStarts = nullptr;
    unsigned object = 0; // the scene object: a mesh's triangles and quads share it
    bool castsShadows = true; // false: only camera rays see it (its Embree mask)
};

// Embree geometry masks: light rays carry CASTERS, camera rays both bits.
constexpr unsigned CASTERS = 1u, RECEIVERS = 2u;

struct RawHit
{
    float t;
    unsigned geomID;
    unsigned primID;
    float u, v;
};

// A depth as an unsigned integer of the same order (the float's bits, sign handled).
inline std::uint64_t depthKey(float t)
{
    std::uint32_t bits;
    std::memcpy(&bits, &t, sizeof bits);
    return (bits & 0x80000000u) ? ~bits : (bits | 0x80000000u);
}

// One ray's hits as the filter recorded them, and their sort keys: depthKey(t) above the
// hit's index in `hits`. Sorting keys moves 8 bytes instead of a whole hit, and one integer
// compare replaces three.
struct LaneHits
{
    std::vector<RawHit> hits;
    std::vector<std::uint64_t> keys;

    void clear()
    {
        hits.clear();
        keys.clear();
    }
};

inline bool hitLess(const RawHit& a, const RawHit& b)
{
    if (a.t != b.t) {
        return a.t < b.t;
    }
    if (a.geomID != b.geomID) {
        return a.geomID < b.geomID;
    }
    return a.primID < b.primID;
}

std::string embreeErrorText(RTCError code)
{
    switch (code) {
    case RTC_ERROR_NONE: return "no error";
    case RTC_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case RTC_ERROR_INVALID_OPERATION: return "invalid operation";
    case RTC_ERROR_OUT_OF_MEMORY: return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU: return "unsupported CPU";
    case RTC_ERROR_CANCELLED: return "cancelled";
    default: return "unknown error";
    }
}

} // namespace

struct SurfaceScene::Impl
{
    RTCDevice device = nullptr;
    RTCScene scene = nullptr;
    bool committed = false;
    bool built = false; // the Embree geometries exist (commit() started)
    std::deque<TriangleMesh> meshes; // deques: stable addresses for GeometryInfo pointers
    std::deque<CurveSet> curves;     // vertices in local coordinates once built (Embree shares them)
    std::deque<PointSet> points;     // likewise
    // The objects in the order they were added (their kind and index), built at commit():
    // the local origin is only known once everything is in.
    enum class Kind { Mesh, Curves, Points };
    std::vector<std::pair<Kind, std::size_t>> objects;
    std::vector<GeometryInfo> geometries;
    std::size_t primitives = 0;
    int channels = 1;
    bool moving = false; // some object has a Motion
    Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY}; // world space
    // Embree works in float. Far from the world's origin (georeferenced sets at 7e5, where a
    // float's step is 1/16) float world coordinates would move edges by more than a map
    // pixel, so Embree gets everything relative to this local origin, the centre of the
    // bounds: vertices and ray origins are translated in double, then rounded. t is unchanged.
    Vec3 origin{0, 0, 0};
    // The largest local coordinate of any vertex: with the ray's t, the scale of the float
    // coordinates Embree computes a hit's t from.
    float coordinateScale = 0.0f;

    void check(const char* what) const
    {
        const RTCError e = rtcGetDeviceError(device);
        if (e != RTC_ERROR_NONE) {
            DSM_THROW(SceneError, "Embree failed to " << what << ": " << embreeErrorText(e));
        }
    }

    // Registers @a geom under the next geomID with its tracer info (the filter unless
    // opaque), commits and attaches it; @a what names it in Embree's errors.
    void attachGeometry(RTCGeometry geom, const GeometryInfo& info, const std::string& what);
    // Hand object @a object to Embree, in local coordinates.
    void buildMesh(TriangleMesh& m, unsigned object);
    // A mesh's subdivision faces, as Embree's subdivision geometry (@a later: its motion's
    // later placements).
    void buildSubdivision(const TriangleMesh& m, const std::vector<TriangleMesh>& later, unsigned object);
    std::deque<std::vector<std::uint32_t>> faceStarts; // per subdivision geometry (GeometryInfo::faceStarts)
    void buildCurves(CurveSet& c, unsigned object);
    void buildPoints(PointSet& p, unsigned object);

    // Grows the world bounds by [a, b] and two more of the largest radius of @a xyzr (x y z
    // radius each): Embree ignores a flat curve or a disc closer to a ray's origin than its
    // diameter (measured: no hit from 1.99 radii, a hit from 2), and the bake starts rays on
    // these bounds.
    void growByRadii(const Vec3& a, const Vec3& b, const std::vector<float>& xyzr)
    {
        double maxRadius = 0.0;
        for (std::size_t i = 3; i < xyzr.size(); i += 4) {
            maxRadius = std::max(maxRadius, std::abs(double(xyzr[i])));
        }
        const Vec3 margin(2 * maxRadius, 2 * maxRadius, 2 * maxRadius);
        grow(a - margin, b + margin);
    }

    // x y z radius each to local coordinates in place (radii unchanged): the scene owns the
    // set, Embree shares the array, and nothing else reads its positions.
    void toLocal(std::vector<float>& xyzr) const
    {
        const double o[3] = {origin.x, origin.y, origin.z};
        for (std::size_t i = 0; i + 3 < xyzr.size(); i += 4) {
            for (int a = 0; a < 3; ++a) {
                xyzr[i + std::size_t(a)] = static_cast<float>(double(xyzr[i + std::size_t(a)]) - o[a]);
            }
        }
    }

    void grow(const Vec3& a, const Vec3& b)
    {
        lo = {std::min(lo.x, a.x), std::min(lo.y, a.y), std::min(lo.z, a.z)};
        hi = {std::max(hi.x, b.x), std::max(hi.y, b.y), std::max(hi.z, b.z)};
    }
};

struct SurfaceTracer::Impl
{
    // Embree passes this to the filter as its context; the base must come first.
    struct Context
    {
        RTCIntersectContext base;
        Impl* tracer;
    };

    const SurfaceScene::Impl* scene;
    SurfaceTraceSettings settings;
    LaneHits lanes[PACKET_SIZE];
    bool capped[PACKET_SIZE];
    // The hits kept so far, for the duplicate test: the index in LaneHits::hits, and the strand
    // of a curve hit once it was needed.
    struct KeptHit
    {
        std::uint32_t index;
        std::uint32_t strand;
    };
    static constexpr std::uint32_t UNKNOWN_STRAND = 0xFFFFFFFFu;
    std::vector<KeptHit> kept;
    SurfaceTransmittanceBuilder builder;

    void record(unsigned lane, const RawHit& hit)
    {
        LaneHits& buffer = lanes[lane];
        const std::size_t count = buffer.hits.size();
        if (count < settings.maxHitsPerRay) {
            buffer.keys.push_back(depthKey(hit.t) << 32 | count);
            buffer.hits.push_back(hit);
            return;
        }
        // Full: keep the nearest hits (the set does not depend on traversal order).
        capped[lane] = true;
        auto farthest = std::max_element(buffer.hits.begin(), buffer.hits.end(),
                                         [](const RawHit& a, const RawHit& b) { return hitLess(a, b); });
        if (hitLess(hit, *farthest)) {
            *farthest = hit;
            const std::size_t index = static_cast<std::size_t>(farthest - buffer.hits.begin());
            buffer.keys[index] = depthKey(hit.t) << 32 | index; // keys are still in record order
        }
    }

    static void filter(const RTCFilterFunctionNArguments* args)
    {
        Context* context = reinterpret_cast<Context*>(args->context);
        Impl& tracer = *context->tracer;
        const unsigned n = args->N;
        int* valid = args->valid;
        // A call carries one primitive's hits for the packet, usually on one or two lanes:
        // gather the valid lanes (-1) into a bit mask first, so that the loop below has no
        // unpredictable branch per lane. N <= 16: the tracer only casts rtcIntersect16.
        std::uint32_t lanesHit = 0;
        unsigned first = 0;
#if defined(__SSE2__)
        for (; first + 4 <= n; first += 4) {
            const __m128 four = _mm_castsi128_ps(_mm_loadu_si128(reinterpret_cast<const __m128i*>(valid + first)));
            lanesHit |= static_cast<std::uint32_t>(_mm_movemask_ps(four)) << first; // the sign bits
        }
#endif
        for (unsigned i = first; i < n; ++i) {
            lanesHit |= static_cast<std::uint32_t>(valid[i] == -1) << i;
        }
        while (lanesHit) {
            const unsigned i = static_cast<unsigned>(__builtin_ctz(lanesHit));
            lanesHit &= lanesHit - 1;
            RawHit hit;
            hit.t = RTCRayN_tfar(args->ray, n, i);
            hit.geomID = RTCHitN_geomID(args->hit, n, i);
            hit.primID = RTCHitN_primID(args->hit, n, i);
            hit.u = RTCHitN_u(args->hit, n, i);
            hit.v = RTCHitN_v(args->hit, n, i);
            tracer.record(RTCRayN_id(args->ray, n, i), hit);
            valid[i] = 0; // reject: traversal goes on and reports every hit
        }
    }

    float curveRadius(const GeometryInfo& g, unsigned primID) const
    {
        const CurveSet& c = *g.curves;
        const std::size_t first = c.segments[primID];
        float r = 0.0f;
        for (unsigned k = 0; k < g.curveVertices; ++k) {
            r = std::max(r, c.vertices[(first + k) * 4 + 3]);
        }
        return r;
    }

    // A face's corner indices into its mesh's positions: a triangle's 3, a quad's 4, a
    // subdivision face's own count.
    static std::pair<const std::uint32_t*, unsigned> corners(const GeometryInfo& g, unsigned prim)
    {
        const TriangleMesh& m = *g.mesh;
        if (g.faceStarts) {
            const std::uint32_t first = (*g.faceStarts)[prim];
            return {&m.subdivision.indices[first], (*g.faceStarts)[prim + 1] - first};
        }
        if (g.quads) {
            return {&m.quads[4 * std::size_t(prim)], 4u};
        }
        return {&m.triangles[3 * std::size_t(prim)], 3u};
    }

    // Whether two faces of one mesh (@a a and @a b are its triangle, quad or subdivision
    // geometries) share a corner: by index, or by position, since loaders keep separate
    // vertices along material and normal seams and Embree reports a ray through such a seam
    // once per face too.
    static bool sharesVertex(const GeometryInfo& a, unsigned primA, const GeometryInfo& b, unsigned primB)
    {
        const TriangleMesh& m = *a.mesh;
        const auto [ca, na] = corners(a, primA);
        const auto [cb, nb] = corners(b, primB);
        for (unsigned i = 0; i < na; ++i) {
            for (unsigned j = 0; j < nb; ++j) {
                if (ca[i] == cb[j]) {
                    return true;
                }
            }
        }
        for (unsigned i = 0; i < na; ++i) {
            const float* p = &m.positions[3 * std::size_t(ca[i])];
            for (unsigned j = 0; j < nb; ++j) {
                const float* q = &m.positions[3 * std::size_t(cb[j])];
                if (p[0] == q[0] && p[1] == q[1] && p[2] == q[2]) {
                    return true;
                }
            }
        }
        return false;
    }

    // How far a face's corners are from a ray's origin (max norm, world units): with t, the
    // size of the float differences Embree computes a hit's t from, so the scale of the
    // rounding two reports of one point on a shared edge can differ by. The scene-wide
    // coordinate scale only bounds it; a small face in a large scene gets its own.
    static double faceReach(const GeometryInfo& g, unsigned prim, const Vec3& origin)
    {
        const TriangleMesh& m = *g.mesh;
        const auto [corner, n] = corners(g, prim);
        double reach = 0.0;
        for (unsigned i = 0; i < n; ++i) {
            const float* p = &m.positions[3 * std::size_t(corner[i])];
            reach = std::max({reach, std::abs(p[0] - origin.x), std::abs(p[1] - origin.y), std::abs(p[2] - origin.z)});
        }
        return reach;
    }

    // Orders one ray's keys by depth. Hits at exactly one depth are then put in (geomID,
    // primID) order, which does not depend on the traversal.
    static void sortHits(LaneHits& lane)
    {
        const std::size_t n = lane.keys.size();
        std::uint64_t* keys = lane.keys.data();
        const std::vector<RawHit>& raw = lane.hits;
        // Embree visits the nearer BVH child first, so hits arrive nearly front to back:
        // insertion sort is close to linear on them (std::sort's partitioning is not).
        auto depthBits = [](std::uint64_t key) { return key >> 32; };
        bool ties = false; // hits at exactly one depth
        if (n > 256) {
            std::sort(keys, keys + n);
            for (std::size_t i = 1; i < n; ++i) {
                ties = ties || depthBits(keys[i]) == depthBits(keys[i - 1]);
            }
        } else {
            for (std::size_t i = 1; i < n; ++i) {
                const std::uint64_t key = keys[i];
                std::size_t j = i;
                for (; j > 0 && key < keys[j - 1]; --j) {
                    keys[j] = keys[j - 1];
                }
                keys[j] = key;
                // A hit at the depth of an earlier one lands right after it (its index is larger).
                ties = ties || (j > 0 && depthBits(keys[j - 1]) == depthBits(key));
            }
        }
        if (!ties) {
            return;
        }
        for (std::size_t first = 0; first + 1 < n;) { // rare: coincident surfaces, a shared edge
            std::size_t last = first + 1;
            while (last < n && depthBits(keys[last]) == depthBits(keys[first])) {
                ++last;
            }
            if (last - first > 1) {
                std::sort(keys + first, keys + last,
                          [&](std::uint64_t a, std::uint64_t b) {
                              return hitLess(raw[std::uint32_t(a)], raw[std::uint32_t(b)]);
                          });
            }
            first = last;
        }
    }

    // A hit's unit normal for shading: the face normal of a mesh, or facing the ray for hair
    // (computed here, after the fact, so that tracing for the bake never pays for it).
    static Vec3 normal(const GeometryInfo& g, unsigned primID, float hitU, float hitV, const Ray& ray)
    {
        if (!g.mesh) {
            return -ray.direction;
        }
        if (g.faceStarts) { // the limit surface's own normal at the hit
            float p[3], dpdu[3], dpdv[3];
            rtcInterpolate1(g.geometry, primID, hitU, hitV, RTC_BUFFER_TYPE_VERTEX, 0, p, dpdu, dpdv, 3);
            const Vec3 n = cross(Vec3(dpdu[0], dpdu[1], dpdu[2]), Vec3(dpdv[0], dpdv[1], dpdv[2]));
            const double len = length(n);
            return len > 0.0 ? n / len : -ray.direction;
        }
        const std::uint32_t* corner = g.quads ? &g.mesh->quads[4 * std::size_t(primID)]
                                              : &g.mesh->triangles[3 * std::size_t(primID)];
        auto p = [&](int k) {
            const float* v = &g.mesh->positions[3 * std::size_t(corner[k])];
            return Vec3(v[0], v[1], v[2]);
        };
        const Vec3 n = cross(p(1) - p(0), p(2) - p(0));
        const double len = length(n);
        return len > 0.0 ? n / len : -ray.direction;
    }

    // Sorts one ray's hits, removes the duplicates Embree reports (shared mesh edges and
    // vertices; a curve's entry and exit, and segments meeting at a joint), keeping
    // coincident hits of different objects, and hands each kept hit to @a sink as
    // (depth, opacity[3], geometry, the raw hit). The sink returns false when later hits no longer
    // matter.
    template <class Sink> void finishRay(const Ray& ray, LaneHits& lane, SurfaceTraceStats& stats, Sink&& sink)
    {
        sortHits(lane);
        const std::vector<RawHit>& raw = lane.hits;
        if (kept.size() < raw.size()) {
            kept.resize(raw.size()); // only grows: its first keptCount entries are this ray's
        }
        std::size_t keptCount = 0;
        std::uint64_t hitsKept = 0, duplicates = 0; // not in stats directly: the sink's stores may alias it
        const std::vector<GeometryInfo>& geometries = scene->geometries;
        for (const std::uint64_t key : lane.keys) {
            const std::uint32_t index = static_cast<std::uint32_t>(key);
            const RawHit& h = raw[index];
            const GeometryInfo& g = geometries[h.geomID];
            const double t = h.t;
            // Embree's duplicate reports of one point differ by the rounding of float
            // arithmetic on coordinates as large as max(|t|, coordinateScale): a few float
            // steps of that (measured up to 5; the default tolerance, 1e-6, is 8 to 17). A
            // relative window of t alone misses large faces near the ray's origin; a fixed
            // one merges separate surfaces far from the light. Curves add their crossing.
            double window = settings.meshDuplicateTolerance * std::max(std::abs(h.t), scene->coordinateScale);
            if (g.isCurve) {
                window += settings.curveCrossingRadii * curveRadius(g, h.primID);
            } else if (g.points) {
                window += settings.curveCrossingRadii * g.points->points[4 * std::size_t(h.primID) + 3];
            }
            // Strands are looked up only when a hit of the same object lies within the window
            // (the table is large and not in cache, unlike the vertices Embree just read).
            std::uint32_t strand = UNKNOWN_STRAND;
            bool duplicate = false;
            for (std::size_t j = keptCount; j-- > 0;) {
                KeptHit& k = kept[j];
                const RawHit& kh = raw[k.index];
                if (t - kh.t > window) {
                    break;
                }
                if (geometries[kh.geomID].object != g.object) {
                    continue;
                }
                if (g.points) {
                    // A sphere point's entry and exit: the same point, one crossing.
                    if (kh.primID == h.primID) {
                        duplicate = true;
                        break;
                    }
                    continue;
                }
                if (!g.isCurve) {
                    // Rare: two faces of one mesh within float precision of each other. A
                    // shared edge or vertex is reported once per face; other faces (the two
                    // sides of a thin closed box far away, coincident layers) are surfaces.
                    // (A subdivision face is tessellated into a grid of triangles, whose inner
                    // edges report a ray through them once per triangle: the face shares its
                    // corners with itself, so those are one hit too.)
                    const GeometryInfo& kg = geometries[kh.geomID];
                    if (sharesVertex(g, h.primID, kg, kh.primID) &&
                        t - kh.t <= settings.meshDuplicateTolerance *
                                        std::max({std::abs(t), faceReach(g, h.primID, ray.origin),
                                                  faceReach(kg, kh.primID, ray.origin)})) {
                        duplicate = true;
                        break;
                    }
                    continue;
                }
                if (strand == UNKNOWN_STRAND) {
                    strand = g.curves->segmentStrand[h.primID];
                }
                if (k.strand == UNKNOWN_STRAND) {
                    k.strand = g.curves->segmentStrand[kh.primID]; // one object is one curve set
                }
                if (k.strand == strand) {
                    duplicate = true;
                    break;
                }
            }
            if (duplicate) {
                ++duplicates;
                continue;
            }
            ++hitsKept;
            const float z = static_cast<float>(ray.depth(t));
            if (g.plainOpacity) { // the usual case: the object's opacity, validated in [0, 1]
                kept[keptCount++] = KeptHit{index, strand};
                if (!sink(z, g.opacity.data(), g, h) || g.stopsLight) {
                    break;
                }
                continue;
            }
            float factor = 1.0f;
            if (g.vertexOpacity) {
                rtcInterpolate0(g.geometry, h.primID, h.u, h.v, RTC_BUFFER_TYPE_VERTEX_ATTRIBUTE, 0, &factor, 1);
            }
            if (g.points && !g.points->pointOpacity.empty()) {
                factor *= g.points->pointOpacity[h.primID];
            }
            if (g.isCurve && !g.curves->strandOpacity.empty()) {
                if (strand == UNKNOWN_STRAND) {
                    strand = g.curves->segmentStrand[h.primID];
                }
                factor *= g.curves->strandOpacity[strand];
            }
            kept[keptCount++] = KeptHit{index, strand};
            float opacity[MAX_CHANNELS];
            for (int c = 0; c < MAX_CHANNELS; ++c) {
                opacity[c] = std::clamp(g.opacity[c] * factor, 0.0f, 1.0f);
            }
            // Hits recorded before Embree reached an opaque one may lie behind it: no light
            // gets there, so they are dropped rather than counted.
            const bool opaque = opacity[0] >= 1.0f && opacity[1] >= 1.0f && opacity[2] >= 1.0f;
            if (!sink(z, opacity, g, h) || opaque) {
                break;
            }
        }
        stats.hits += hitsKept;
        stats.duplicates += duplicates;
    }

    // Builds the packet, traverses it once, and leaves each lane's raw hits in lanes[k].
    void castPacket(const Ray* rays, int count, SurfaceTraceStats& stats)
    {
        alignas(64) RTCRayHit16 packet;
        alignas(64) int valid[PACKET_SIZE];
        const Vec3& origin = scene->origin;
        for (int k = 0; k < PACKET_SIZE; ++k) {
            lanes[k].clear();
            capped[k] = false;
            const Ray& r = rays[k < count ? k : 0];
            valid[k] = k < count ? -1 : 0;
            // In the scene's local coordinates, translated in double (see SurfaceScene::Impl).
            packet.ray.org_x[k] = static_cast<float>(r.origin.x - origin.x);
            packet.ray.org_y[k] = static_cast<float>(r.origin.y - origin.y);
            packet.ray.org_z[k] = static_cast<float>(r.origin.z - origin.z);
            packet.ray.dir_x[k] = static_cast<float>(r.direction.x);
            packet.ray.dir_y[k] = static_cast<float>(r.direction.y);
            packet.ray.dir_z[k] = static_cast<float>(r.direction.z);
            packet.ray.tnear[k] = static_cast<float>(r.tMin);
            packet.ray.tfar[k] = static_cast<float>(std::min(r.tMax, double(std::numeric_limits<float>::max())));
            packet.ray.time[k] = r.time;
            packet.ray.mask[k] = settings.receivers ? CASTERS | RECEIVERS : CASTERS;
            packet.ray.id[k] = static_cast<unsigned>(k);
            packet.ray.flags[k] = 0;
            packet.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
            packet.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
        }
        Context context;
        rtcInitIntersectContext(&context.base);
        context.base.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
        context.tracer = this;
        rtcIntersect16(valid, scene->scene, &context.base, &packet);
        for (int k = 0; k < count; ++k) {
            // Opaque geometry has no filter: Embree keeps its nearest hit and culls what lies
            // behind it, which is exact early termination (T = 0 there).
            if (packet.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID) {
                record(static_cast<unsigned>(k), RawHit{packet.ray.tfar[k], packet.hit.geomID[k], packet.hit.primID[k],
                                                        packet.hit.u[k], packet.hit.v[k]});
                ++stats.opaqueStops;
            }
            stats.rawHits += lanes[k].hits.size();
            stats.cappedRays += capped[k];
        }
        stats.rays += static_cast<std::uint64_t>(count);
    }
};

SurfaceTracer::SurfaceTracer(const SurfaceScene& scene, const SurfaceTraceSettings& settings)
    : mImpl(std::make_unique<Impl>())
{
    mImpl->scene = scene.mImpl.get();
    mImpl->settings = settings;
    if (settings.maxHitsPerRay < 1) {
        DSM_THROW(ValueError, "maxHitsPerRay is 0; expected at least 1");
    }
    for (auto& lane : mImpl->lanes) {
        lane.hits.reserve(std::min<std::size_t>(settings.maxHitsPerRay, 64));
        lane.keys.reserve(std::min<std::size_t>(settings.maxHitsPerRay, 64));
    }
}

SurfaceTracer::~SurfaceTracer() = default;

void SurfaceTracer::trace(const Ray* rays, int count, std::vector<SurfaceHit>* hits)
{
    traceWithNormals(rays, count, hits, nullptr);
}

void SurfaceTracer::traceWithNormals(const Ray* rays, int count, std::vector<SurfaceHit>* hits,
                                     std::vector<Vec3>* normals)
{
    Impl& impl = *mImpl;
    impl.castPacket(rays, count, mStats);
    for (int k = 0; k < count; ++k) {
        hits[k].clear();
        if (normals) {
            normals[k].clear();
        }
        impl.finishRay(rays[k], impl.lanes[k], mStats,
                       [&](float z, const float* opacity, const GeometryInfo& g, const RawHit& hit) {
                           SurfaceHit s;
                           s.z = z;
                           std::copy(opacity, opacity + MAX_CHANNELS, s.opacity.begin());
                           hits[k].push_back(s);
                           if (normals) {
                               normals[k].push_back(Impl::normal(g, hit.primID, hit.u, hit.v, rays[k]));
                           }
                           return true;
                       });
    }
}

void SurfaceTracer::traceTransmittance(const Ray* rays, int count, int channels, float cutoff,
                                       TransmittanceFunction* out)
{
    // The bake's path: kept hits go straight into the function, and a ray's remaining hits
    // are skipped (no duplicate test, no opacity lookup) once its energy is at the cutoff.
    Impl& impl = *mImpl;
    impl.castPacket(rays, count, mStats);
    for (int k = 0; k < count; ++k) {
        impl.builder.begin(out[k], channels, cutoff, impl.lanes[k].hits.size());
        impl.finishRay(rays[k], impl.lanes[k], mStats,
                       [&](float z, const float* opacity, const GeometryInfo&, const RawHit&) {
                           return impl.builder.addHit(z, opacity);
                       });
        impl.builder.finish();
    }
}

SurfaceScene::SurfaceScene() : mImpl(std::make_unique<Impl>())
{
    mImpl->device = rtcNewDevice(nullptr);
    if (!mImpl->device) {
        DSM_THROW(SceneError, "Embree could not create a device: " << embreeErrorText(rtcGetDeviceError(nullptr)));
    }
    mImpl->scene = rtcNewScene(mImpl->device);
    // Robust traversal: no light leaks through the edges between triangles.
    rtcSetSceneFlags(mImpl->scene, RTC_SCENE_FLAG_ROBUST);
    // Not HIGH: its spatial splits can report one hit more than once.
    rtcSetSceneBuildQuality(mImpl->scene, RTC_BUILD_QUALITY_MEDIUM);
    mImpl->check("create a scene");
}

SurfaceScene::~SurfaceScene()
{
    if (mImpl->scene) {
        rtcReleaseScene(mImpl->scene);
    }
    if (mImpl->device) {
        rtcReleaseDevice(mImpl->device);
    }
}

namespace {

bool allOne(const std::vector<float>& values)
{
    return std::all_of(values.begin(), values.end(), [](float v) { return v >= 1.0f; });
}

// Gives @a geom per-vertex opacity as an interpolated attribute in slot 0, unless there is
// none or it is 1 everywhere; returns whether it did.
bool setVertexOpacity(RTCGeometry geom, const std::vector<float>& opacity)
{
    if (opacity.empty() || allOne(opacity)) {
        return false;
    }
    rtcSetGeometryVertexAttributeCount(geom, 1);
    float* attribute = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX_ATTRIBUTE, 0,
                                                                   RTC_FORMAT_FLOAT, sizeof(float), opacity.size()));
    std::copy(opacity.begin(), opacity.end(), attribute);
    return true;
}

} // namespace

void SurfaceScene::Impl::attachGeometry(RTCGeometry geom, const GeometryInfo& info, const std::string& what)
{
    const unsigned id = static_cast<unsigned>(geometries.size());
    geometries.push_back(info);
    if (!info.opaque) {
        rtcSetGeometryIntersectFilterFunction(geom, &SurfaceTracer::Impl::filter);
    }
    rtcSetGeometryMask(geom, info.castsShadows ? CASTERS | RECEIVERS : RECEIVERS);
    rtcCommitGeometry(geom);
    rtcAttachGeometryByID(scene, geom, id);
    rtcReleaseGeometry(geom); // the scene holds it
    check(what.c_str());
}

void SurfaceScene::addMesh(TriangleMesh mesh)
{
    Impl& impl = *mImpl;
    if (impl.committed || impl.built) {
        DSM_THROW(SceneError, "cannot add mesh '" << mesh.name << "': the surface scene is already committed");
    }
    validate(mesh);
    if (mesh.faceCount() == 0) {
        return;
    }
    impl.moving = impl.moving || !mesh.motion.empty();
    impl.meshes.push_back(std::move(mesh));
    const TriangleMesh& m = impl.meshes.back();
    impl.objects.emplace_back(Impl::Kind::Mesh, impl.meshes.size() - 1);
    Vec3 lo, hi;
    dsm::bounds(m, lo, hi);
    impl.grow(lo, hi);
    impl.primitives += m.faceCount();
    if (!isGrey(m.opacity) && m.castsShadows) { // a map needs colour only for coloured shadows
        impl.channels = 3;
    }
}

// Motion blur: a moving object's arrays become its placement at the shutter's open (what
// the duplicate tests and the tracer's normals read, as for any object) and its later
// placements go to Embree as further time steps, each Embree's own buffer.
namespace {

template <class Geometry> std::vector<Geometry> laterPlacements(Geometry& g)
{
    std::vector<Geometry> later;
    for (std::size_t k = 1; k < g.motion.size(); ++k) {
        later.push_back(placedAt(g, k));
    }
    if (!g.motion.empty()) {
        g = placedAt(g, 0);
    }
    return later;
}

// @a steps time steps (1: still) spread over the shutter times [start, end], which overlap
// the shutter [0, 1] (validate() checks it).
void setTimeSteps(RTCGeometry geom, std::size_t steps, float start, float end)
{
    rtcSetGeometryTimeStepCount(geom, static_cast<unsigned>(steps));
    if (steps < 2) {
        return;
    }
    // Embree 3.13's motion-blur builder fails an assertion when a step between the first and
    // the last lands within float rounding of the shutter's open or close (time="-0.1 2.1"
    // with 3 steps: the middle one at 1.0000001), so such a range is moved by 3e-5 of the
    // shutter, far below anything a map can show.
    auto nearEdge = [&](float s, float e) {
        for (std::size_t k = 1; k + 1 < steps; ++k) {
            const double t = s + (double(e) - s) * double(k) / double(steps - 1);
            if (std::abs(t) < 1e-5 || std::abs(t - 1.0) < 1e-5) {
                return true;
            }
        }
        return false;
    };
    if (nearEdge(start, end)) {
        start += 3e-5f;
        end += 3e-5f;
    }
    rtcSetGeometryTimeRange(geom, start, end);
}

// A buffer of Embree's own for time step @a slot.
float* newBuffer(RTCGeometry geom, RTCBufferType type, unsigned slot, RTCFormat format, unsigned width,
                 std::size_t count, const std::string& what)
{
    float* out = static_cast<float*>(rtcSetNewGeometryBuffer(geom, type, slot, format, width * sizeof(float), count));
    if (!out) {
        DSM_THROW(SceneError, what << ": Embree could not allocate a buffer of " << count << " elements");
    }
    return out;
}

} // namespace

void SurfaceScene::Impl::buildMesh(TriangleMesh& m, unsigned object)
{
    const std::vector<TriangleMesh> later = laterPlacements(m);
    // Triangles and quads are separate Embree geometries sharing the object's opacity.
    auto attach = [&](bool quads) {
        const std::vector<std::uint32_t>& indices = quads ? m.quads : m.triangles;
        const unsigned corners = quads ? 4u : 3u;
        if (indices.empty()) {
            return;
        }
        RTCGeometry geom = rtcNewGeometry(device, quads ? RTC_GEOMETRY_TYPE_QUAD : RTC_GEOMETRY_TYPE_TRIANGLE);
        setTimeSteps(geom, later.size() + 1, m.motionStart, m.motionEnd);
        const double o[3] = {origin.x, origin.y, origin.z};
        for (std::size_t step = 0; step <= later.size(); ++step) {
            const std::vector<float>& positions = step == 0 ? m.positions : later[step - 1].positions;
            float* vertices = newBuffer(geom, RTC_BUFFER_TYPE_VERTEX, static_cast<unsigned>(step), RTC_FORMAT_FLOAT3,
                                        3, m.vertexCount(), "add mesh '" + m.name + "'");
            for (std::size_t i = 0; i < positions.size(); ++i) {
                vertices[i] = static_cast<float>(double(positions[i]) - o[i % 3]);
            }
        }
        unsigned* index = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
            geom, RTC_BUFFER_TYPE_INDEX, 0, quads ? RTC_FORMAT_UINT4 : RTC_FORMAT_UINT3, corners * sizeof(unsigned),
            indices.size() / corners));
        std::copy(indices.begin(), indices.end(), index);

        GeometryInfo info;
        info.geometry = geom;
        info.object = object;
        info.mesh = &m; // world positions, for face normals and the duplicate test
        info.castsShadows = m.castsShadows;
        info.quads = quads;
        info.opacity = m.opacity;
        info.vertexOpacity = setVertexOpacity(geom, m.vertexOpacity);
        info.opaque = m.opacity == Rgb{1, 1, 1} && !info.vertexOpacity;
        info.plainOpacity = !info.vertexOpacity;
        info.stopsLight = info.opaque;
        attachGeometry(geom, info, "add mesh '" + m.name + "'");
    };
    attach(false);
    attach(true);
    if (!m.subdivision.empty()) {
        buildSubdivision(m, later, object);
    }
}

void SurfaceScene::Impl::buildSubdivision(const TriangleMesh& m, const std::vector<TriangleMesh>& later, unsigned object)
{
    const SubdivisionFaces& sd = m.subdivision;
    const std::string what = "add subdivision faces of mesh '" + m.name + "'";
    RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_SUBDIVISION);
    setTimeSteps(geom, later.size() + 1, m.motionStart, m.motionEnd);
    const double o[3] = {origin.x, origin.y, origin.z};
    for (std::size_t step = 0; step <= later.size(); ++step) {
        const std::vector<float>& positions = step == 0 ? m.positions : later[step - 1].positions;
        float* vertices =
            newBuffer(geom, RTC_BUFFER_TYPE_VERTEX, static_cast<unsigned>(step), RTC_FORMAT_FLOAT3, 3, m.vertexCount(), what);
        for (std::size_t i = 0; i < positions.size(); ++i) {
            vertices[i] = static_cast<float>(double(positions[i]) - o[i % 3]);
        }
    }
    auto copyUints = [&](RTCBufferType type, const std::vector<std::uint32_t>& data, unsigned width) {
        if (data.empty()) {
            return;
        }
        void* out = rtcSetNewGeometryBuffer(geom, type, 0, width == 2 ? RTC_FORMAT_UINT2 : RTC_FORMAT_UINT,
                                            width * sizeof(std::uint32_t), data.size() / width);
        if (!out) {
            DSM_THROW(SceneError, what << ": Embree could not allocate a buffer of " << data.size() << " indices");
        }
        std::copy(data.begin(), data.end(), static_cast<std::uint32_t*>(out));
    };
    auto copyFloats = [&](RTCBufferType type, const std::vector<float>& data) {
        if (!data.empty()) {
            float* out = newBuffer(geom, type, 0, RTC_FORMAT_FLOAT, 1, data.size(), what);
            std::copy(data.begin(), data.end(), out);
        }
    };
    copyUints(RTC_BUFFER_TYPE_FACE, sd.faceSizes, 1);
    copyUints(RTC_BUFFER_TYPE_INDEX, sd.indices, 1);
    copyUints(RTC_BUFFER_TYPE_HOLE, sd.holes, 1);
    copyUints(RTC_BUFFER_TYPE_EDGE_CREASE_INDEX, sd.edgeCreases, 2);
    copyFloats(RTC_BUFFER_TYPE_EDGE_CREASE_WEIGHT, sd.edgeCreaseWeights);
    copyUints(RTC_BUFFER_TYPE_VERTEX_CREASE_INDEX, sd.vertexCreases, 1);
    copyFloats(RTC_BUFFER_TYPE_VERTEX_CREASE_WEIGHT, sd.vertexCreaseWeights);
    static const RTCSubdivisionMode modes[] = {RTC_SUBDIVISION_MODE_NO_BOUNDARY, RTC_SUBDIVISION_MODE_SMOOTH_BOUNDARY,
                                               RTC_SUBDIVISION_MODE_PIN_CORNERS, RTC_SUBDIVISION_MODE_PIN_BOUNDARY,
                                               RTC_SUBDIVISION_MODE_PIN_ALL};
    rtcSetGeometrySubdivisionMode(geom, 0, modes[static_cast<int>(sd.boundary)]);
    rtcSetGeometryTessellationRate(geom, SubdivisionFaces::TESSELLATION_RATE);

    faceStarts.emplace_back(sd.faceSizes.size() + 1, 0u);
    std::vector<std::uint32_t>& starts = faceStarts.back();
    for (std::size_t f = 0; f < sd.faceSizes.size(); ++f) {
        starts[f + 1] = starts[f] + sd.faceSizes[f];
    }
    GeometryInfo info;
    info.geometry = geom;
    info.object = object;
    info.mesh = &m;
    info.castsShadows = m.castsShadows;
    info.faceStarts = &starts;
    info.opacity = m.opacity;
    info.opaque = m.opacity == Rgb{1, 1, 1};
    info.plainOpacity = true; // validate() refuses per-vertex opacity here
    info.stopsLight = info.opaque;
    attachGeometry(geom, info, what);
}

void SurfaceScene::addCurves(CurveSet curves)
{
    Impl& impl = *mImpl;
    if (impl.committed || impl.built) {
        DSM_THROW(SceneError, "cannot add curves '" << curves.name << "': the surface scene is already committed");
    }
    validate(curves);
    if (curves.segmentCount() == 0) {
        return;
    }
    impl.moving = impl.moving || !curves.motion.empty();
    impl.curves.push_back(std::move(curves));
    const CurveSet& c = impl.curves.back();
    impl.objects.emplace_back(Impl::Kind::Curves, impl.curves.size() - 1);
    Vec3 lo, hi;
    dsm::bounds(c, lo, hi);
    impl.growByRadii(lo, hi, c.vertices);
    for (std::size_t step = 0; step < c.motion.size(); ++step) { // radii as placed
        impl.growByRadii(lo, hi, placedAt(c, step).vertices);
    }
    impl.primitives += c.segmentCount();
    if (!isGrey(c.opacity) && c.castsShadows) {
        impl.channels = 3;
    }
}

void SurfaceScene::Impl::buildCurves(CurveSet& c, unsigned object)
{
    // Embree's geometry type for each basis, by shape: flat, round, normal-oriented (none
    // for linear curves: validate() refuses them).
    struct Types
    {
        RTCGeometryType flat, round, oriented;
    };
    Types types{RTC_GEOMETRY_TYPE_FLAT_LINEAR_CURVE, RTC_GEOMETRY_TYPE_ROUND_LINEAR_CURVE,
                RTC_GEOMETRY_TYPE_FLAT_LINEAR_CURVE};
    switch (c.basis) {
    case CurveBasis::Linear: break;
    case CurveBasis::BSpline:
        types = {RTC_GEOMETRY_TYPE_FLAT_BSPLINE_CURVE, RTC_GEOMETRY_TYPE_ROUND_BSPLINE_CURVE,
                 RTC_GEOMETRY_TYPE_NORMAL_ORIENTED_BSPLINE_CURVE};
        break;
    case CurveBasis::Bezier:
        types = {RTC_GEOMETRY_TYPE_FLAT_BEZIER_CURVE, RTC_GEOMETRY_TYPE_ROUND_BEZIER_CURVE,
                 RTC_GEOMETRY_TYPE_NORMAL_ORIENTED_BEZIER_CURVE};
        break;
    case CurveBasis::CatmullRom:
        types = {RTC_GEOMETRY_TYPE_FLAT_CATMULL_ROM_CURVE, RTC_GEOMETRY_TYPE_ROUND_CATMULL_ROM_CURVE,
                 RTC_GEOMETRY_TYPE_NORMAL_ORIENTED_CATMULL_ROM_CURVE};
        break;
    case CurveBasis::Hermite:
        types = {RTC_GEOMETRY_TYPE_FLAT_HERMITE_CURVE, RTC_GEOMETRY_TYPE_ROUND_HERMITE_CURVE,
                 RTC_GEOMETRY_TYPE_NORMAL_ORIENTED_HERMITE_CURVE};
        break;
    }
    const RTCGeometryType type = c.shape == CurveShape::Flat    ? types.flat
                                 : c.shape == CurveShape::Round ? types.round
                                                                : types.oriented;
    std::vector<CurveSet> later = laterPlacements(c);
    toLocal(c.vertices);
    RTCGeometry geom = rtcNewGeometry(device, type);
    setTimeSteps(geom, later.size() + 1, c.motionStart, c.motionEnd);
    // Embree reads our vertex and index arrays in place (the deque keeps them alive and put):
    // hair is the bulk of a fur scene's memory, and the duplicate test's radius lookups then
    // find in cache the vertices Embree has just intersected. A float4 vertex is 16 bytes, the
    // load Embree needs at the last element.
    rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, c.vertices.data(), 0,
                               4 * sizeof(float), c.vertexCount());
    rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT, c.segments.data(), 0,
                               sizeof(std::uint32_t), c.segmentCount());
    // Later time steps' control vertices, and every step's per-vertex directions, go into
    // Embree's own (padded) buffers: a float3 array of ours would be read 4 bytes past its end.
    const std::string what = "add curves '" + c.name + "'";
    for (std::size_t step = 1; step <= later.size(); ++step) {
        std::vector<float>& vertices = later[step - 1].vertices;
        toLocal(vertices);
        float* out = newBuffer(geom, RTC_BUFFER_TYPE_VERTEX, static_cast<unsigned>(step), RTC_FORMAT_FLOAT4, 4,
                               c.vertexCount(), what);
        std::copy(vertices.begin(), vertices.end(), out);
    }
    for (std::size_t step = 0; step <= later.size(); ++step) {
        const CurveSet& placed = step == 0 ? c : later[step - 1];
        const unsigned slot = static_cast<unsigned>(step);
        auto copyBuffer = [&](RTCBufferType bufferType, RTCFormat format, const std::vector<float>& data,
                              unsigned width) {
            float* out = newBuffer(geom, bufferType, slot, format, width, c.vertexCount(), what);
            std::copy(data.begin(), data.end(), out);
        };
        if (c.basis == CurveBasis::Hermite) {
            copyBuffer(RTC_BUFFER_TYPE_TANGENT, RTC_FORMAT_FLOAT4, placed.tangents, 4);
        }
        if (c.shape == CurveShape::NormalOriented) {
            copyBuffer(RTC_BUFFER_TYPE_NORMAL, RTC_FORMAT_FLOAT3, placed.normals, 3);
            if (c.basis == CurveBasis::Hermite) {
                copyBuffer(RTC_BUFFER_TYPE_NORMAL_DERIVATIVE, RTC_FORMAT_FLOAT3, placed.normalDerivatives, 3);
            }
        }
    }

    GeometryInfo info;
    info.object = object;
    info.isCurve = true;
    info.curves = &c;
    info.castsShadows = c.castsShadows;
    info.curveVertices = curveSpan(c.basis);
    info.geometry = geom;
    info.opacity = c.opacity;
    info.vertexOpacity = setVertexOpacity(geom, c.vertexOpacity);
    // Even opaque hair gets the filter: a round curve's two reports per crossing and the
    // joints must be merged before Embree picks a nearest hit.
    info.opaque = false;
    info.plainOpacity = !info.vertexOpacity && c.strandOpacity.empty();
    info.stopsLight = info.plainOpacity && c.opacity == Rgb{1, 1, 1};
    attachGeometry(geom, info, "add curves '" + c.name + "'");
}

void SurfaceScene::addPoints(PointSet points)
{
    Impl& impl = *mImpl;
    if (impl.committed || impl.built) {
        DSM_THROW(SceneError, "cannot add points '" << points.name << "': the surface scene is already committed");
    }
    validate(points);
    if (points.count() == 0) {
        return;
    }
    impl.moving = impl.moving || !points.motion.empty();
    impl.points.push_back(std::move(points));
    const PointSet& p = impl.points.back();
    impl.objects.emplace_back(Impl::Kind::Points, impl.points.size() - 1);
    Vec3 lo, hi;
    dsm::bounds(p, lo, hi);
    impl.growByRadii(lo, hi, p.points);
    for (std::size_t step = 0; step < p.motion.size(); ++step) { // radii as placed
        impl.growByRadii(lo, hi, placedAt(p, step).points);
    }
    impl.primitives += p.count();
    if (!isGrey(p.opacity) && p.castsShadows) {
        impl.channels = 3;
    }
}

void SurfaceScene::Impl::buildPoints(PointSet& p, unsigned object)
{
    std::vector<PointSet> later = laterPlacements(p);
    toLocal(p.points);
    RTCGeometry geom = rtcNewGeometry(device, p.shape == PointShape::Sphere ? RTC_GEOMETRY_TYPE_SPHERE_POINT
                                              : p.shape == PointShape::Disc ? RTC_GEOMETRY_TYPE_DISC_POINT
                                                                            : RTC_GEOMETRY_TYPE_ORIENTED_DISC_POINT);
    setTimeSteps(geom, later.size() + 1, p.motionStart, p.motionEnd);
    rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, p.points.data(), 0,
                               4 * sizeof(float), p.count());
    const std::string what = "add points '" + p.name + "'";
    for (std::size_t step = 1; step <= later.size(); ++step) {
        toLocal(later[step - 1].points);
        float* out = newBuffer(geom, RTC_BUFFER_TYPE_VERTEX, static_cast<unsigned>(step), RTC_FORMAT_FLOAT4, 4,
                               p.count(), what);
        std::copy(later[step - 1].points.begin(), later[step - 1].points.end(), out);
    }
    if (p.shape == PointShape::OrientedDisc) {
        for (std::size_t step = 0; step <= later.size(); ++step) {
            const std::vector<float>& normals = step == 0 ? p.normals : later[step - 1].normals;
            float* out = newBuffer(geom, RTC_BUFFER_TYPE_NORMAL, static_cast<unsigned>(step), RTC_FORMAT_FLOAT3, 3,
                                   p.count(), what);
            std::copy(normals.begin(), normals.end(), out);
        }
    }
    GeometryInfo info;
    info.object = object;
    info.points = &p;
    info.castsShadows = p.castsShadows;
    info.geometry = geom;
    info.opacity = p.opacity;
    // A sphere's entry and exit must be merged before Embree picks a nearest hit.
    info.opaque = false;
    info.plainOpacity = p.pointOpacity.empty();
    info.stopsLight = info.plainOpacity && p.opacity == Rgb{1, 1, 1};
    attachGeometry(geom, info, "add points '" + p.name + "'");
}

void SurfaceScene::commit()
{
    Impl& impl = *mImpl;
    if (impl.committed) {
        return;
    }
    if (impl.built) {
        DSM_THROW(SceneError, "the surface scene failed to commit before; build a new one");
    }
    impl.built = true;
    // 1. The local origin and the scale of local coordinates, from the world bounds.
    if (!impl.objects.empty()) {
        impl.origin = (impl.lo + impl.hi) * 0.5;
        const Vec3 half = (impl.hi - impl.lo) * 0.5;
        impl.coordinateScale = static_cast<float>(std::max({half.x, half.y, half.z}));
    }
    // 2. Every object, in the order it was added (its object number).
    for (std::size_t k = 0; k < impl.objects.size(); ++k) {
        const auto [kind, index] = impl.objects[k];
        if (kind == Impl::Kind::Curves) {
            impl.buildCurves(impl.curves[index], static_cast<unsigned>(k));
        } else if (kind == Impl::Kind::Points) {
            impl.buildPoints(impl.points[index], static_cast<unsigned>(k));
        } else {
            impl.buildMesh(impl.meshes[index], static_cast<unsigned>(k));
        }
    }
    // 3. The acceleration structure.
    rtcCommitScene(impl.scene);
    impl.check("build the surface acceleration structure");
    impl.committed = true;
}

bool SurfaceScene::empty() const { return mImpl->objects.empty(); }
int SurfaceScene::channels() const { return mImpl->channels; }
bool SurfaceScene::moving() const { return mImpl->moving; }
std::size_t SurfaceScene::meshCount() const { return mImpl->meshes.size(); }
std::size_t SurfaceScene::curveSetCount() const { return mImpl->curves.size(); }
std::size_t SurfaceScene::primitiveCount() const { return mImpl->primitives; }

void SurfaceScene::bounds(Vec3& lo, Vec3& hi) const
{
    lo = mImpl->lo;
    hi = mImpl->hi;
}

std::unique_ptr<SurfaceHitTracer> SurfaceScene::makeTracer(const SurfaceTraceSettings& settings) const
{
    return makeSurfaceTracer(settings);
}

std::unique_ptr<SurfaceTracer> SurfaceScene::makeSurfaceTracer(const SurfaceTraceSettings& settings) const
{
    if (!mImpl->committed) {
        DSM_THROW(SceneError, "the surface scene must be committed before tracing");
    }
    return std::unique_ptr<SurfaceTracer>(new SurfaceTracer(*this, settings));
}

} // namespace dsm
