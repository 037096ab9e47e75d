// Writes a 2 x 2 map whose pixels hold a step from 1 to 0.25 at depth 5, opens it, and looks
// up a world point behind the step through the stored matrices. Exit 0 when V is 0.25.
#include "io/DeepShadowMap.h"
#include "io/DtexWriter.h"

#include <cmath>
#include <cstdio>
#include <string>

int main(int argc, char** argv)
{
    const std::string path = argc > 1 ? argv[1] : "consumer.dtex";
    dsm::DtexWriterSettings settings;
    settings.width = 2;
    settings.height = 2;
    settings.tileWidth = settings.tileHeight = 2;
    // Light camera = world; raster x = world x + 1, raster y = 1 - world y.
    settings.lightToRaster.m[0] = {1, 0, 0, 1};
    settings.lightToRaster.m[1] = {0, -1, 0, 1};
    dsm::DtexWriter writer(path, settings);
    dsm::VisibilityFunction step(1);
    step.appendUniform(5.0f, 1.0f);
    step.appendUniform(5.0f, 0.25f);
    for (int j = 0; j < 2; ++j) {
        for (int i = 0; i < 2; ++i) {
            writer.writePixel(i, j, step);
        }
    }
    writer.finish();

    const dsm::DeepShadowMap map(path);
    const float behind = map.visibility(dsm::Vec3{0.5, 0.5, 7.0});
    const float before = map.visibility(dsm::Vec3{0.5, 0.5, 3.0});
    std::printf("V before the step %g, behind it %g\n", double(before), double(behind));
    return std::abs(behind - 0.25f) < 1e-6f && before == 1.0f ? 0 : 1;
}
