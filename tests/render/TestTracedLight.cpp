#include "render/TracedLight.h"

#include "core/VolumeTransmittance.h"

#include <catch2/catch.hpp>

#include "RenderTestUtil.h"

#include <cmath>
#include <random>

using namespace dsm;
using namespace dsm::test;

namespace {

// A directional light 10 units above the origin looking down -y over an 8 x 4 window, so a
// point at height y is at depth 10 - y. Under it, side by side along x:
//   x in [-4, 0.5]:  a box_volume slab of extinction 0.8 between heights 4 and 5.5 (1.5 thick);
//   x in [-0.5, 3]:  a quad of opacity 0.3 at height 3, below the slab;
//   x in [3, 4]:     nothing.
// Both reach past the window in z. A grey scene, so the three channels are equal.
const char* const SLAB_AND_QUAD = R"({
  "light": {"type": "directional", "from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1],
            "size": [8, 4], "near": 0, "far": 20},
  "map": {"resolution": [32, 16]},
  "objects": [
    {"type": "box_volume", "min": [-4, 4, -3], "max": [0.5, 5.5, 3], "density": 0.8},
    {"type": "quad", "center": [1.25, 3, 0], "normal": [0, 1, 0], "size": [3.5, 6], "opacity": 0.3}
  ]
})";

constexpr double SIGMA = 0.8, SLAB_TOP = 5.5, SLAB_BOTTOM = 4.0, SLAB_X1 = 0.5;
constexpr double QUAD_ALPHA = 0.3, QUAD_Y = 3.0, QUAD_X0 = -0.5, QUAD_X1 = 3.0;

// The slow obvious reference: what the light's vertical ray has crossed above world point p.
// Beer-Lambert through the part of the slab above p, exp(-sigma * thickness crossed), times
// 1 - alpha if the quad is above p. The two multiply: transmittances of what a ray crosses do.
double expectedTransmittance(const Vec3& p)
{
    double t = 1.0;
    if (p.x < SLAB_X1 && p.y < SLAB_TOP) {
        t *= std::exp(-SIGMA * (SLAB_TOP - std::max(p.y, SLAB_BOTTOM)));
    }
    if (p.x > QUAD_X0 && p.x < QUAD_X1 && p.y < QUAD_Y) {
        t *= 1.0 - QUAD_ALPHA;
    }
    return t;
}

// The traced light's visibility at world point p: p projected into the light's raster (as
// the renderer does), the ray through it traced with the scene's surfaces and volumes.
struct Traced
{
    Scene scene = sceneFromText(SLAB_AND_QUAD);
    TracedLight light{scene, 32, 16};
    std::unique_ptr<SurfaceTracer> tracer = scene.surfaces->makeSurfaceTracer();
    // A fine march: a homogeneous box is integrated exactly at its entry and exit and at each
    // lattice sample (constant extinction: the trapezoid rule is exact), and in between T is
    // linear, within step^2 sigma^2 / 8 = 8e-6 of the exponential.
    std::unique_ptr<VolumeMarcher> marcher = scene.volumes->makeMarcher(0.01);
    VolumeTransmittanceBuilder builder{3};
    TransmittanceFunction scratch{3};

    std::array<float, 3> at(const Vec3& p)
    {
        const LightProjection::RasterPosition r = light.light().project(p);
        REQUIRE(r.valid);
        std::array<float, 3> v{};
        light.visibility(r.x, r.y, r.depth, 0.0, tracer.get(), marcher.get(), builder, scratch, v.data());
        return v;
    }
};

} // namespace

TEST_CASE("TracedLight: a slab transmits exp(-sigma d), a quad 1 - alpha, both their product, nothing 1",
          "[render][traced]")
{
    Traced traced;
    REQUIRE(traced.light.light().width() == 32);
    // Depth along the light is 10 - y: the light's depth axis starts at the light (a scene
    // within 16 sizes of it keeps depth origin 0).
    CHECK(traced.light.light().project(Vec3(1, 2, 0)).depth == Approx(8.0));
    struct Case
    {
        const char* what;
        Vec3 p;
        double expected;
    };
    const Case cases[] = {
        {"below the slab only: all 1.5 of it", {-2, 1, 0.5}, std::exp(-SIGMA * 1.5)},
        {"inside the slab, 0.5 below its top", {-2, 5, -0.5}, std::exp(-SIGMA * 0.5)},
        {"between the slab and the quad: the quad is behind", {0, 3.5, 0}, std::exp(-SIGMA * 1.5)},
        {"below the slab and the quad", {0, 1, 0}, std::exp(-SIGMA * 1.5) * (1 - QUAD_ALPHA)},
        {"below the quad only", {2, 1, 1}, 1 - QUAD_ALPHA},
        {"above everything", {0, 7, 0}, 1.0},
        {"under nothing (beside the scene's box)", {3.5, 1, 0}, 1.0},
    };
    for (const Case& c : cases) {
        INFO(c.what << " at " << c.p);
        const auto v = traced.at(c.p);
        for (int ch = 0; ch < 3; ++ch) {
            CHECK(v[ch] == Approx(c.expected).margin(2e-5));
        }
    }
}

TEST_CASE("TracedLight: random points agree with Beer-Lambert times the quad's 1 - alpha", "[render][traced]")
{
    Traced traced;
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> ux(-3.9, 3.9), uy(0.0, 7.0), uz(-1.9, 1.9);
    int tested = 0;
    for (int k = 0; k < 300; ++k) {
        const Vec3 p(ux(rng), uy(rng), uz(rng));
        // Not at an edge in x or a boundary in depth: the light's ray starts at a sample of
        // the raster, which lands on the point only to rounding.
        bool nearEdge = false;
        for (double e : {SLAB_X1, QUAD_X0, QUAD_X1}) {
            nearEdge = nearEdge || std::abs(p.x - e) < 1e-3;
        }
        for (double e : {SLAB_TOP, SLAB_BOTTOM, QUAD_Y}) {
            nearEdge = nearEdge || std::abs(p.y - e) < 1e-3;
        }
        if (nearEdge) {
            continue;
        }
        ++tested;
        INFO("point " << p);
        CHECK(traced.at(p)[0] == Approx(expectedTransmittance(p)).margin(2e-5));
    }
    CHECK(tested > 290);
}
