// Marching: accuracy against closed forms, sample placement, union of volumes, early exit,
// determinism, and the product with a surface.

#include "TestGrids.h"
#include "VolumeTestUtil.h"

#include "core/Error.h"
#include "core/ProductMerge.h"
#include "core/SurfaceTransmittance.h"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <thread>

using namespace dsm;
using namespace dsm::test;

namespace {

/// A constant-density grid over world [-5, 5]^3 (voxel 0.5): trilinear sampling reproduces the
/// constant exactly at least one voxel inside its faces, i.e. within [-4.5, 4.5]^3.
const std::string& constantGridFile()
{
    static const std::string path = [] {
        GridSpec g;
        g.voxelSize = 0.5;
        g.origin = Vec3(-5, -5, -5);
        g.lo[0] = g.lo[1] = g.lo[2] = 0;
        g.hi[0] = g.hi[1] = g.hi[2] = 20;
        g.density = [](const Vec3&) { return 0.7f; };
        return writeGrids("marching_constant.vdb", {g});
    }();
    return path;
}

/// Two smooth blobs far apart (different leaf nodes), voxel 0.1: a sparse "cloud".
const std::string& cloudFile()
{
    static const std::string path = [] {
        GridSpec g;
        g.voxelSize = 0.1;
        g.origin = Vec3(0, 0, 0);
        g.lo[0] = g.lo[1] = g.lo[2] = 0;
        g.hi[0] = 112;
        g.hi[1] = g.hi[2] = 24;
        g.density = [](const Vec3& p) {
            float d = 0.0f;
            for (double cx : {12.0, 100.0}) {
                const Vec3 q = p - Vec3(cx, 12, 12);
                const double r2 = dot(q, q);
                if (r2 < 64.0) {
                    d += static_cast<float>(3.0 * std::exp(-r2 / 18.0));
                }
            }
            return d;
        };
        std::vector<GridSpec> specs{g};
        return writeGrids("marching_cloud.vdb", specs);
    }();
    return path;
}

VolumeScene cloudScene()
{
    VolumeScene scene;
    VdbVolumeDesc d;
    d.file = cloudFile();
    scene.addVdb(d);
    return scene;
}

/// A homogeneous slab [z0, z0 + d] of extinction sigma, marched along z from the origin.
TransmittanceFunction boxSlab(double z0, double d, float sigma, double h)
{
    VolumeScene scene;
    scene.addBox(box(Vec3(-10, -10, z0), Vec3(10, 10, z0 + d), sigma));
    return marchRay(scene, makeRay(Vec3(0.1, 0.2, 0), Vec3(0, 0, 1)), h);
}

/// The largest |f(z) - exp(-sigma clamp(z - z0, 0, d))|, at every node and densely between.
double slabError(const TransmittanceFunction& f, double z0, double d, double sigma)
{
    auto exact = [&](double z) { return std::exp(-sigma * std::clamp(z - z0, 0.0, d)); };
    double worst = 0.0;
    for (std::size_t i = 0; i < f.size(); ++i) {
        worst = std::max(worst, std::abs(f.value(i) - exact(f.depth(i))));
    }
    for (double z = z0 - 0.5; z <= z0 + d + 0.5; z += 1e-4) {
        worst = std::max(worst, std::abs(f.evaluate(z) - exact(z)));
    }
    return worst;
}

} // namespace

TEST_CASE("Volume marching: a homogeneous box is exact at every node and within (sigma h)^2/8 between",
          "[volume]")
{
    // The trapezoid rule integrates a constant extinction exactly, so each node holds
    // exp(-sigma (z - z0)); between nodes T is the chord of the exponential.
    const float sigma = 1.5f;
    const double h = 0.1, z0 = 1.03, d = 2.0;
    const TransmittanceFunction t = boxSlab(z0, d, sigma, h);
    REQUIRE_NOTHROW(t.validate());
    REQUIRE(t.size() >= 20);
    CHECK(t.depth(0) == static_cast<float>(z0));             // exact entry
    CHECK(t.depth(t.size() - 1) == static_cast<float>(z0 + d)); // exact exit
    for (std::size_t i = 0; i < t.size(); ++i) {
        CHECK(t.value(i) == Approx(std::exp(-sigma * (t.depth(i) - z0))).epsilon(2e-6));
    }
    const double bound = (sigma * h) * (sigma * h) / 8.0;
    const double err = slabError(t, z0, d, sigma);
    CHECK(err <= bound * 1.0001);
    CHECK(err > 0.5 * bound);
}

TEST_CASE("Volume marching: the slab error falls as h^2 (the table of docs/VOLUME.md)", "[volume]")
{
    // Set DSM_PRINT_TABLES=1 to print the table that docs/VOLUME.md quotes. The slab starts
    // on the lattice (z0 a multiple of every h) so that each h has whole intervals from the
    // entry, where T and the chord error are largest; an unaligned entry only shortens the
    // first interval, and the bound holds either way (the first test).
    const bool print = std::getenv("DSM_PRINT_TABLES") != nullptr;
    const double z0 = 0.8, d = 2.0;
    const std::vector<double> steps{0.4, 0.2, 0.1, 0.05, 0.025};
    if (print) {
        std::cout << "| sigma | h | sigma h | max error | (sigma h)^2/8 | order |\n|---|---|---|---|---|---|\n";
    }
    for (float sigma : {1.0f, 4.0f}) {
        double previous = 0.0;
        for (double h : steps) {
            const double err = slabError(boxSlab(z0, d, sigma, h), z0, d, sigma);
            const double order = previous > 0.0 ? std::log2(previous / err) : 0.0;
            if (print) {
                char line[200];
                std::snprintf(line, sizeof line, "| %g | %g | %g | %.3e | %.3e | %s |\n", double(sigma), h,
                              sigma * h, err, (sigma * h) * (sigma * h) / 8.0,
                              previous > 0.0 ? std::to_string(order).substr(0, 4).c_str() : "-");
                std::cout << line;
            }
            CHECK(err <= (sigma * h) * (sigma * h) / 8.0 * 1.0001);
            if (previous > 0.0 && 2.0 * sigma * h <= 0.4) { // the asymptotic range
                CHECK(order == Approx(2.0).margin(0.15));
            }
            previous = err;
        }
    }
}

TEST_CASE("Volume marching: slabs of density 1e-6 to 1e4 give no NaN, no negative value, none above 1",
          "[volume]")
{
    VolumeScene grid;
    VdbVolumeDesc g;
    g.file = constantGridFile();
    for (float density : {1e-6f, 1e-4f, 1e-2f, 1.0f, 10.0f, 1e2f, 1e3f, 1e4f}) {
        for (double h : {1.0, 0.1, 0.01}) {
            const TransmittanceFunction t = boxSlab(0.5, 3.0, density, h);
            CAPTURE(density, h);
            CHECK(valuesInUnitRange(t));
            CHECK_NOTHROW(t.validate());
            CHECK(t.value(t.size() - 1) == Approx(std::exp(-3.0 * density)).margin(1e-6).epsilon(1e-5));
        }
        // The same through a grid: density 0.7 per voxel scaled up to the target.
        VolumeScene scene;
        g.densityScale = density / 0.7f;
        scene.addVdb(g);
        const TransmittanceFunction t = marchRay(scene, makeRay(Vec3(-6, 0.3, 0.2), Vec3(1, 0.1, -0.05)), 0.05);
        CAPTURE(density);
        CHECK(valuesInUnitRange(t));
        CHECK_NOTHROW(t.validate());
    }
}

TEST_CASE("Volume marching: a constant grid is exact at every node inside it", "[volume]")
{
    // Inside [-4.5, 4.5]^3 trilinear density is exactly 0.7 * scale; a ray starting and
    // ending there is one span [tMin, tMax] with T = exp(-0.7 scale (t - tMin)) at every node.
    VolumeScene scene;
    VdbVolumeDesc g;
    g.file = constantGridFile();
    g.densityScale = 2.0f;
    scene.addVdb(g);
    const Ray ray = makeRay(Vec3(-3, -2, -1), Vec3(1, 0.7, 0.4), 0.25, 5.5);
    const TransmittanceFunction t = marchRay(scene, ray, 0.1);
    REQUIRE(t.size() > 40);
    CHECK(t.depth(0) == static_cast<float>(0.25));
    CHECK(t.depth(t.size() - 1) == static_cast<float>(5.5));
    for (std::size_t i = 0; i < t.size(); ++i) {
        CHECK(t.value(i) == Approx(std::exp(-1.4 * (t.depth(i) - 0.25))).epsilon(2e-6));
    }
}

TEST_CASE("Volume marching: a density ramp along the ray matches its closed form at every node", "[volume]")
{
    // density = 1 + 0.2 x (world x), scaled by 1.5. Trilinear interpolation reproduces a
    // linear field exactly, and the trapezoid rule integrates it exactly:
    // tau(t) = 1.5 [ (1 + 0.2 o.x)(t - t0) + 0.2 d.x (t^2 - t0^2) / 2 ].
    GridSpec spec;
    spec.voxelSize = 0.5;
    spec.origin = Vec3(-5, -5, -5);
    spec.hi[0] = spec.hi[1] = spec.hi[2] = 20;
    spec.density = [](const Vec3& index) { return static_cast<float>(1.0 + 0.2 * (-5.0 + 0.5 * index.x)); };
    VolumeScene scene;
    VdbVolumeDesc g;
    g.file = writeGrids("marching_ramp.vdb", {spec});
    g.densityScale = 1.5f;
    scene.addVdb(g);
    const Ray ray = makeRay(Vec3(-4, -1, 0.5), Vec3(1, 0.3, -0.2), 0.1, 8.0);
    for (double h : {0.3, 0.05}) {
        const TransmittanceFunction t = marchRay(scene, ray, h);
        REQUIRE(t.size() > 20);
        const double t0 = ray.tMin, ox = ray.origin.x, dx = ray.direction.x;
        for (std::size_t i = 0; i < t.size(); ++i) {
            const double tt = t.depth(i);
            const double tau = 1.5 * ((1.0 + 0.2 * ox) * (tt - t0) + 0.2 * dx * (tt * tt - t0 * t0) / 2.0);
            CHECK(t.value(i) == Approx(std::exp(-tau)).epsilon(5e-6));
        }
    }
}

TEST_CASE("Volume marching: a rotated, scaled, translated grid matches the equivalently placed box", "[volume]")
{
    // Index voxels 0..N-1 of constant density s; trilinear density ramps to 0 one voxel out,
    // which integrates to the same optical depth as a hard box over [-0.5, N - 0.5] (the
    // voxels' cubes), so past each ramp the grid and the box agree.
    const int n = 12;
    const float s = 0.8f;
    GridSpec spec;
    spec.voxelSize = 0.25;
    spec.origin = Vec3(1, 2, 3);
    spec.rotateZDegrees = 20.0;
    spec.hi[0] = spec.hi[1] = spec.hi[2] = n - 1;
    spec.density = [s](const Vec3&) { return s; };
    const Matrix4 scene = Matrix4::translate(Vec3(-2, 0.5, 1)) * Matrix4::rotate(30, Vec3(1, 1, 0)) *
                          Matrix4::scale(Vec3(1.5, 0.7, 2.0));
    const Matrix4 file = Matrix4::translate(spec.origin) * Matrix4::rotate(20, Vec3(0, 0, 1)) *
                         Matrix4::scale(Vec3(0.25, 0.25, 0.25));
    const Matrix4 indexToWorld = scene * file;

    VolumeScene gridScene;
    VdbVolumeDesc g;
    g.file = writeGrids("marching_transform.vdb", {spec});
    g.transform = scene;
    g.densityScale = 1.25f;
    gridScene.addVdb(g);
    VolumeScene boxScene;
    BoxVolumeDesc b = box(Vec3(-0.5, -0.5, -0.5), Vec3(n - 0.5, n - 0.5, n - 0.5), s * 1.25f);
    b.transform = indexToWorld;
    boxScene.addBox(b);

    Vec3 gridLo, gridHi, boxLo, boxHi;
    gridScene.bounds(gridLo, gridHi);
    boxScene.bounds(boxLo, boxHi);
    CHECK(gridLo.x < boxLo.x);
    CHECK(gridHi.x > boxHi.x);

    const double c = (n - 1) / 2.0;
    int checked = 0;
    for (const Vec3& offset : {Vec3(0, 0, 0), Vec3(1.5, -1, 0), Vec3(-2, 1.5, 0.5)}) {
        for (int axis = 0; axis < 3; ++axis) {
            // An index-space chord through two opposite faces, well away from their edges.
            Vec3 p0(c + offset.x, c + offset.y, c + offset.z), p1(c - offset.y, c + offset.x, c - offset.z);
            auto setAxis = [](Vec3& v, int a, double value) {
                (a == 0 ? v.x : (a == 1 ? v.y : v.z)) = value;
            };
            setAxis(p0, axis, -4.0);
            setAxis(p1, axis, n + 3.0);
            const Vec3 w0 = indexToWorld.transformPoint(p0), w1 = indexToWorld.transformPoint(p1);
            const Ray ray = makeRay(w0, w1 - w0);
            const TransmittanceFunction tg = marchRay(gridScene, ray, 0.01);
            const TransmittanceFunction tb = marchRay(boxScene, ray, 0.01);
            REQUIRE(tg.size() > 10);
            REQUIRE(tb.size() > 10);
            CHECK(tb.value(tb.size() - 1) < 0.9f);
            // Past the entry ramp (one voxel beyond the box's entry) and after the exit.
            const double entry = tb.depth(0), exit = tb.depth(tb.size() - 1);
            for (int k = 0; k <= 40; ++k) {
                const double z = entry + (exit - entry) * (0.15 + 0.7 * k / 40.0);
                CHECK(tg.evaluate(z) == Approx(tb.evaluate(z)).margin(2e-3));
            }
            CHECK(tg.evaluate(exit + 1.0) == Approx(tb.evaluate(exit + 1.0)).margin(2e-3));
            ++checked;
        }
    }
    CHECK(checked == 9);
}

TEST_CASE("Volume marching: overlapping volumes sum their extinction, T = T1 T2", "[volume]")
{
    const double h = 0.1;
    const Ray ray = makeRay(Vec3(0.2, 0.3, -0.07), Vec3(0, 0, 1));
    SECTION("two boxes")
    {
        VolumeScene a, b, both;
        a.addBox(box(Vec3(-5, -5, 1), Vec3(5, 5, 3), 0.7f));
        b.addBox(box(Vec3(-5, -5, 2.03), Vec3(5, 5, 5), 1.3f));
        both.addBox(box(Vec3(-5, -5, 1), Vec3(5, 5, 3), 0.7f));
        both.addBox(box(Vec3(-5, -5, 2.03), Vec3(5, 5, 5), 1.3f));
        const TransmittanceFunction ta = marchRay(a, ray, h), tb = marchRay(b, ray, h), t = marchRay(both, ray, h);
        REQUIRE_NOTHROW(t.validate());
        // Piecewise-constant extinction with a node at every boundary: exact at every node.
        auto tau = [](double z) { // z: world z
            return 0.7 * std::clamp(z - 1.0, 0.0, 2.0) + 1.3 * std::clamp(z - 2.03, 0.0, 2.97);
        };
        for (std::size_t i = 0; i < t.size(); ++i) {
            const double z = t.depth(i) - 0.07; // depth is t; world z = t - 0.07
            CHECK(t.value(i) == Approx(std::exp(-tau(z))).epsilon(3e-6));
        }
        // The lattice is shared, so at the depths where both separate marches have a node the
        // product of the two is exact too; elsewhere it is within the chord error.
        const TransmittanceFunction product = multiply(ta, tb);
        auto hasNode = [](const TransmittanceFunction& f, float z) {
            return f.empty() || z < f.depth(0) || z > f.depth(f.size() - 1) ||
                   std::find(f.depths().begin(), f.depths().end(), z) != f.depths().end();
        };
        int shared = 0;
        for (std::size_t i = 0; i < t.size(); ++i) {
            if (hasNode(ta, t.depth(i)) && hasNode(tb, t.depth(i))) {
                CHECK(product.evaluate(t.depth(i)) == Approx(t.value(i)).margin(3e-6));
                ++shared;
            }
        }
        CHECK(shared > 30);
        CHECK(maxAbsDifference(product, t) < 0.02);
    }
    SECTION("a grid and a box")
    {
        VolumeScene grid, scene;
        VdbVolumeDesc g;
        g.file = constantGridFile();
        grid.addVdb(g);
        scene.addVdb(g);
        scene.addBox(box(Vec3(-1, -1, 0), Vec3(1, 1, 2), 2.0f));
        const Ray inside = makeRay(Vec3(0.2, 0.3, -3.5), Vec3(0, 0, 1), 0.0, 8.0); // z from -3.5 to 4.5
        const TransmittanceFunction t = marchRay(scene, inside, h);
        for (std::size_t i = 0; i < t.size(); ++i) {
            const double z = t.depth(i) - 3.5;
            const double tau = 0.7 * (z + 3.5) + 2.0 * std::clamp(z, 0.0, 2.0);
            CHECK(t.value(i) == Approx(std::exp(-tau)).epsilon(3e-6));
        }
    }
}

TEST_CASE("Volume marching: disjoint volumes make separate segments with no nodes between", "[volume]")
{
    VolumeScene scene;
    scene.addBox(box(Vec3(-5, -5, 1), Vec3(5, 5, 2), 1.0f));
    scene.addBox(box(Vec3(-5, -5, 4), Vec3(5, 5, 5), 0.5f));
    const TransmittanceFunction t = marchRay(scene, makeRay(Vec3(0, 0, 0), Vec3(0, 0, 1)), 0.1);
    REQUIRE_NOTHROW(t.validate());
    for (std::size_t i = 0; i < t.size(); ++i) {
        CHECK(!(t.depth(i) > 2.0f && t.depth(i) < 4.0f));
    }
    CHECK(t.evaluate(3.0) == Approx(std::exp(-1.0)).epsilon(1e-6));
    CHECK(t.evaluate(9.0) == Approx(std::exp(-1.5)).epsilon(1e-6));
    CHECK(t.evaluate(0.5) == 1.0f);
}

TEST_CASE("Volume marching: samples sit on a world-anchored lattice", "[volume]")
{
    // Lattice: t_k = k h - dot(origin, direction). Moving the origin along the ray by a
    // non-multiple of h leaves every sample at the same world point, so T at a world point
    // does not change; nor does starting the ray later (a span starting elsewhere).
    const VolumeScene scene = cloudScene();
    const double h = 0.05;
    const Vec3 o(-2.0, 1.1, 1.3), d = normalize(Vec3(1, 0.05, -0.02)); // starts outside
    const double shift = 0.37 * h;
    const TransmittanceFunction t1 = marchRay(scene, makeRay(o, d), h);
    const TransmittanceFunction t2 = marchRay(scene, makeRay(o - d * shift, d), h);
    REQUIRE(t1.size() > 50);
    REQUIRE(t1.size() == t2.size());
    for (std::size_t i = 0; i < t1.size(); ++i) {
        CHECK(t2.depth(i) - shift == Approx(t1.depth(i)).margin(2e-6));
        CHECK(t2.value(i) == Approx(t1.value(i)).margin(1e-6));
    }
    // Starting inside the first blob: the later nodes are at the same depths as before.
    const double start = t1.depth(10) + 0.3 * h;
    const TransmittanceFunction t3 = marchRay(scene, makeRay(o, d, start), h);
    REQUIRE(t3.size() > 10);
    CHECK(t3.depth(0) == static_cast<float>(start));
    for (std::size_t i = 1; i < t3.size(); ++i) {
        CHECK(std::find(t1.depths().begin(), t1.depths().end(), t3.depth(i)) != t1.depths().end());
    }
}

TEST_CASE("Volume marching: depthScale maps t to depth and keeps T at the same t", "[volume]")
{
    // The builder integrates over depth z = t s; the marcher passes sigma / s, so
    // integral sigma dt is unchanged.
    const VolumeScene scene = cloudScene();
    const Vec3 o(-2.0, 1.1, 1.3), d(1, 0.05, -0.02);
    const TransmittanceFunction t1 = marchRay(scene, makeRay(o, d), 0.05);
    const TransmittanceFunction t2 = marchRay(scene, makeRay(o, d, 0.0, 1e9, 0.5), 0.05);
    REQUIRE(t1.size() == t2.size());
    for (std::size_t i = 0; i < t1.size(); ++i) {
        CHECK(t2.depth(i) == Approx(0.5 * t1.depth(i)).margin(1e-6));
        CHECK(t2.value(i) == Approx(t1.value(i)).margin(1e-6));
    }
    CHECK(t1.value(t1.size() - 1) < 0.5f);
}

TEST_CASE("Volume marching: marching stops once T falls to the cutoff", "[volume]")
{
    VolumeScene scene;
    scene.addBox(box(Vec3(-5, -5, 0), Vec3(5, 5, 10), 50.0f));
    VolumeMarchStats stats;
    const TransmittanceFunction t =
        marchRay(scene, makeRay(Vec3(0, 0, -1), Vec3(0, 0, 1)), 0.01, 1e-3f, VolumeMarchOptions(), &stats);
    CHECK(stats.rays == 1);
    CHECK(stats.earlyExits == 1);
    CHECK(stats.samples < 30); // tau = 6.9 at 0.14 units in: ~15 samples, not 1000
    CHECK(t.value(t.size() - 1) <= 1e-3f);
    CHECK(t.value(t.size() - 2) > 1e-3f);
    CHECK_NOTHROW(t.validate());
}

TEST_CASE("Volume marching: an RGB extinction colour gives 3 channels", "[volume]")
{
    VolumeScene scene;
    VdbVolumeDesc g;
    g.file = constantGridFile();
    g.color = {1.0f, 0.5f, 0.25f};
    g.densityScale = 2.0f;
    scene.addVdb(g);
    scene.addBox(box(Vec3(-1, -1, 0), Vec3(1, 1, 1), 0.3f)); // grey: the same in every channel
    REQUIRE(scene.channels() == 3);
    const TransmittanceFunction t = marchRay(scene, makeRay(Vec3(0, 0, -3), Vec3(0, 0, 1), 0.0, 7.0), 0.1);
    REQUIRE(t.channels() == 3);
    const float color[3] = {1.0f, 0.5f, 0.25f};
    for (std::size_t i = 0; i < t.size(); ++i) {
        const double z = t.depth(i) - 3.0;
        for (int c = 0; c < 3; ++c) {
            const double tau = 1.4 * color[c] * (z + 3.0) + 0.3 * std::clamp(z, 0.0, 1.0);
            CHECK(t.value(i, c) == Approx(std::exp(-tau)).epsilon(3e-6));
        }
    }
    // A grey builder cannot hold an RGB scene.
    auto marcher = scene.makeMarcher(0.1);
    VolumeTransmittanceBuilder grey(1);
    CHECK_THROWS_AS(marcher->march(makeRay(Vec3(0, 0, -3), Vec3(0, 0, 1)), grey), ValueError);
    // An RGB box alone makes the scene RGB as well.
    VolumeScene rgbBox;
    BoxVolumeDesc b = box(Vec3(0, 0, 0), Vec3(1, 1, 1), 1.0f);
    b.density = {1.0f, 2.0f, 3.0f};
    rgbBox.addBox(b);
    CHECK(rgbBox.channels() == 3);
    const TransmittanceFunction tb = marchRay(rgbBox, makeRay(Vec3(0.5, 0.5, -1), Vec3(0, 0, 1)), 0.1);
    CHECK(tb.value(tb.size() - 1, 2) == Approx(std::exp(-3.0)).epsilon(1e-6));
}

TEST_CASE("Volume marching: the same ray gives bit-identical functions on any marcher or thread",
          "[volume]")
{
    const VolumeScene scene = cloudScene();
    std::vector<Ray> rays;
    for (int i = 0; i < 400; ++i) {
        const double y = 0.4 + 1.7 * (i % 20) / 20.0, z = 0.4 + 1.7 * (i / 20) / 20.0;
        rays.push_back(makeRay(Vec3(-0.3, y, z), Vec3(1, 0.05 * std::sin(i), 0.03 * std::cos(i))));
    }
    auto marchAll = [&](std::vector<TransmittanceFunction>& out, int reverse) {
        auto marcher = scene.makeMarcher(0.02);
        VolumeTransmittanceBuilder builder(1, 1e-4f);
        out.assign(rays.size(), TransmittanceFunction(1));
        for (std::size_t k = 0; k < rays.size(); ++k) {
            const std::size_t i = reverse ? rays.size() - 1 - k : k; // a different cache history
            marcher->march(rays[i], builder);
            out[i] = builder.finish();
        }
    };
    std::vector<TransmittanceFunction> a, b, c;
    marchAll(a, 0);
    std::thread t1([&] { marchAll(b, 1); });
    std::thread t2([&] { marchAll(c, 0); });
    t1.join();
    t2.join();
    int nonEmpty = 0;
    for (std::size_t i = 0; i < rays.size(); ++i) {
        CHECK(a[i] == b[i]);
        CHECK(a[i] == c[i]);
        nonEmpty += a[i].empty() ? 0 : 1;
    }
    CHECK(nonEmpty > 100);
    // The same marcher twice in a row.
    auto marcher = scene.makeMarcher(0.02);
    VolumeTransmittanceBuilder builder(1);
    marcher->march(rays[7], builder);
    const TransmittanceFunction first = builder.finish();
    marcher->march(rays[7], builder);
    CHECK(builder.finish() == first);
}

TEST_CASE("Volume marching: a volume behind, in front of and around a semi-transparent quad", "[volume]")
{
    // Box of extinction 0.9 over z in [2, 4]; a quad of opacity 0.4 at depth q. The product
    // is (z >= q ? 0.6 : 1) exp(-0.9 clamp(z - 2, 0, 2)): exact at every node, and within the
    // volume's chord error (sigma h)^2 / 8 between nodes.
    VolumeScene scene;
    scene.addBox(box(Vec3(-5, -5, 2), Vec3(5, 5, 4), 0.9f));
    const double h = 0.1;
    const TransmittanceFunction volume = marchRay(scene, makeRay(Vec3(0, 0, 0), Vec3(0, 0, 1)), h);
    // Depths as floats store them (2.953125 is exact): the step is exactly at q.
    for (double q : {1.0, 2.0, 2.953125, 3.0, 4.0, 5.0}) {
        CAPTURE(q);
        std::vector<SurfaceHit> hits(1);
        hits[0].z = static_cast<float>(q);
        hits[0].opacity = {0.4f, 0.4f, 0.4f};
        const TransmittanceFunction surface = surfaceTransmittance(hits, 1);
        const TransmittanceFunction product = multiply(surface, volume);
        REQUIRE_NOTHROW(product.validate());
        auto exact = [&](double z, bool before) {
            const double s = (z > q || (z == q && !before)) ? 0.6 : 1.0;
            return s * std::exp(-0.9 * std::clamp(z - 2.0, 0.0, 2.0));
        };
        const double bound = (0.9 * h) * (0.9 * h) / 8.0 + 1e-6;
        // Every node: exact where the volume has a node (or is constant), within the chord
        // error where only the quad has one. The first node of a step is the value before it.
        for (std::size_t i = 0; i < product.size(); ++i) {
            const float z = product.depth(i);
            const bool before = i + 1 < product.size() && product.depth(i + 1) == z;
            const bool volumeNode = z <= 2.0f || z >= 4.0f ||
                                    std::find(volume.depths().begin(), volume.depths().end(), z) !=
                                        volume.depths().end();
            CHECK(std::abs(product.value(i) - exact(z, before)) <= (volumeNode ? 2e-6 : bound));
        }
        float left = 0.0f;
        product.evaluateBefore(q, &left);
        CHECK(std::abs(left - exact(q, true)) <= bound);
        CHECK(std::abs(product.evaluate(q) - exact(q, false)) <= bound);
        CHECK(product.evaluate(q) == Approx(0.6 * left).epsilon(1e-6)); // the quad's own step
        for (double z = 0.0; z <= 6.0; z += 0.001) {
            if (std::abs(z - q) > 1e-9) {
                CHECK(std::abs(product.evaluate(z) - exact(z, false)) <= bound);
            }
        }
    }
}

TEST_CASE("Volume marching: empty-space skipping leaves no nodes between blobs and matches the full march",
          "[volume]")
{
    const VolumeScene scene = cloudScene();
    VolumeMarchOptions full;
    full.skipEmptySpace = false;
    double worst = 0.0;
    std::uint64_t skippedSamples = 0, fullSamples = 0;
    for (int i = 0; i < 60; ++i) {
        const Ray ray = makeRay(Vec3(-0.3, 0.6 + 0.02 * i, 0.9 + 0.01 * i), Vec3(1, 0.02, -0.01));
        VolumeMarchStats s1, s2;
        const TransmittanceFunction a = marchRay(scene, ray, 0.02, 0.0f, VolumeMarchOptions(), &s1);
        const TransmittanceFunction b = marchRay(scene, ray, 0.02, 0.0f, full, &s2);
        skippedSamples += s1.samples;
        fullSamples += s2.samples;
        worst = std::max(worst, maxAbsDifference(a, b));
        CHECK_NOTHROW(a.validate());
        // The blobs are 8.8 units apart in x: between them (x in [2.1, 9.1]) T is constant.
        for (std::size_t k = 0; k < a.size(); ++k) {
            const double x = ray.at(a.depth(k)).x;
            CHECK(!(x > 2.1 && x < 9.1));
        }
    }
    CHECK(worst < 1e-4);
    // Spans are resolved per 8^3 leaf: 2 x 24 of the 104 voxels of the bounding box.
    CHECK(static_cast<double>(skippedSamples) < 0.6 * static_cast<double>(fullSamples));
}

TEST_CASE("Volume marching: rays that miss, and ray limits", "[volume]")
{
    VolumeScene scene;
    scene.addBox(box(Vec3(0, 0, 0), Vec3(1, 1, 1), 1.0f));
    VdbVolumeDesc g;
    g.file = cloudFile();
    scene.addVdb(g);
    auto marcher = scene.makeMarcher(0.1);
    VolumeTransmittanceBuilder builder(1);
    marcher->march(makeRay(Vec3(-5, 5, 5), Vec3(0, 1, 0)), builder); // misses everything
    CHECK(builder.finish().empty());
    CHECK(marcher->stats().rays == 0);
    CHECK(marcher->stats().samples == 0);
    // Limits clip the span: tMin inside the box, tMax before its far side.
    marcher->march(makeRay(Vec3(0.5, 0.5, -1), Vec3(0, 0, 1), 1.25, 1.75), builder);
    const TransmittanceFunction t = builder.finish();
    REQUIRE(t.size() >= 2);
    CHECK(t.depth(0) == 1.25f);
    CHECK(t.depth(t.size() - 1) == 1.75f);
    CHECK(t.value(t.size() - 1) == Approx(std::exp(-0.5)).epsilon(1e-6));
    CHECK(marcher->stats().rays == 1);
    // A ray pointing away.
    marcher->march(makeRay(Vec3(0.5, 0.5, -1), Vec3(0, 0, -1)), builder);
    CHECK(builder.finish().empty());
    CHECK(marcher->stats().rays == 1);
}
