// The bake of surfaces far from the world's origin (georeferenced sets): coordinates of 7e5,
// where a float's step is 1/16 and a map pixel of 0.01 units is a sixth of it.

#include "bake/Bake.h"
#include "core/LightProjection.h"
#include "io/DeepShadowMap.h"
#include "surface/Shapes.h"
#include "surface/SurfaceScene.h"

#include <catch2/catch.hpp>

#include "BakeTestUtil.h"

#include <algorithm>

using namespace dsm;
using namespace dsm::test;

TEST_CASE("Bake far from the origin: an edge's pixel gets the edge's coverage", "[bake][surface][precision]")
{
    // A quad of opacity a covering world x <= X under a directional light looking down -y,
    // 0.01-unit pixels, the edge pixel 0.3 covered (TriangleMesh positions are
    // floats, so X is a float: 7e5 exactly). With 10 x 10 stratified samples the edge is on a
    // stratum boundary, so every pixel's coverage is exact: V behind = 1 - a * covered
    // fraction, with the fraction from the light's own projection of the edge. The same bake
    // at the origin checks the test itself.
    const float alpha = 0.6f;
    for (double world : {0.0, 7e5}) {
        INFO("world " << world);
        SurfaceScene surfaces;
        surfaces.addMesh(makeQuad({world - 0.5, world, world}, {0, 1, 0}, {1, 1}, Rgb{alpha, alpha, alpha}));
        surfaces.commit();
        BakeScene scene;
        scene.surfaces = &surfaces;
        scene.light.type = LightType::Directional;
        // Pixel boundaries at world x = X - 0.013, X - 0.003, X + 0.007, X + 0.017, X + 0.027:
        // the window's centre is 0.007 past the edge, so the edge pixel is 0.3 covered whichever
        // way the light's x axis points.
        scene.light.from = {world + 0.007, world + 10.0, world};
        scene.light.to = {world + 0.007, world, world};
        scene.light.up = {0, 0, 1};
        scene.light.size[0] = 0.04;
        scene.light.size[1] = 0.02;
        scene.light.nearDepth = 0.0;
        scene.light.farDepth = 20.0;
        BakeSettings settings = exactSettings(4, 2);
        settings.samples = 10;
        const std::string path = tmpPath("far-edge.dtex");
        bake(scene, settings, path);
        const DeepShadowMap map(path);

        const LightProjection light(scene.light, 4, 2);
        const double edge = light.project({world, world, world}).x;              // raster x of the edge
        const bool coveredLeft = light.project({world - 0.5, world, world}).x < edge; // which side the quad is
        for (int i = 0; i < 4; ++i) {
            const double left = std::clamp(edge - i, 0.0, 1.0); // the part of pixel i left of the edge
            const double covered = coveredLeft ? left : 1.0 - left;
            INFO("pixel " << i << ", covered " << covered);
            for (int j = 0; j < 2; ++j) {
                CHECK(map.pixelVisibility(i, j, 5.0) == 1.0f);
                CHECK(map.pixelVisibility(i, j, 10.5) == Approx(1.0 - alpha * covered).margin(1e-5));
            }
        }
        // The edge pixel is the one with 0.3 or 0.7 of it covered.
        const int edgePixel = static_cast<int>(edge);
        CHECK(edge - edgePixel == Approx(coveredLeft ? 0.3 : 0.7).margin(1e-6));
    }
}
