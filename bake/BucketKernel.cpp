// The bucket kernel: a bucket's samples traced row by row (plus the filter's margin), filtered
// band by band into its pixels' visibility, compressed, and handed to the writer tile by tile.

#include "bake/detail/Baker.h"

#include "core/Compressor.h"

#include <algorithm>

namespace dsm {
namespace detail {

// With no writer (BakeSettings::traceOnly) the samples are traced and nothing else.
void Baker::bakeBucket(const Bucket& b, Worker& w, DtexWriter* writer) const
{
    const int spp = mPattern.samplesPerPixel();
    const int rx0 = b.x0 - mMargin, ry0 = b.y0 - mMargin;
    const int rw = b.x1 - b.x0 + 2 * mMargin, rh = b.y1 - b.y0 + 2 * mMargin;
    const std::size_t regionSamples = static_cast<std::size_t>(rw) * rh * spp;
    w.samples.resize(regionSamples, TransmittanceFunction(1));
    w.offsets.resize(2 * regionSamples);
    // rowNodes[r]: the sample nodes of the region's rows before row r, for the rows traced.
    w.rowNodes.assign(static_cast<std::size_t>(rh) + 1, 0);
    int tracedRows = 0, releasedRows = 0;
    if (mAdaptive) {
        chooseRefinedPixels(b, rx0, ry0, rw, rh, w);
    }
    auto traceRowsBefore = [&](int rows) { // region rows [tracedRows, rows)
        for (; tracedRows < rows; ++tracedRows) {
            const std::size_t rowFirst = static_cast<std::size_t>(tracedRows) * rw * spp;
            for (int px = 0; px < rw; ++px) {
                const std::size_t pixel = static_cast<std::size_t>(tracedRows) * rw + px;
                const std::size_t first = pixel * spp;
                if (mAdaptive && w.counts[pixel] != spp) {
                    continue; // a coarse pixel: traced by chooseRefinedPixels
                }
                const std::uint8_t* present = nullptr;
                if (mNested) { // a refined pixel keeps its coarse samples and adds the others
                    w.present.assign(static_cast<std::size_t>(spp), 0);
                    nestedSamples(rx0 + px, ry0 + tracedRows, w);
                    for (const int s : w.nested) {
                        w.present[static_cast<std::size_t>(s)] = 1;
                    }
                    present = w.present.data();
                }
                for (int s = 0; s < spp; ++s) {
                    if (!present || !present[s]) {
                        w.reuseSpare(w.samples[first + static_cast<std::size_t>(s)]);
                    }
                }
                addPixelToBatch(rx0 + px, ry0 + tracedRows, mPattern, nullptr, spp, &w.samples[first],
                                &w.offsets[2 * first], static_cast<int>(first - rowFirst), w,
                                mAdaptive ? nullptr : &b, present);
            }
            traceBatch(&w.samples[rowFirst], w);
            std::uint64_t nodes = 0;
            for (int px = 0; px < rw; ++px) {
                const std::size_t pixel = static_cast<std::size_t>(tracedRows) * rw + px;
                const int used = mAdaptive ? w.counts[pixel] : spp;
                for (int s = 0; s < used; ++s) {
                    nodes += w.samples[pixel * spp + s].size();
                }
            }
            const std::size_t r = static_cast<std::size_t>(tracedRows);
            w.rowNodes[r + 1] = w.rowNodes[r] + nodes;
        }
    };
    if (!writer) {
        traceRowsBefore(rh);
        return;
    }
    const int bw = b.x1 - b.x0;
    w.compressed.resize(static_cast<std::size_t>(bw) * static_cast<std::size_t>(b.y1 - b.y0), VisibilityFunction(1));
    // Rows of the bucket are filtered together while their samples' nodes stay under
    // MAX_FILTER_NODES: the band's events and exact pixel functions (about 64 bytes per
    // sample node with the default filter) then stay in the core's cache until they are
    // compressed, and a bucket of very deep pixels never holds all its events at once.
    // Measured on the example and its hair: 5-8% less CPU than whole buckets (1 << 19);
    // 1 << 12 repeats too much of the margin rows. Rows are traced just before the first
    // band that reaches them, so their samples are still in the cache when filtered.
    constexpr std::uint64_t MAX_FILTER_NODES = 1u << 14;
    auto nodesOf = [&](int j0, int j1) { // nodes of the region rows pixels [j0, j1) reach
        traceRowsBefore(j1 + mMargin - ry0);
        return w.rowNodes[static_cast<std::size_t>(j1 + mMargin - ry0)] -
               w.rowNodes[static_cast<std::size_t>(j0 - mMargin - ry0)];
    };
    for (int band0 = b.y0; band0 < b.y1;) {
        int band1 = band0 + 1;
        traceRowsBefore(band1 + mMargin - ry0);
        while (band1 < b.y1 && nodesOf(band0, band1 + 1) <= MAX_FILTER_NODES) {
            ++band1;
        }
        // The band's rows and their margins, and nothing else, are the filter's region.
        const int bandRow0 = band0 - mMargin - ry0;
        const std::size_t firstSample = static_cast<std::size_t>(bandRow0) * rw * spp;
        const SampleRegion region{rx0,
                                  band0 - mMargin,
                                  rw,
                                  band1 - band0 + 2 * mMargin,
                                  spp,
                                  w.samples.data() + firstSample,
                                  w.offsets.data() + 2 * firstSample,
                                  mAdaptive ? w.counts.data() + static_cast<std::size_t>(bandRow0) * rw : nullptr};
        w.filter.filter(region, mSettings.filter, b.x0, band0, b.x1, band1);
        for (int j = band0; j < band1; ++j) {
            for (int i = b.x0; i < b.x1; ++i) {
                const PixelNodes visibility = w.filter.pixel(i, j);
                VisibilityFunction& compressed =
                    w.compressed[static_cast<std::size_t>(j - b.y0) * static_cast<std::size_t>(bw) +
                                 static_cast<std::size_t>(i - b.x0)];
                w.maxError = std::max(w.maxError, compress(visibility, mCompression, compressed));
                w.nodesBefore += visibility.count;
                w.nodesAfter += compressed.size();
                ++w.pixels;
            }
        }
        // Rows above the next band's margin are done: their memory goes to the rows below.
        const int doneRows = std::min(band1 - mMargin - ry0, tracedRows);
        for (; releasedRows < doneRows; ++releasedRows) {
            const std::size_t rowFirst = static_cast<std::size_t>(releasedRows) * rw * spp;
            for (std::size_t i = rowFirst; i < rowFirst + static_cast<std::size_t>(rw) * spp; ++i) {
                if (w.samples[i].capacity() > 0) {
                    w.spare.push_back(std::move(w.samples[i]));
                    w.samples[i] = TransmittanceFunction(1);
                }
            }
        }
        band0 = band1;
    }
    // Tile by tile, so that whole tiles are encoded straight from the functions.
    const int tile = mSettings.tileSize;
    for (int ty = b.y0; ty < b.y1; ty = (ty / tile + 1) * tile) {
        const int ty1 = std::min(b.y1, (ty / tile + 1) * tile);
        for (int tx = b.x0; tx < b.x1; tx = (tx / tile + 1) * tile) {
            const int tx1 = std::min(b.x1, (tx / tile + 1) * tile);
            if (tx == b.x0 && ty == b.y0 && tx1 == b.x1 && ty1 == b.y1) {
                writer->writeBucket(b.x0, b.y0, bw, b.y1 - b.y0, w.compressed);
                continue;
            }
            w.tileFunctions.resize(static_cast<std::size_t>(tx1 - tx) * static_cast<std::size_t>(ty1 - ty),
                                   VisibilityFunction(1));
            auto swapTile = [&]() { // the tile's functions in and out of the bucket's, not copied
                for (int j = ty; j < ty1; ++j) {
                    for (int i = tx; i < tx1; ++i) {
                        std::swap(w.tileFunctions[static_cast<std::size_t>(j - ty) * (tx1 - tx) + (i - tx)],
                                  w.compressed[static_cast<std::size_t>(j - b.y0) * bw + (i - b.x0)]);
                    }
                }
            };
            swapTile();
            writer->writeBucket(tx, ty, tx1 - tx, ty1 - ty, w.tileFunctions);
            swapTile();
        }
    }
}

// Whether a sample at (u, v) in pixel (px, py) reaches a pixel of @a bucket with a
// positive weight, by the bucket filter's own arithmetic (so a sample it weighs is never
// skipped).
bool Baker::reachesBucket(int px, int py, double u, double v, const Bucket& bucket) const
{
    const PixelFilter& f = mSettings.filter;
    return BucketFilter::reachAlongAxis(f, mMargin, px, u, bucket.x0, bucket.x1, nullptr, nullptr) > 0 &&
           BucketFilter::reachAlongAxis(f, mMargin, py, v, bucket.y0, bucket.y1, nullptr, nullptr) > 0;
}

// Picks which samples of pixel (px, py) to trace into a row's batch: their (u, v) go to
// @a offsets (the pixel's, pattern-sized), and each traced sample's raster position, time
// and slot (counted from the batch's first slot @a slot0) to w.batch. For a pixel of a
// bucket's margin (outside @a bucket, when given), only the samples that reach the bucket's
// pixels are traced; the others are left empty, for no pixel weighs them. Under the Gaussian of
// width 2 that is half of a margin pixel's samples (the half nearer the bucket) and a
// quarter of a corner's: 3% of a 64-pixel bucket's rays.
//
// Slot k holds the pattern's sample which[k] (k itself without @a which), for k below
// @a count; slots @a present marks already hold their sample (adaptive sampling's coarse
// samples, kept in a refined pixel) and are left alone.
void Baker::addPixelToBatch(int px, int py, const SamplePattern& pattern, const int* which, int count,
                            TransmittanceFunction* out, double* offsets, int slot0, Worker& w, const Bucket* bucket,
                            const std::uint8_t* present) const
{
    const bool margin = bucket && (px < bucket->x0 || px >= bucket->x1 || py < bucket->y0 || py >= bucket->y1);
    for (int k = 0; k < count; ++k) {
        if (present && present[k]) {
            continue;
        }
        const int s = which ? which[k] : k;
        double& u = offsets[2 * k];
        double& v = offsets[2 * k + 1];
        pattern.offset(px, py, s, u, v);
        if (!margin || reachesBucket(px, py, u, v, *bucket)) {
            const float shutterTime = mMoving ? static_cast<float>(pattern.time(px, py, s)) : 0.0f;
            w.batch.push_back({px + u, py + v, shutterTime, slot0 + k});
        } else {
            out[k].reset(1);
        }
    }
}

// Of every stride-th margin pixel of @a bucket (1: all): the samples that reach the
// bucket's pixels (so are traced), and how many samples those pixels have.
std::pair<std::uint64_t, std::uint64_t> Baker::marginSamples(const Bucket& bucket, int stride) const
{
    std::uint64_t traced = 0, seen = 0;
    const int spp = mPattern.samplesPerPixel();
    int k = 0;
    for (int py = bucket.y0 - mMargin; py < bucket.y1 + mMargin; ++py) {
        for (int px = bucket.x0 - mMargin; px < bucket.x1 + mMargin; ++px) {
            if (px >= bucket.x0 && px < bucket.x1 && py >= bucket.y0 && py < bucket.y1) {
                px = bucket.x1 - 1; // skip the bucket's own pixels
                continue;
            }
            if (k++ % stride != 0) {
                continue;
            }
            for (int s = 0; s < spp; ++s) {
                double u = 0.0, v = 0.0;
                mPattern.offset(px, py, s, u, v);
                traced += mAdaptive || reachesBucket(px, py, u, v, bucket) ? 1 : 0;
            }
            seen += static_cast<std::uint64_t>(spp);
        }
    }
    return {traced, seen};
}

} // namespace detail
} // namespace dsm
