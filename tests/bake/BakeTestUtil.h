#pragma once
// Shared by the bake tests: scratch paths, file bytes, and the light and settings most of
// them bake with.

#include "bake/Bake.h"
#include "io/DeepShadowMap.h"

#include <algorithm>
#include <cmath>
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

/// Bakes the one 1-unit pixel under lightAbove(1, 1) (32 x 32 samples, a width-1 box, epsilon
/// 0) of @a surfaces into tmp/@a name, and returns the path: a strand's or a quad's coverage
/// is then V behind it.
inline std::string bakeOnePixel(const SurfaceSource& surfaces, const std::string& name, int threads = 1)
{
    BakeScene scene;
    scene.light = lightAbove(1, 1);
    scene.surfaces = &surfaces;
    BakeSettings settings = exactSettings(1, 1);
    settings.samples = 32;
    settings.threads = threads;
    const std::string path = tmpPath(name);
    bake(scene, settings, path);
    return path;
}

/// A map's pixel read as its interpretation says, by linear scan over the stored nodes (not
/// the library's evaluator): the value at z, or the left limit at z.
inline double readStored(const VisibilityFunction& f, Interpretation interpretation, double z, bool before,
                         int channel = 0)
{
    const int c = f.channels() == 1 ? 0 : channel;
    if (f.empty()) {
        return 1.0;
    }
    std::size_t last = f.size(); // the last node at (or before, for the left limit) z
    for (std::size_t k = 0; k < f.size(); ++k) {
        if (before ? f.depth(k) < z : f.depth(k) <= z) {
            last = k;
        }
    }
    if (last == f.size()) {
        return f.value(0, c);
    }
    if (interpretation == Interpretation::Discrete || last + 1 == f.size()) {
        return f.value(last, c);
    }
    // Continuous: on the segment from node `last`; for the left limit at a node depth, that
    // segment ends at the first node at z.
    const double z0 = f.depth(last), z1 = f.depth(last + 1);
    return f.value(last, c) + (z - z0) / (z1 - z0) * (double(f.value(last + 1, c)) - f.value(last, c));
}

// The largest difference between two maps' pixels, each read in its interpretation, in every
// channel, probed at both sides of every node depth of either and at midpoints.
inline double mapDifference(const DeepShadowMap& a, const DeepShadowMap& b)
{
    double worst = 0.0;
    for (int j = 0; j < a.height(); ++j) {
        for (int i = 0; i < a.width(); ++i) {
            const VisibilityFunction fa = a.pixelFunction(i, j), fb = b.pixelFunction(i, j);
            std::vector<double> depths(fa.depths().begin(), fa.depths().end());
            depths.insert(depths.end(), fb.depths().begin(), fb.depths().end());
            std::sort(depths.begin(), depths.end());
            const std::size_t n = depths.size();
            for (std::size_t k = 0; k + 1 < n; ++k) {
                depths.push_back(0.5 * (depths[k] + depths[k + 1]));
            }
            for (double z : depths) {
                for (bool before : {false, true}) {
                    for (int c = 0; c < std::max(fa.channels(), fb.channels()); ++c) {
                        worst = std::max(worst, std::abs(readStored(fa, a.header().interpretation, z, before, c) -
                                                         readStored(fb, b.header().interpretation, z, before, c)));
                    }
                }
            }
        }
    }
    return worst;
}

} // namespace dsm::test
