// The estimate of a bake before it runs: exact rays and pixels, nodes and bytes from the
// cost probes' pixels.

#include "bake/detail/Baker.h"

#include "core/Threads.h"
#include "io/DtexWriter.h"
#include "io/TileCodec.h"

#include <algorithm>
#include <cmath>

namespace dsm {
namespace detail {
namespace {

// What the tiles' compression leaves of their bytes: the probe pixels' stored functions
// encoded as the writer encodes tiles (tileSize^2 pixels each, in probe order) and
// compressed with the bake's codec and level, each tile kept raw where that is smaller, as
// the writer keeps it. The probe pixels lie apart, so their tiles compress a little worse
// than the map's neighbouring pixels do: the estimate errs large.
double compressedFraction(const std::vector<VisibilityFunction>& stored, const BakeSettings& settings, int channels)
{
    if (stored.empty()) {
        return 1.0;
    }
    const std::size_t perTile = static_cast<std::size_t>(settings.tileSize) * settings.tileSize;
    const int level = compressionLevelUsed(settings.compression, settings.compressionLevel);
    double raw = 0.0, kept = 0.0;
    for (std::size_t first = 0; first < stored.size(); first += perTile) {
        const std::size_t count = std::min(perTile, stored.size() - first);
        const std::vector<std::uint8_t> bytes = encodeRawTile(stored.data() + first, static_cast<std::uint32_t>(count),
                                                              1, channels, settings.valueEncoding);
        const std::vector<std::uint8_t> packed =
            settings.compression == TileCompression::None
                ? bytes
                : compressBytes(settings.compression, level, bytes.data(), bytes.size());
        raw += double(bytes.size());
        bool empty = true; // a tile of empty pixels is stored as no bytes at all
        for (std::size_t i = first; i < first + count && empty; ++i) {
            empty = stored[i].size() == 0;
        }
        kept += empty ? 0.0 : double(std::min(bytes.size(), packed.size()));
    }
    return kept / raw;
}

} // namespace

BakeEstimate estimateImage(const BakeScene& scene, const BakeSettings& requested)
{
    const BakeSettings settings = resolvedSettings(scene, requested);
    const Baker baker(scene, settings);
    checkBakeFits(settings, baker);
    const std::vector<Bucket> buckets = makeBuckets(settings, baker.bucketSize(settings.tileSize, !settings.tiles.empty()));
    ProbeStats probes;
    probeBuckets(scene, settings, baker, buckets, &probes);
    BakeEstimate e;
    e.channels = baker.channels();
    const int margin = BucketFilter::margin(settings.filter);
    const double spp = double(settings.samples) * settings.samples;
    double largestBucketRays = 0.0;
    // A margin pixel's samples are traced where they reach the bucket (Baker::
    // addPixelToBatch): counted one by one, exactly, up to 2^24 margin samples in all;
    // beyond that every stride-th margin pixel stands for the others.
    double marginPixels = 0.0;
    for (const Bucket& b : buckets) {
        marginPixels += double(b.x1 - b.x0 + 2 * margin) * double(b.y1 - b.y0 + 2 * margin) -
                        double(b.x1 - b.x0) * double(b.y1 - b.y0);
    }
    const int stride = static_cast<int>(std::clamp(std::ceil(marginPixels * spp / double(1u << 24)), 1.0, 1e9));
    for (const Bucket& b : buckets) {
        const double w = b.x1 - b.x0, h = b.y1 - b.y0;
        e.pixels += static_cast<std::uint64_t>(w * h);
        const double inMargin = (w + 2 * margin) * (h + 2 * margin) - w * h;
        double rays = w * h * spp;
        if (inMargin > 0.0) {
            const auto [traced, seen] = baker.marginSamples(b, stride);
            rays += stride == 1 ? double(traced) : std::round(inMargin * spp * double(traced) / double(seen));
        }
        e.rays += static_cast<std::uint64_t>(rays);
        largestBucketRays = std::max(largestBucketRays, rays);
    }
    const double perRay = probes.rays > 0 ? probes.sampleNodes / probes.rays : 0.0;
    const double perPixel = probes.pixels > 0 ? probes.storedNodes / probes.pixels : 0.0;
    e.sampleNodes = perRay * double(e.rays);
    e.storedNodes = perPixel * double(e.pixels);
    const double valueBytes = settings.valueEncoding == ValueEncoding::Float16 ? 2.0 : 4.0;
    const double nodeBytes = 4.0 + valueBytes * e.channels;
    const double tiles = std::ceil(double(settings.width) / settings.tileSize) *
                         std::ceil(double(settings.height) / settings.tileSize);
    // docs/FORMAT.md: per pixel an 8-byte offset and a 4-byte count, per tile 16 bytes of
    // header (these are the tiles' bytes) and 48 of table entry.
    const double rawTileBytes = e.storedNodes * nodeBytes + double(e.pixels) * 12.0 + tiles * 16.0;
    const double ratio = compressedFraction(probes.stored, settings, e.channels);
    // About 1 KiB of header and metadata (bake settings, light, scene name).
    e.fileBytes = static_cast<std::uint64_t>(rawTileBytes * ratio + tiles * 48.0 + 1024.0);
    // Working memory: each worker's sample functions of its largest bucket (16 bytes a node
    // with the vectors' overhead), and tiles waiting in the writer (about two rows of them).
    const int threads = threadsFor(settings.threads);
    const double tilesPerRow = std::ceil(double(settings.width) / settings.tileSize);
    e.memoryBytes = static_cast<std::uint64_t>(threads * largestBucketRays * (perRay * 4.0 * (1 + e.channels) + 64.0) +
                                               2.0 * tilesPerRow * settings.tileSize * settings.tileSize *
                                                   (perPixel * nodeBytes + 4.0));
    return e;
}

} // namespace detail

BakeEstimate estimateBake(const BakeScene& scene, const BakeSettings& requested)
{
    if (scene.light.type == LightType::Point) {
        return detail::estimateCube(scene, requested);
    }
    return detail::estimateImage(scene, requested);
}

} // namespace dsm
