// Writes the maps tests/capi/TestCapi.c reads, with values it knows: grey.dtex, 4 x 4 pixels
// (tiles of 2), raster x = world x + 2, y = 2 - world y, depth = world z; pixel (i, j) steps
// from 1 to v = 0.05 (1 + i + 4 j) at depth 5 and to v / 2 at depth 8. rgb.dtex, 2 x 2: a
// step at depth 3 to (0.2, 0.5, 0.8). Both record metadata "origin" = "capi test".
#include "io/DtexWriter.h"

#include <cstdio>
#include <string>

int main(int argc, char** argv)
{
    if (argc != 2) {
        std::fprintf(stderr, "usage: %s FOLDER\n", argv[0]);
        return 2;
    }
    const std::string folder = argv[1];
    dsm::DtexWriterSettings grey;
    grey.width = grey.height = 4;
    grey.tileWidth = grey.tileHeight = 2;
    grey.epsilon = 0.0f;
    grey.lightToRaster.m[0] = {1, 0, 0, 2};
    grey.lightToRaster.m[1] = {0, -1, 0, 2};
    grey.metadata.emplace_back("origin", "capi test");
    grey.durable = false;
    dsm::DtexWriter g(folder + "/grey.dtex", grey);
    for (int j = 0; j < 4; ++j) {
        for (int i = 0; i < 4; ++i) {
            const float v = 0.05f * float(1 + i + 4 * j);
            dsm::VisibilityFunction f(1);
            f.appendUniform(5.0f, 1.0f);
            f.appendUniform(5.0f, v);
            f.appendUniform(8.0f, v);
            f.appendUniform(8.0f, v / 2);
            g.writePixel(i, j, f);
        }
    }
    g.finish();

    dsm::DtexWriterSettings rgb = grey;
    rgb.width = rgb.height = 2;
    rgb.channels = 3;
    dsm::DtexWriter c(folder + "/rgb.dtex", rgb);
    const float lit[3] = {1, 1, 1}, shadow[3] = {0.2f, 0.5f, 0.8f};
    for (int j = 0; j < 2; ++j) {
        for (int i = 0; i < 2; ++i) {
            dsm::VisibilityFunction f(3);
            f.append(3.0f, lit);
            f.append(3.0f, shadow);
            c.writePixel(i, j, f);
        }
    }
    c.finish();
    std::FILE* text = std::fopen((folder + "/not-a-map.dtex").c_str(), "w");
    std::fputs("this is not a deep shadow map\n", text);
    std::fclose(text);
    return 0;
}
