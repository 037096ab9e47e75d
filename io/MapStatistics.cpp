#include "io/MapStatistics.h"

#include <algorithm>

namespace dsm {

MapStatistics mapStatistics(const DeepShadowMap& map)
{
    MapStatistics s;
    const DtexHeader& h = map.header();
    for (std::uint32_t t = 0; t < h.tileCount; ++t) {
        const TileTableEntry& e = map.source().entry(static_cast<int>(t));
        const int x0 = static_cast<int>(e.tileX * h.tileWidth), y0 = static_cast<int>(e.tileY * h.tileHeight);
        const int x1 = std::min(map.width(), x0 + static_cast<int>(h.tileWidth));
        const int y1 = std::min(map.height(), y0 + static_cast<int>(h.tileHeight));
        s.nodes += e.nodeCount;
        if (e.empty()) {
            ++s.emptyTiles;
            const std::uint64_t n = static_cast<std::uint64_t>(x1 - x0) * static_cast<std::uint64_t>(y1 - y0);
            s.emptyPixels += n;
            s.fullyLitPixels += n;
            continue;
        }
        ++s.tilesByCompression[toString(e.compression)];
        s.storedBytes += e.storedSize;
        s.decodedBytes += e.uncompressedSize;
        for (int j = y0; j < y1; ++j) {
            for (int i = x0; i < x1; ++i) {
                const VisibilityFunction f = map.pixelFunction(i, j);
                s.emptyPixels += f.empty();
                s.maxNodes = std::max<std::uint64_t>(s.maxNodes, f.size());
                // Fully lit: V = 1 at every depth (the deep EXR export's pixels without samples).
                bool lit = true;
                for (std::size_t k = 0; k < f.size() && lit; ++k) {
                    for (int c = 0; c < f.channels(); ++c) {
                        lit = lit && f.value(k, c) >= 1.0f;
                    }
                }
                s.fullyLitPixels += lit;
                if (!f.empty()) {
                    s.nearestDepth = std::min(s.nearestDepth, double(f.depth(0)));
                    s.farthestDepth = std::max(s.farthestDepth, double(f.depth(f.size() - 1)));
                }
            }
        }
    }
    if (s.anyNodes()) {
        const PixelFilter filter = map.recommendedLookupFilter();
        const Matrix4 lightToWorld = map.worldToLight().inverse();
        s.biasNearest = map.selfShadowBias(lightToWorld.transformPoint(Vec3(0, 0, s.nearestDepth)), nullptr, filter);
        s.biasFarthest = map.selfShadowBias(lightToWorld.transformPoint(Vec3(0, 0, s.farthestDepth)), nullptr, filter);
    }
    return s;
}

} // namespace dsm
