// Loads a scene from JSON text (a slab of smoke under a directional light, and a camera),
// bakes its map through the pipeline (as dsm bake does), looks the map up under the slab, and
// renders the camera's view. Exit 0 when V = exp(-sigma d) under the slab and the image was
// written.
#include "io/DeepShadowMap.h"
#include "pipeline/BakePipeline.h"
#include "render/Renderer.h"
#include "scene/SceneFile.h"

#include <cmath>
#include <cstdio>
#include <string>

int main(int argc, char** argv)
{
    const std::string folder = argc > 1 ? argv[1] : ".";
    dsm::Scene scene = dsm::parseScene(R"({
        "light": {"from": [0, 10, 0], "to": [0, 0, 0], "size": [4, 4], "near": 1, "far": 20},
        "camera": {"from": [3, 2, 3], "to": [0, 0, 0], "resolution": [32, 24]},
        "map": {"resolution": [16, 16], "samples": 2, "epsilon": 0.001},
        "objects": [{"type": "box_volume", "min": [-3, 1, -3], "max": [3, 2, 3], "density": 0.7},
                    {"type": "quad", "center": [0, 0, 0], "normal": [0, 1, 0], "size": [4, 4]}]})",
                                             "pipeline.json", folder);
    const std::string map = folder + "/pipeline.dtex";
    dsm::BakeRequest request;
    request.output = map;
    request.sceneName = "pipeline.json";
    const dsm::BakeSummary summary = dsm::bakeScene(scene, request, {}).summary;
    const dsm::DeepShadowMap shadows(map);
    dsm::LookupOptions lookup;
    lookup.bias = 0.0;
    const float v = shadows.visibility(dsm::Vec3{0.1, 0.5, -0.2}, lookup);
    dsm::RenderSettings settings;
    dsm::RenderStats stats;
    const dsm::Image image = dsm::render(scene, &shadows, settings, stats);
    dsm::writeImage(image, folder + "/pipeline.exr");
    std::printf("baked %llu rays; V under the slab %g (expected %g); rendered %d x %d\n",
                static_cast<unsigned long long>(summary.rays), double(v), std::exp(-0.7), image.width, image.height);
    return std::abs(v - std::exp(-0.7f)) < 2e-3f && image.width == 32 ? 0 : 1;
}
