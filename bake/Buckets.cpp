// How a map is cut: into buckets for the workers, and into parts for several machines.

#include "bake/detail/Baker.h"

#include "core/Error.h"

#include <algorithm>
#include <cmath>

namespace dsm {
namespace detail {

// The largest bucket side up to the tile size whose samples fit MAX_BUCKET_SAMPLES; two
// tiles a side under a filter with a margin (each bucket traces its margin again: 34^2 /
// 32^2 = 1.13 of the rays at 32-pixel tiles and a one-pixel margin, 66^2 / 64^2 = 1.06
// with 2 x 2 tiles; half that under the Gaussian of width 2, whose margin pixels have
// half their samples traced), unless the bake is of chosen tiles.
int Baker::bucketSize(int tileSize, bool chosenTiles) const
{
    constexpr std::uint64_t MAX_BUCKET_SAMPLES = 1u << 20; // about 60 MB of functions a worker
    int size = mMargin > 0 && !chosenTiles ? 2 * tileSize : tileSize;
    auto samples = [&](int b) {
        const std::uint64_t side = static_cast<std::uint64_t>(b) + 2 * static_cast<std::uint64_t>(mMargin);
        return side * side * static_cast<std::uint64_t>(mPattern.samplesPerPixel());
    };
    while (size > 1 && samples(size) > MAX_BUCKET_SAMPLES) {
        size = (size + 1) / 2;
    }
    return size;
}

// Buckets are tiles, or quarters, sixteenths... of tiles when a worker's sample functions
// (bucket plus filter margin, times samples per pixel) would exceed MAX_BUCKET_SAMPLES; only
// those of the tiles the settings' tile list asks for, cut to the settings' region, in
// row-major order.
std::vector<Bucket> makeBuckets(const BakeSettings& settings, int bucketSize)
{
    std::vector<Bucket> buckets;
    const PixelRect all{0, 0, settings.width, settings.height};
    const PixelRect region = settings.region.empty() ? all : settings.region.intersect(all);
    const int t = settings.tileSize;
    const int tilesX = (settings.width + t - 1) / t;
    auto inTiles = [&](int x, int y) {
        return settings.tiles.empty() ||
               std::find(settings.tiles.begin(), settings.tiles.end(), (y / t) * tilesX + x / t) != settings.tiles.end();
    };
    for (int y = region.y0 / bucketSize * bucketSize; y < region.y1; y += bucketSize) {
        for (int x = region.x0 / bucketSize * bucketSize; x < region.x1; x += bucketSize) {
            const PixelRect cut = PixelRect{x, y, x + bucketSize, y + bucketSize}.intersect(region);
            if (!cut.empty() && inTiles(x, y)) {
                buckets.push_back({cut.x0, cut.y0, cut.x1, cut.y1});
            }
        }
    }
    return buckets;
}

} // namespace detail

PixelRect mapPart(int width, int height, int tileSize, int part, int parts)
{
    if (parts < 1 || part < 0 || part >= parts || width < 1 || height < 1 || tileSize < 1) {
        DSM_THROW(ValueError, "part " << part + 1 << " of " << parts << " is not a part of a map");
    }
    const int tilesX = (width + tileSize - 1) / tileSize, tilesY = (height + tileSize - 1) / tileSize;
    // The grid whose pieces are the most nearly square, of those the tiles allow.
    int columns = 0;
    double best = INFINITY;
    for (int c = 1; c <= parts; ++c) {
        const int r = parts / c;
        if (c * r != parts || c > tilesX || r > tilesY) {
            continue;
        }
        const double aspect = std::abs(std::log((double(width) / c) / (double(height) / r)));
        if (aspect < best) {
            best = aspect;
            columns = c;
        }
    }
    if (columns == 0) {
        DSM_THROW(ValueError, "a " << width << " x " << height << " map has " << tilesX << " x " << tilesY << " tiles of "
                                   << tileSize << " pixels, too few to cut into " << parts
                                   << " parts along tile edges: use fewer parts or smaller tiles");
    }
    const int rows = parts / columns;
    auto edge = [&](int k, int n, int tiles, int size) { // the k-th of n cuts, on a tile edge
        return std::min(size, static_cast<int>((static_cast<long long>(tiles) * k + n / 2) / n) * tileSize);
    };
    const int i = part % columns, j = part / columns;
    return {edge(i, columns, tilesX, width), edge(j, rows, tilesY, height), edge(i + 1, columns, tilesX, width),
            edge(j + 1, rows, tilesY, height)};
}

} // namespace dsm
