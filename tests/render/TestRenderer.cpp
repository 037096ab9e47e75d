#include "render/Renderer.h"

#include "bake/Bake.h"
#include "core/Error.h"
#include "io/DeepShadowMap.h"
#include "io/LookupRequest.h"

#include <catch2/catch.hpp>

#include "RenderTestUtil.h"

#include <cmath>

using namespace dsm;
using namespace dsm::test;

namespace {

// A white ground at y = 0 under a directional light straight above it (depth 10 - y), and
// between them, in five bands 2 units wide along x (each reaching past the view in z):
//   x in [-5, -3]: nothing                        T = 1
//   x in [-3, -1]: a slab of extinction 0.7, 1 thick (heights 6 to 7)   T = exp(-0.7)
//   x in [-1,  1]: the slab and a quad of opacity 0.4 at height 8      T = exp(-0.7) * 0.6
//   x in [ 1,  3]: the quad only                                        T = 0.6
//   x in [ 3,  5]: an opaque quad at height 8                           T = 0
// The camera is at height 5, below all of them, looking straight down (image right = +x,
// image up = -z): every camera ray meets the ground and nothing else. Its fov spans the
// shorter (vertical) side with tan(fov / 2) = 0.4, so the 100 x 40 image sees x in [-5, 5]
// and z in [-2, 2]: a camera pixel is 0.1 units of ground.
const char* const BANDS = R"({
  "light": {"type": "directional", "from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1],
            "size": [12, 8], "near": 0, "far": 20},
  "camera": {"from": [0, 5, 0], "to": [0, 0, 0], "up": [0, 0, -1], "fov": 43.602818972703624,
             "resolution": [100, 40]},
  "map": {"resolution": [48, 32], "samples": 2, "jitter": false, "filter": {"type": "box", "width": 1},
          "epsilon": 0.01, "volume_step": 0.05, "tile_size": 16},
  "objects": [
    {"type": "box_volume", "min": [-3, 6, -4], "max": [1, 7, 4], "density": 0.7},
    {"type": "quad", "center": [1, 8, 0], "normal": [0, 1, 0], "size": [4, 8], "opacity": 0.4},
    {"type": "quad", "center": [4, 8, 0], "normal": [0, 1, 0], "size": [2, 8], "opacity": 1},
    {"type": "quad", "center": [0, 0, 0], "normal": [0, 1, 0], "size": [12, 8], "opacity": 1}
  ]
})";

constexpr double CAMERA_HEIGHT = 5.0, TAN_HALF = 0.4;
const double BAND_EDGES[] = {-3, -1, 1, 3, 5}; // 5: the opaque quad ends, lit beyond

// The light's transmittance to ground point x, from the bands above.
double bandTransmittance(double x)
{
    if (x < -3) {
        return 1.0;
    }
    if (x < -1) {
        return std::exp(-0.7);
    }
    if (x < 1) {
        return std::exp(-0.7) * 0.6;
    }
    if (x < 3) {
        return 0.6;
    }
    return 0.0;
}

// Where pixel (px, py)'s centre ray meets the ground of a camera at (cx, 5, 0) looking down,
// worked out from the pinhole: direction forward + u right + v up with
// u = (2 (px + 0.5) / W - 1) tan(fov / 2) aspect and v = (1 - 2 (py + 0.5) / H) tan(fov / 2),
// scaled by the height to reach y = 0 (forward is -y, right +x, up -z).
Vec3 groundPoint(int px, int py, int w, int h, double cx = 0.0)
{
    const double aspect = double(w) / h;
    const double u = (2.0 * (px + 0.5) / w - 1.0) * TAN_HALF * aspect;
    const double v = (1.0 - 2.0 * (py + 0.5) / h) * TAN_HALF;
    return {cx + CAMERA_HEIGHT * u, 0.0, -CAMERA_HEIGHT * v};
}

double distanceToBandEdge(double x)
{
    double d = 1e9;
    for (double e : BAND_EDGES) {
        d = std::min(d, std::abs(x - e));
    }
    return d;
}

float grey(const Image& image, int x, int y)
{
    return image.rgb[3 * (static_cast<std::size_t>(y) * image.width + x)];
}

struct BandsScene
{
    Scene scene = sceneFromText(BANDS, "bands.json");
    std::string mapPath = scratchPath("bands.dtex");
    std::unique_ptr<DeepShadowMap> map;

    BandsScene()
    {
        BakeSettings settings = scene.settings;
        settings.threads = 2;
        bake(scene.bakeScene(), settings, mapPath);
        map = std::make_unique<DeepShadowMap>(mapPath);
    }

    // As dsm render does by default: the map's recommended filter, each surface point's own
    // bias; the scene's volume step.
    RenderSettings settings(ShadowMode mode) const
    {
        RenderSettings s;
        s.shadows = mode;
        s.lookup = lookupOptionsFor(map.get(), LookupRequest{});
        s.volumeStep = scene.settings.volumeStep;
        s.threads = 2;
        return s;
    }

    Image render(ShadowMode mode, RenderStats& stats) const
    {
        return dsm::render(scene, map.get(), settings(mode), stats);
    }
};

} // namespace

TEST_CASE("Renderer: a shadowed ground pixel over a lit one, less the ambient, is the light's transmittance",
          "[render][renderer]")
{
    // The shading model (Renderer.h, Renderer.cpp): an opaque white Lambertian ground point
    // reflects albedo * (ambient + T * cos), T the light's visibility and cos that of the
    // light on the normal (1 here, the light is straight above). Under the opaque quad T = 0,
    // so that pixel is albedo * ambient, D; a lit pixel is albedo * (ambient + 1), L. Any
    // pixel P then has T = (P - D) / (L - D): albedo and ambient cancel, whatever they are.
    BandsScene s;
    RenderStats stats;
    const Image traced = s.render(ShadowMode::Raytrace, stats);
    const Image mapped = s.render(ShadowMode::Dsm, stats);
    REQUIRE(traced.width == 100);
    REQUIRE(traced.height == 40);
    // Columns 9 and 89: ground x = -4.05 (lit) and 3.95 (under the opaque quad).
    REQUIRE(groundPoint(9, 20, 100, 40).x == Approx(-4.05));
    REQUIRE(groundPoint(89, 20, 100, 40).x == Approx(3.95));
    const double lit = grey(traced, 9, 20), dark = grey(traced, 89, 20);
    REQUIRE(dark > 0.0);   // the ambient light
    REQUIRE(lit > 2 * dark); // and the light's
    int checked = 0;
    for (int y = 0; y < traced.height; ++y) {
        for (int x = 0; x < traced.width; ++x) {
            const Vec3 g = groundPoint(x, y, traced.width, traced.height);
            // Traced shadows are exact at the pixel's own ground point; keep off the edges
            // only by what float rounding of the point could move it.
            if (distanceToBandEdge(g.x) < 1e-3) {
                continue;
            }
            ++checked;
            INFO("pixel (" << x << ", " << y << "), ground " << g);
            const double expected = bandTransmittance(g.x);
            // Ambient, albedo and T in float: a few float ulps of 1.
            CHECK((grey(traced, x, y) - dark) / (lit - dark) == Approx(expected).margin(1e-5));
            // Grey light on a white ground: the three channels are equal.
            CHECK(traced.rgb[3 * (std::size_t(y) * traced.width + x) + 2] == grey(traced, x, y));
            // Through the map, away from the edges its filters blur (below): T within the
            // map's epsilon (its compression error) plus float rounding.
            if (distanceToBandEdge(g.x) > 0.5) {
                CHECK((grey(mapped, x, y) - dark) / (lit - dark) ==
                      Approx(expected).margin(s.map->epsilon() + 1e-4));
            }
        }
    }
    CHECK(checked == 100 * 40); // no pixel centre lands on an edge
}

TEST_CASE("Renderer: map shadows and traced shadows agree away from shadow edges", "[render][renderer]")
{
    // Away from an edge by more than the map's blur, a map lookup reads the same occluders
    // the traced ray crosses. The blur: the bake's width-1 box (half a map pixel) plus the
    // recommended lookup filter, a width-2 triangle (one map pixel), at 0.25 units a map pixel
    // 0.375 units, plus half a camera pixel (0.05): 0.5 is clear of it. There the map's V is
    // within its epsilon of the true one (lossless samples of uniform occluders, exact slab
    // ends), and a pixel is albedo (0.8, Renderer.cpp) times V, so within 0.8 epsilon + 1e-4.
    BandsScene s;
    RenderStats stats;
    const Image traced = s.render(ShadowMode::Raytrace, stats);
    const Image mapped = s.render(ShadowMode::Dsm, stats);
    REQUIRE(mapped.rgb.size() == traced.rgb.size());
    const double tolerance = 0.8 * s.map->epsilon() + 1e-4;
    int compared = 0, nearEdges = 0;
    double worstNearEdge = 0.0;
    for (int y = 0; y < traced.height; ++y) {
        for (int x = 0; x < traced.width; ++x) {
            const Vec3 g = groundPoint(x, y, traced.width, traced.height);
            for (int c = 0; c < 3; ++c) {
                const std::size_t i = 3 * (std::size_t(y) * traced.width + x) + c;
                const double d = std::abs(double(mapped.rgb[i]) - traced.rgb[i]);
                if (distanceToBandEdge(g.x) > 0.5) {
                    INFO("pixel (" << x << ", " << y << ") channel " << c << ", ground " << g);
                    CHECK(d <= tolerance);
                    compared += c == 0;
                } else {
                    worstNearEdge = std::max(worstNearEdge, d);
                    nearEdges += c == 0;
                }
            }
        }
    }
    // Within 0.5 of the five edges: x in [-3.5, -2.5], ..., [2.5, 3.5] and [4.5, 5]: 4.5 of
    // the 10 units of x seen. The other 55 columns were compared.
    CHECK(compared == 55 * 40);
    CHECK(nearEdges > 0);
    // And the comparison can fail: at the edges the map's blur shows.
    CHECK(worstNearEdge > 10 * tolerance);
}

TEST_CASE("Renderer: the image has the camera's size, and one shading point per camera ray on the ground",
          "[render][renderer]")
{
    // A shading point is a point whose light visibility is asked (RenderStats): one per
    // surface a camera ray meets that removes light, one per volume segment it crosses. Every
    // camera ray of the bands scene meets the opaque ground and nothing else: one each.
    BandsScene s;
    for (ShadowMode mode : {ShadowMode::Raytrace, ShadowMode::Dsm}) {
        RenderStats stats;
        const Image image = s.render(mode, stats);
        CHECK(image.width == 100);
        CHECK(image.height == 40);
        CHECK(image.rgb.size() == std::size_t(100) * 40 * 3);
        CHECK(stats.shadingPoints == 100u * 40u);
        CHECK(stats.seconds > 0.0);
    }

    // Another size through the camera (what --resolution sets), and the camera moved to
    // x = 3 so that the ground's edge at x = 6 is in view: the rays past it meet nothing and
    // ask nothing. Which those are comes from the pinhole's geometry: ground x = 3 + 5 u,
    // u = (2 (px + 0.5) / 30 - 1), so columns 0 to 23 (x <= 5.83) hit and 24 on (x >= 6.17) miss.
    Scene& scene = s.scene;
    scene.camera->from = Vec3(3, 5, 0);
    scene.camera->to = Vec3(3, 0, 0);
    scene.camera->width = 30;
    scene.camera->height = 12;
    std::uint64_t onGround = 0;
    for (int y = 0; y < 12; ++y) {
        for (int x = 0; x < 30; ++x) {
            onGround += groundPoint(x, y, 30, 12, 3.0).x < 6.0;
        }
    }
    REQUIRE(onGround == 24u * 12u);
    for (ShadowMode mode : {ShadowMode::Raytrace, ShadowMode::Dsm}) {
        RenderStats stats;
        const Image image = s.render(mode, stats);
        CHECK(image.width == 30);
        CHECK(image.height == 12);
        CHECK(image.rgb.size() == std::size_t(30) * 12 * 3);
        CHECK(stats.shadingPoints == onGround);
        // Past the ground: the background, the same in every such pixel and not the ground's
        // ambient-lit grey (the opaque quad's shadow falls on x in [3, 5]).
        CHECK(grey(image, 29, 0) == grey(image, 25, 11));
        CHECK(grey(image, 29, 0) != grey(image, 5, 6));
    }
}

TEST_CASE("Renderer: refuses a scene without a camera and map shadows without a map", "[render][renderer]")
{
    BandsScene s;
    RenderStats stats;
    CHECK_THROWS_MATCHES(dsm::render(s.scene, nullptr, s.settings(ShadowMode::Dsm), stats), ValueError,
                         Catch::Message("rendering with deep shadow map lookups needs a map"));
    s.scene.camera.reset();
    CHECK_THROWS_MATCHES(dsm::render(s.scene, s.map.get(), s.settings(ShadowMode::Dsm), stats), SceneError,
                         Catch::Message("bands.json: the scene has no \"camera\"; add one to render it"));
}
