// Surface stage throughput: rays/s and hits/s of the bake's surface stage (packet tracing with
// the record-and-reject filter, sorting, duplicate removal, opacity lookup, and the
// transmittance function) against raw Embree all-hits loops over the same rays that only count
// the hits, or only record (t, geomID, primID) of each.
// Scenes: Embree's furBall_A (455k round hair segments, from embree-tools) and a mesh scene of
// 100k random triangles. Rays: an orthographic 512 x 512 grid, 16-ray packets, one thread.
//
// After Google Benchmark's runs, the stage / record-loop ratio is measured in back-to-back
// pairs (robust to a machine whose speed drifts) and printed. Flags of our own: --grid=N rays
// per side (512), --rounds=N pairs (9; 0 skips them), e.g. `--benchmark_filter=none --grid=64`
// for a quick run or for callgrind.
//
// The raw baseline talks to Embree directly, which only surface/ and this benchmark do.

#include "core/SurfaceTransmittance.h"
#include "surface/EmbreeXmlReader.h"
#include "surface/Shapes.h"
#include "surface/SurfaceScene.h"

#include <embree3/rtcore.h>

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <random>

using namespace dsm;

namespace {

int gGridSize = 512; // rays per side (--grid=N)

const char* FURBALL = "/usr/share/doc/embree3/models/furBall_A.xml";

struct Fixture
{
    std::string name;
    std::unique_ptr<SurfaceScene> scene;
    RTCDevice device = nullptr;
    RTCScene raw = nullptr;
    std::vector<Ray> rays;
};

// The raw loops' filter: count every hit, record (t, geomID, primID) into the ray's buffer
// when asked (the least an all-hits loop does to have the hits), and reject it.
struct RawHit
{
    float t;
    unsigned geomID, primID;
};

struct CountContext
{
    RTCIntersectContext base;
    std::uint64_t hits;
    std::vector<RawHit>* lanes; // null: count only
};

void countFilter(const RTCFilterFunctionNArguments* args)
{
    auto* context = reinterpret_cast<CountContext*>(args->context);
    for (unsigned i = 0; i < args->N; ++i) {
        if (args->valid[i] == -1) {
            ++context->hits;
            if (context->lanes) {
                context->lanes[RTCRayN_id(args->ray, args->N, i)].push_back(
                    {RTCRayN_tfar(args->ray, args->N, i), RTCHitN_geomID(args->hit, args->N, i),
                     RTCHitN_primID(args->hit, args->N, i)});
            }
            args->valid[i] = 0;
        }
    }
}

void addRawMesh(RTCDevice device, RTCScene scene, const TriangleMesh& m)
{
    RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 12, m.vertexCount()));
    std::copy(m.positions.begin(), m.positions.end(), v);
    auto* idx = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 12, m.triangles.size() / 3));
    std::copy(m.triangles.begin(), m.triangles.end(), idx);
    rtcSetGeometryIntersectFilterFunction(g, countFilter);
    rtcCommitGeometry(g);
    rtcAttachGeometry(scene, g);
    rtcReleaseGeometry(g);
}

void addRawCurves(RTCDevice device, RTCScene scene, const CurveSet& c)
{
    const bool round = c.shape == CurveShape::Round;
    RTCGeometryType type = round ? RTC_GEOMETRY_TYPE_ROUND_LINEAR_CURVE : RTC_GEOMETRY_TYPE_FLAT_LINEAR_CURVE;
    if (c.basis == CurveBasis::Bezier) {
        type = round ? RTC_GEOMETRY_TYPE_ROUND_BEZIER_CURVE : RTC_GEOMETRY_TYPE_FLAT_BEZIER_CURVE;
    }
    RTCGeometry g = rtcNewGeometry(device, type);
    auto* v = static_cast<float*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, 16, c.vertexCount()));
    std::copy(c.vertices.begin(), c.vertices.end(), v);
    auto* idx = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT, 4, c.segmentCount()));
    std::copy(c.segments.begin(), c.segments.end(), idx);
    rtcSetGeometryIntersectFilterFunction(g, countFilter);
    rtcCommitGeometry(g);
    rtcAttachGeometry(scene, g);
    rtcReleaseGeometry(g);
}

void addRawPoints(RTCDevice device, RTCScene scene, const PointSet& p)
{
    RTCGeometry g = rtcNewGeometry(device, p.shape == PointShape::Sphere ? RTC_GEOMETRY_TYPE_SPHERE_POINT
                                                                         : RTC_GEOMETRY_TYPE_DISC_POINT);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, 16, p.count()));
    std::copy(p.points.begin(), p.points.end(), v);
    rtcSetGeometryIntersectFilterFunction(g, countFilter);
    rtcCommitGeometry(g);
    rtcAttachGeometry(scene, g);
    rtcReleaseGeometry(g);
}

// The furball's linear strands as Bezier curves (each segment's inner control points at its
// thirds): the same hair through Embree's cubic curve code.
CurveSet asBezier(const CurveSet& linear)
{
    CurveSet out;
    out.name = linear.name + " (Bezier)";
    out.shape = linear.shape;
    out.basis = CurveBasis::Bezier;
    out.opacity = linear.opacity;
    std::vector<float> strand;
    for (std::size_t s = 0; s < linear.segments.size(); ++s) {
        const float* a = &linear.vertices[4 * std::size_t(linear.segments[s])];
        const float* b = a + 4;
        if (strand.empty()) {
            strand.insert(strand.end(), a, a + 4);
        }
        for (const float t : {1.0f / 3, 2.0f / 3, 1.0f}) {
            for (int k = 0; k < 4; ++k) {
                strand.push_back(a[k] + t * (b[k] - a[k]));
            }
        }
        if (s + 1 == linear.segments.size() || linear.segmentStrand[s + 1] != linear.segmentStrand[s]) {
            out.addStrand(strand);
            strand.clear();
        }
    }
    return out;
}

// An orthographic grid of rays along -z covering the bounds' x-y extent.
std::vector<Ray> gridRays(const Vec3& lo, const Vec3& hi, int n)
{
    std::vector<Ray> rays;
    for (int j = 0; j < n; ++j) {
        for (int i = 0; i < n; ++i) {
            Ray r;
            r.origin = {lo.x + (hi.x - lo.x) * (i + 0.5) / n, lo.y + (hi.y - lo.y) * (j + 0.5) / n, hi.z + 1.0};
            r.direction = {0, 0, -1};
            r.tMin = 0;
            r.tMax = hi.z - lo.z + 2.0;
            rays.push_back(r);
        }
    }
    return rays;
}

Fixture* makeFixture(const std::string& name)
{
    auto* f = new Fixture;
    f->name = name;
    f->scene = std::make_unique<SurfaceScene>();
    f->device = rtcNewDevice(nullptr);
    f->raw = rtcNewScene(f->device);
    rtcSetSceneFlags(f->raw, RTC_SCENE_FLAG_ROBUST);
    if (name == "furball" || name == "bezier-furball") {
        if (!std::filesystem::exists(FURBALL)) {
            return nullptr;
        }
        CurveSet hair = loadEmbreeXmlCurves(FURBALL);
        hair.opacity = {0.2f, 0.2f, 0.2f};
        if (name == "bezier-furball") {
            hair = asBezier(hair);
        }
        addRawCurves(f->device, f->raw, hair);
        f->scene->addCurves(std::move(hair));
    } else if (name == "points") {
        // A million discs of radius 0.004 in a unit cube: dust, sprite smoke.
        PointSet dust = makeRandomPoints(1000000, {-1, -1, -1}, {1, 1, 1}, 0.004f, 1, PointShape::Disc);
        dust.opacity = {0.3f, 0.3f, 0.3f};
        addRawPoints(f->device, f->raw, dust);
        f->scene->addPoints(std::move(dust));
    } else {
        std::mt19937 rng(1);
        std::uniform_real_distribution<float> pos(-1.0f, 1.0f), small(-0.05f, 0.05f);
        TriangleMesh mesh;
        mesh.name = "random triangles";
        for (std::uint32_t t = 0; t < 100000; ++t) {
            const float cx = pos(rng), cy = pos(rng), cz = pos(rng);
            for (int k = 0; k < 3; ++k) {
                mesh.positions.insert(mesh.positions.end(), {cx + small(rng), cy + small(rng), cz + small(rng)});
                mesh.triangles.push_back(3 * t + static_cast<std::uint32_t>(k));
            }
        }
        mesh.opacity = {0.1f, 0.1f, 0.1f};
        addRawMesh(f->device, f->raw, mesh);
        f->scene->addMesh(std::move(mesh));
    }
    f->scene->commit();
    rtcCommitScene(f->raw);
    Vec3 lo, hi;
    f->scene->bounds(lo, hi);
    f->rays = gridRays(lo, hi, gGridSize);
    return f;
}

Fixture* fixture(const std::string& name)
{
    static std::map<std::string, std::unique_ptr<Fixture>> cache;
    auto it = cache.find(name);
    if (it == cache.end()) {
        it = cache.emplace(name, std::unique_ptr<Fixture>(makeFixture(name))).first;
    }
    return it->second.get();
}

// One pass of the raw all-hits loop over the fixture's rays; returns the hits seen.
std::uint64_t rawAllHits(Fixture& f, bool record, std::vector<RawHit>* lanes)
{
    CountContext context;
    rtcInitIntersectContext(&context.base);
    context.base.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    context.hits = 0;
    context.lanes = record ? lanes : nullptr;
    for (std::size_t first = 0; first < f.rays.size(); first += 16) {
        for (int k = 0; k < 16; ++k) {
            lanes[k].clear();
        }
        alignas(64) RTCRayHit16 packet;
        alignas(64) int valid[16];
        for (int k = 0; k < 16; ++k) {
            const Ray& r = f.rays[first + k];
            valid[k] = -1;
            packet.ray.org_x[k] = float(r.origin.x);
            packet.ray.org_y[k] = float(r.origin.y);
            packet.ray.org_z[k] = float(r.origin.z);
            packet.ray.dir_x[k] = float(r.direction.x);
            packet.ray.dir_y[k] = float(r.direction.y);
            packet.ray.dir_z[k] = float(r.direction.z);
            packet.ray.tnear[k] = float(r.tMin);
            packet.ray.tfar[k] = float(r.tMax);
            packet.ray.time[k] = 0;
            packet.ray.mask[k] = 0xFFFFFFFFu;
            packet.ray.id[k] = unsigned(k);
            packet.ray.flags[k] = 0;
            packet.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
        }
        rtcIntersect16(valid, f.raw, &context.base, &packet);
    }
    return context.hits;
}

// One pass of the bake's surface stage over the fixture's rays; returns the nodes built.
std::uint64_t surfaceStage(Fixture& f, SurfaceTracer& tracer, std::vector<TransmittanceFunction>& functions)
{
    std::uint64_t nodes = 0;
    for (std::size_t first = 0; first < f.rays.size(); first += 16) {
        tracer.traceTransmittance(&f.rays[first], 16, 1, 0.0f, functions.data());
        for (const auto& t : functions) {
            nodes += t.size();
        }
    }
    return nodes;
}

void BM_RawEmbreeAllHits(benchmark::State& state, const std::string& name, bool record)
{
    Fixture* f = fixture(name);
    if (!f) {
        state.SkipWithError("furBall_A.xml not installed (apt-get install embree-tools)");
        return;
    }
    std::uint64_t hits = 0;
    std::vector<RawHit> lanes[16];
    for (auto _ : state) {
        hits = rawAllHits(*f, record, lanes);
    }
    state.counters["rays/s"] = benchmark::Counter(double(f->rays.size()), benchmark::Counter::kIsIterationInvariantRate);
    state.counters["hits/s"] = benchmark::Counter(double(hits), benchmark::Counter::kIsIterationInvariantRate);
    state.counters["hits/ray"] = double(hits) / double(f->rays.size());
}

// The bake's surface stage: tracer (filter, sort, duplicates, opacity) + transmittance.
void BM_SurfaceStage(benchmark::State& state, const std::string& name)
{
    Fixture* f = fixture(name);
    if (!f) {
        state.SkipWithError("furBall_A.xml not installed (apt-get install embree-tools)");
        return;
    }
    auto tracer = f->scene->makeSurfaceTracer();
    std::vector<TransmittanceFunction> functions(16, TransmittanceFunction(1));
    std::uint64_t nodes = 0;
    for (auto _ : state) {
        nodes += surfaceStage(*f, *tracer, functions);
    }
    benchmark::DoNotOptimize(nodes);
    const double iterations = double(state.iterations());
    state.counters["rays/s"] = benchmark::Counter(double(f->rays.size()), benchmark::Counter::kIsIterationInvariantRate);
    state.counters["raw hits/s"] =
        benchmark::Counter(double(tracer->stats().rawHits) / iterations, benchmark::Counter::kIsIterationInvariantRate);
    state.counters["hits/ray"] = double(tracer->stats().hits) / double(tracer->stats().rays);
    state.counters["dups/ray"] = double(tracer->stats().duplicates) / double(tracer->stats().rays);
}

// The ratio the issue asks for, measured in pairs: each round times one raw pass and one
// stage pass back to back (alternating which goes first), so that a slow spell of the machine
// hits both; the median of the rounds' ratios is printed.
void pairedRatio(const std::string& name, int rounds)
{
    Fixture* f = fixture(name);
    if (!f || rounds <= 0) {
        return;
    }
    auto tracer = f->scene->makeSurfaceTracer();
    std::vector<TransmittanceFunction> functions(16, TransmittanceFunction(1));
    std::vector<RawHit> lanes[16];
    std::uint64_t sink = 0;
    auto seconds = [&](auto&& pass) {
        const auto start = std::chrono::steady_clock::now();
        sink += pass();
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    };
    auto raw = [&] { return rawAllHits(*f, true, lanes); };
    auto stage = [&] { return surfaceStage(*f, *tracer, functions); };
    seconds(raw); // warm both up
    seconds(stage);
    std::vector<double> ratios, rawTimes, stageTimes;
    for (int r = 0; r < rounds; ++r) {
        double tRaw, tStage;
        if (r % 2 == 0) {
            tRaw = seconds(raw);
            tStage = seconds(stage);
        } else {
            tStage = seconds(stage);
            tRaw = seconds(raw);
        }
        rawTimes.push_back(tRaw);
        stageTimes.push_back(tStage);
        ratios.push_back(tRaw / tStage); // throughput ratio: stage rays/s over raw rays/s
    }
    auto median = [](std::vector<double> v) {
        std::sort(v.begin(), v.end());
        return v[v.size() / 2];
    };
    const double rays = double(f->rays.size());
    std::printf("paired %-8s raw %8.1fk rays/s   stage %8.1fk rays/s   ratio %.3f (median of %d rounds; "
                "min %.3f, max %.3f)\n",
                name.c_str(), rays / median(rawTimes) / 1e3, rays / median(stageTimes) / 1e3, median(ratios), rounds,
                *std::min_element(ratios.begin(), ratios.end()), *std::max_element(ratios.begin(), ratios.end()));
    benchmark::DoNotOptimize(sink);
}

} // namespace

int main(int argc, char** argv)
{
    // Our own flags first: --grid=N rays per side (512), --rounds=N paired rounds (9; 0: none).
    int rounds = 9;
    int kept = 1;
    for (int i = 1; i < argc; ++i) {
        if (std::strncmp(argv[i], "--grid=", 7) == 0) {
            gGridSize = std::max(16, std::atoi(argv[i] + 7));
        } else if (std::strncmp(argv[i], "--rounds=", 9) == 0) {
            rounds = std::max(0, std::atoi(argv[i] + 9));
        } else {
            argv[kept++] = argv[i];
        }
    }
    argc = kept;
    for (const char* name : {"mesh", "furball", "bezier-furball", "points"}) {
        benchmark::RegisterBenchmark((std::string("RawEmbreeCountHits/") + name).c_str(), BM_RawEmbreeAllHits, name,
                                     false)
            ->Unit(benchmark::kMillisecond)->MinTime(1.0);
        benchmark::RegisterBenchmark((std::string("RawEmbreeRecordHits/") + name).c_str(), BM_RawEmbreeAllHits, name,
                                     true)
            ->Unit(benchmark::kMillisecond)->MinTime(1.0);
        benchmark::RegisterBenchmark((std::string("SurfaceStage/") + name).c_str(), BM_SurfaceStage, name)
            ->Unit(benchmark::kMillisecond)->MinTime(1.0);
    }
    benchmark::Initialize(&argc, argv);
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    std::printf("\nSurface stage against the raw loop that records (t, geomID, primID) of every hit, %d x %d "
                "rays, one thread:\n",
                gGridSize, gGridSize);
    for (const char* name : {"mesh", "furball", "bezier-furball", "points"}) {
        pairedRatio(name, rounds);
    }
    return 0;
}
