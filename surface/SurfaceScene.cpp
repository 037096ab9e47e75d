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
    RTCGeometry geometry = nullptr;
    const CurveSet* curves = nullptr;
    unsigned curveVertices = 2;     // control vertices per segment
    const TriangleMesh* mesh = nullptr; // for face normals
    bool quads = false;
    unsigned object = 0; // the scene object: a mesh's triangles and quads share it
};

struct RawHit
{
    float t;
    unsigned geomID;
    unsigned primID;
    float u, v;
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
    std::deque<TriangleMesh> meshes; // deques: stable addresses for GeometryInfo pointers
    std::deque<CurveSet> curves;
    std::vector<GeometryInfo> geometries;
    std::size_t primitives = 0;
    int channels = 1;
    Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};

    void check(const char* what) const
    {
        const RTCError e = rtcGetDeviceError(device);
        if (e != RTC_ERROR_NONE) {
            DSM_THROW(SceneError, "Embree failed to " << what << ": " << embreeErrorText(e));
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
    std::vector<RawHit> lanes[PACKET_SIZE];
    bool capped[PACKET_SIZE];
    std::vector<std::uint64_t> order;  // one ray's hits in depth order (see sortHits)
    std::vector<std::uint32_t> kept;   // indices of the hits kept so far, for the duplicate test
    SurfaceTransmittanceBuilder builder;

    void record(unsigned lane, const RawHit& hit)
    {
        std::vector<RawHit>& buffer = lanes[lane];
        if (buffer.size() < settings.maxHitsPerRay) {
            buffer.push_back(hit);
            return;
        }
        // Full: keep the nearest hits (the set does not depend on traversal order).
        capped[lane] = true;
        auto farthest = std::max_element(buffer.begin(), buffer.end(),
                                         [](const RawHit& a, const RawHit& b) { return hitLess(a, b); });
        if (hitLess(hit, *farthest)) {
            *farthest = hit;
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
        // unpredictable branch per lane.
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

    // Orders one ray's hits by depth into `order`, as 64-bit keys: the depth's bits (made
    // order-preserving) above the hit's index in @a raw. Sorting keys moves 8 bytes instead
    // of a whole hit, and one integer compare replaces three. Hits at exactly one depth are
    // then put in (geomID, primID) order, which does not depend on the traversal.
    void sortHits(const std::vector<RawHit>& raw)
    {
        const std::size_t n = raw.size();
        order.resize(n);
        for (std::size_t i = 0; i < n; ++i) {
            std::uint32_t bits;
            std::memcpy(&bits, &raw[i].t, sizeof bits);
            bits = (bits & 0x80000000u) ? ~bits : (bits | 0x80000000u);
            order[i] = (std::uint64_t(bits) << 32) | std::uint64_t(i);
        }
        // Embree visits the nearer BVH child first, so hits arrive nearly front to back:
        // insertion sort is close to linear on them (std::sort's partitioning is not).
        auto depthBits = [](std::uint64_t key) { return key >> 32; };
        bool ties = false; // hits at exactly one depth
        if (n > 256) {
            std::sort(order.begin(), order.end());
            for (std::size_t i = 1; i < n; ++i) {
                ties = ties || depthBits(order[i]) == depthBits(order[i - 1]);
            }
        } else {
            for (std::size_t i = 1; i < n; ++i) {
                const std::uint64_t key = order[i];
                std::size_t j = i;
                for (; j > 0 && key < order[j - 1]; --j) {
                    order[j] = order[j - 1];
                }
                order[j] = key;
                // A hit at the depth of an earlier one lands right after it (its index is larger).
                ties = ties || (j > 0 && depthBits(order[j - 1]) == depthBits(key));
            }
        }
        if (!ties) {
            return;
        }
        for (std::size_t first = 0; first + 1 < n;) { // rare: coincident surfaces, a shared edge
            std::size_t last = first + 1;
            while (last < n && depthBits(order[last]) == depthBits(order[first])) {
                ++last;
            }
            if (last - first > 1) {
                std::sort(order.begin() + std::ptrdiff_t(first), order.begin() + std::ptrdiff_t(last),
                          [&](std::uint64_t a, std::uint64_t b) {
                              return hitLess(raw[std::uint32_t(a)], raw[std::uint32_t(b)]);
                          });
            }
            first = last;
        }
    }

    // A hit's unit normal for shading: the face normal of a mesh, or facing the ray for hair
    // (computed here, after the fact, so that tracing for the bake never pays for it).
    static Vec3 normal(const GeometryInfo& g, unsigned primID, const Ray& ray)
    {
        if (!g.mesh) {
            return -ray.direction;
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
    // (SurfaceHit, geometry, primID). The sink returns false when later hits no longer matter.
    template <class Sink> void finishRay(const Ray& ray, std::vector<RawHit>& raw, SurfaceTraceStats& stats, Sink&& sink)
    {
        sortHits(raw);
        kept.clear();
        const std::vector<GeometryInfo>& geometries = scene->geometries;
        for (const std::uint64_t key : order) {
            const std::uint32_t index = static_cast<std::uint32_t>(key);
            const RawHit& h = raw[index];
            const GeometryInfo& g = geometries[h.geomID];
            const double t = h.t;
            double window;
            unsigned strand = 0;
            if (g.isCurve) {
                window = settings.curveCrossingRadii * curveRadius(g, h.primID);
                strand = g.curves->segmentStrand[h.primID];
            } else {
                window = settings.meshDuplicateTolerance * std::max(1.0, std::abs(t));
            }
            bool duplicate = false;
            for (std::size_t j = kept.size(); j-- > 0;) {
                const RawHit& k = raw[kept[j]];
                if (t - k.t > window) {
                    break;
                }
                if (geometries[k.geomID].object == g.object &&
                    (!g.isCurve || g.curves->segmentStrand[k.primID] == strand)) {
                    duplicate = true;
                    break;
                }
            }
            if (duplicate) {
                ++stats.duplicates;
                continue;
            }
            kept.push_back(index);
            ++stats.hits;
            float factor = 1.0f;
            if (g.vertexOpacity) {
                rtcInterpolate0(g.geometry, h.primID, h.u, h.v, RTC_BUFFER_TYPE_VERTEX_ATTRIBUTE, 0, &factor, 1);
            }
            if (g.isCurve && !g.curves->strandOpacity.empty()) {
                factor *= g.curves->strandOpacity[strand];
            }
            SurfaceHit s;
            s.z = static_cast<float>(ray.depth(t));
            if (factor == 1.0f) {
                s.opacity = g.opacity; // validated in [0, 1] when the object was added
            } else {
                for (int c = 0; c < 3; ++c) {
                    s.opacity[c] = std::clamp(g.opacity[c] * factor, 0.0f, 1.0f);
                }
            }
            // Hits recorded before Embree reached an opaque one may lie behind it: no light
            // gets there, so they are dropped rather than counted.
            const bool opaque = s.opacity[0] >= 1.0f && s.opacity[1] >= 1.0f && s.opacity[2] >= 1.0f;
            if (!sink(s, g, h.primID) || opaque) {
                break;
            }
        }
    }

    // Builds the packet, traverses it once, and leaves each lane's raw hits in lanes[k].
    void castPacket(const Ray* rays, int count, SurfaceTraceStats& stats)
    {
        alignas(64) RTCRayHit16 packet;
        alignas(64) int valid[PACKET_SIZE];
        for (int k = 0; k < PACKET_SIZE; ++k) {
            lanes[k].clear();
            capped[k] = false;
            const Ray& r = rays[k < count ? k : 0];
            valid[k] = k < count ? -1 : 0;
            packet.ray.org_x[k] = static_cast<float>(r.origin.x);
            packet.ray.org_y[k] = static_cast<float>(r.origin.y);
            packet.ray.org_z[k] = static_cast<float>(r.origin.z);
            packet.ray.dir_x[k] = static_cast<float>(r.direction.x);
            packet.ray.dir_y[k] = static_cast<float>(r.direction.y);
            packet.ray.dir_z[k] = static_cast<float>(r.direction.z);
            packet.ray.tnear[k] = static_cast<float>(r.tMin);
            packet.ray.tfar[k] = static_cast<float>(std::min(r.tMax, double(std::numeric_limits<float>::max())));
            packet.ray.time[k] = 0.0f;
            packet.ray.mask[k] = 0xFFFFFFFFu;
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
            stats.rawHits += lanes[k].size();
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
        lane.reserve(std::min<std::size_t>(settings.maxHitsPerRay, 64));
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
                       [&](const SurfaceHit& s, const GeometryInfo& g, unsigned primID) {
                           hits[k].push_back(s);
                           if (normals) {
                               normals[k].push_back(Impl::normal(g, primID, rays[k]));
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
        impl.builder.begin(out[k], channels, cutoff, impl.lanes[k].size());
        impl.finishRay(rays[k], impl.lanes[k], mStats, [&](const SurfaceHit& s, const GeometryInfo&, unsigned) {
            return impl.builder.addHit(s.z, s.opacity.data());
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

} // namespace

void SurfaceScene::addMesh(TriangleMesh mesh)
{
    Impl& impl = *mImpl;
    if (impl.committed) {
        DSM_THROW(SceneError, "cannot add mesh '" << mesh.name << "': the surface scene is already committed");
    }
    validate(mesh);
    if (mesh.faceCount() == 0) {
        return;
    }
    impl.meshes.push_back(std::move(mesh));
    const TriangleMesh& m = impl.meshes.back();
    Vec3 lo, hi;
    dsm::bounds(m, lo, hi);
    impl.grow(lo, hi);

    // Triangles and quads are separate Embree geometries sharing the object's opacity.
    auto attach = [&](bool quads) {
        const std::vector<std::uint32_t>& indices = quads ? m.quads : m.triangles;
        const unsigned corners = quads ? 4u : 3u;
        if (indices.empty()) {
            return;
        }
        RTCGeometry geom = rtcNewGeometry(impl.device, quads ? RTC_GEOMETRY_TYPE_QUAD : RTC_GEOMETRY_TYPE_TRIANGLE);
        float* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
            geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), m.vertexCount()));
        std::copy(m.positions.begin(), m.positions.end(), vertices);
        unsigned* index = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
            geom, RTC_BUFFER_TYPE_INDEX, 0, quads ? RTC_FORMAT_UINT4 : RTC_FORMAT_UINT3, corners * sizeof(unsigned),
            indices.size() / corners));
        std::copy(indices.begin(), indices.end(), index);

        GeometryInfo info;
        info.geometry = geom;
        info.object = static_cast<unsigned>(impl.meshes.size() + impl.curves.size());
        info.mesh = &m;
        info.quads = quads;
        info.opacity = m.opacity;
        info.vertexOpacity = !m.vertexOpacity.empty() && !allOne(m.vertexOpacity);
        if (info.vertexOpacity) {
            rtcSetGeometryVertexAttributeCount(geom, 1);
            float* attribute = static_cast<float*>(rtcSetNewGeometryBuffer(
                geom, RTC_BUFFER_TYPE_VERTEX_ATTRIBUTE, 0, RTC_FORMAT_FLOAT, sizeof(float), m.vertexCount()));
            std::copy(m.vertexOpacity.begin(), m.vertexOpacity.end(), attribute);
        }
        info.opaque = m.opacity == Rgb{1, 1, 1} && !info.vertexOpacity;
        impl.primitives += indices.size() / corners;
        const unsigned id = static_cast<unsigned>(impl.geometries.size());
        impl.geometries.push_back(info);
        if (!info.opaque) {
            rtcSetGeometryIntersectFilterFunction(geom, &SurfaceTracer::Impl::filter);
        }
        rtcCommitGeometry(geom);
        rtcAttachGeometryByID(impl.scene, geom, id);
        rtcReleaseGeometry(geom); // the scene holds it
        impl.check(("add mesh '" + m.name + "'").c_str());
    };
    attach(false);
    attach(true);
    if (!isGrey(m.opacity)) {
        impl.channels = 3;
    }
}

void SurfaceScene::addCurves(CurveSet curves)
{
    Impl& impl = *mImpl;
    if (impl.committed) {
        DSM_THROW(SceneError, "cannot add curves '" << curves.name << "': the surface scene is already committed");
    }
    validate(curves);
    if (curves.segmentCount() == 0) {
        return;
    }
    impl.curves.push_back(std::move(curves));
    const CurveSet& c = impl.curves.back();
    Vec3 lo, hi;
    dsm::bounds(c, lo, hi);
    impl.grow(lo, hi);

    RTCGeometryType type;
    if (c.basis == CurveBasis::Linear) {
        type = c.shape == CurveShape::Flat ? RTC_GEOMETRY_TYPE_FLAT_LINEAR_CURVE : RTC_GEOMETRY_TYPE_ROUND_LINEAR_CURVE;
    } else {
        type = c.shape == CurveShape::Flat ? RTC_GEOMETRY_TYPE_FLAT_BSPLINE_CURVE : RTC_GEOMETRY_TYPE_ROUND_BSPLINE_CURVE;
    }
    RTCGeometry geom = rtcNewGeometry(impl.device, type);
    float* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4,
                                                                  4 * sizeof(float), c.vertexCount()));
    std::copy(c.vertices.begin(), c.vertices.end(), vertices);
    unsigned* index = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT, sizeof(unsigned), c.segmentCount()));
    std::copy(c.segments.begin(), c.segments.end(), index);

    GeometryInfo info;
    info.object = static_cast<unsigned>(impl.meshes.size() + impl.curves.size());
    info.isCurve = true;
    info.curves = &c;
    info.curveVertices = c.basis == CurveBasis::Linear ? 2u : 4u;
    info.geometry = geom;
    info.opacity = c.opacity;
    info.vertexOpacity = !c.vertexOpacity.empty() && !allOne(c.vertexOpacity);
    if (info.vertexOpacity) {
        rtcSetGeometryVertexAttributeCount(geom, 1);
        float* attribute = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX_ATTRIBUTE, 0,
                                                                       RTC_FORMAT_FLOAT, sizeof(float), c.vertexCount()));
        std::copy(c.vertexOpacity.begin(), c.vertexOpacity.end(), attribute);
    }
    // Even opaque hair gets the filter: a round curve's two reports per crossing and the
    // joints must be merged before Embree picks a nearest hit.
    info.opaque = false;
    impl.primitives += c.segmentCount();
    const unsigned id = static_cast<unsigned>(impl.geometries.size());
    impl.geometries.push_back(info);
    rtcSetGeometryIntersectFilterFunction(geom, &SurfaceTracer::Impl::filter);
    rtcCommitGeometry(geom);
    rtcAttachGeometryByID(impl.scene, geom, id);
    rtcReleaseGeometry(geom);
    impl.check(("add curves '" + c.name + "'").c_str());
    if (!isGrey(c.opacity)) {
        impl.channels = 3;
    }
}

void SurfaceScene::commit()
{
    if (mImpl->committed) {
        return;
    }
    rtcCommitScene(mImpl->scene);
    mImpl->check("build the surface acceleration structure");
    mImpl->committed = true;
}

bool SurfaceScene::empty() const { return mImpl->geometries.empty(); }
int SurfaceScene::channels() const { return mImpl->channels; }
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
