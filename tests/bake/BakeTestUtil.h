#pragma once
// Shared by the bake tests: scratch paths, file bytes, and the light and settings most of
// them bake with.

#include "bake/Bake.h"

#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace dsm::test {

inline std::string tmpPath(const std::string& name) { return std::string(DSM_TEST_TMP_DIR) + "/" + name; }

inline std::vector<char> readBytes(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// A directional light 10 units above the origin looking down -y over a window of w x h
/// units, depths 0 to 20: a plane at height y is at depth 10 - y.
inline LightDesc lightAbove(double w = 4, double h = 4)
{
    LightDesc light;
    light.type = LightType::Directional;
    light.from = {0, 10, 0};
    light.to = {0, 0, 0};
    light.up = {0, 0, 1};
    light.size[0] = w;
    light.size[1] = h;
    light.nearDepth = 0.0;
    light.farDepth = 20.0;
    return light;
}

/// Settings whose result is exact: 2 x 2 samples, a width-1 box, no compression error, one
/// thread, 4-pixel tiles.
inline BakeSettings exactSettings(int width, int height)
{
    BakeSettings s;
    s.width = width;
    s.height = height;
    s.samples = 2;
    s.filter = PixelFilter(FilterType::Box, 1.0);
    s.epsilon = 0.0f;
    s.tileSize = 4;
    s.threads = 1;
    return s;
}

} // namespace dsm::test
