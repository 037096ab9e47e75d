// Adaptive sampling: every pixel is first traced with the coarse pattern, and refined to the
// full one where the coarse samples near it disagree (docs/ACCURACY.md, "Adaptive samples").

#include "bake/detail/Baker.h"

#include <algorithm>

namespace dsm {
namespace detail {

namespace {

// Channel c of f at depth z, from the left (before a step at z: left = true) or the right,
// for depths that only grow from call to call: `next` counts the nodes passed (depth < z for
// the left limit, <= z for the right), so a whole sweep costs one pass over the nodes.
inline float valueAt(const TransmittanceFunction& f, double z, int c, bool left, std::size_t& next)
{
    const std::size_t n = f.size();
    const float* depths = f.depths().data();
    while (next < n && (left ? double(depths[next]) < z : double(depths[next]) <= z)) {
        ++next;
    }
    const int cc = f.channels() == 1 ? 0 : c;
    if (next == 0) {
        return f.value(0, cc); // constant before the first node
    }
    if (next == n) {
        return f.value(n - 1, cc); // and after the last
    }
    const double z0 = depths[next - 1], z1 = depths[next];
    const double v0 = f.value(next - 1, cc), v1 = f.value(next, cc);
    return static_cast<float>(z1 > z0 ? v0 + (v1 - v0) * (z - z0) / (z1 - z0) : v1);
}

// Sorts @a values, made of sorted runs ending at @a runEnds, by merging the runs pairwise
// (@a scratch is a buffer of the same size, reused).
void mergeSortedRuns(std::vector<float>& values, std::vector<std::size_t>& runEnds, std::vector<float>& scratch)
{
    scratch.resize(values.size());
    while (runEnds.size() > 1) {
        std::size_t begin = 0, kept = 0;
        for (std::size_t r = 0; r < runEnds.size(); r += 2) {
            const std::size_t middle = runEnds[r], end = r + 1 < runEnds.size() ? runEnds[r + 1] : middle;
            std::merge(values.begin() + std::ptrdiff_t(begin), values.begin() + std::ptrdiff_t(middle),
                       values.begin() + std::ptrdiff_t(middle), values.begin() + std::ptrdiff_t(end),
                       scratch.begin() + std::ptrdiff_t(begin));
            runEnds[kept++] = end;
            begin = end;
        }
        runEnds.resize(kept);
        values.swap(scratch);
    }
}

// Whether n sample functions disagree by more than threshold beyond a shift in depth: the
// largest
//   max_k T_k(z-) - min_l T_l(z - delta(z)),   delta(z) = shift + shiftSlope z,
// over depths z and channels. Differences that moving a sample's nodes by up to delta
// explains (a surface slanted to the light, hit at slightly different depths across the
// pixel; smoke's fall along depth) give 0; coverage that some samples have and others lack
// (a strand's edge, a silhouette) gives what it blocks. Checked at every node depth d and
// at the z where z - delta(z) = d; stops at the first depth beyond the threshold.
bool disagree(const TransmittanceFunction* const* f, int n, double shift, double shiftSlope, double threshold,
              Worker& w)
{
    // Beyond every node (and every node shifted) each function is its last value: if those
    // already disagree, nothing needs sorting (smoke, and most edges, end here).
    for (int c = 0; c < MAX_CHANNELS; ++c) {
        double hi = 0.0, lo = 1.0;
        for (int k = 0; k < n; ++k) {
            const TransmittanceFunction& fk = *f[k];
            const double v = fk.empty() ? 1.0 : fk.value(fk.size() - 1, fk.channels() == 1 ? 0 : c);
            hi = std::max(hi, v);
            lo = std::min(lo, v);
        }
        if (hi - lo > threshold) {
            return true;
        }
    }
    // Each function's depths, and the same shifted (a monotonic map), are sorted runs: merged
    // rather than sorted (through smoke a sort of 9 long functions' depths was a fifth of
    // the bake).
    w.depths.clear();
    w.runEnds.clear();
    int channels = 1;
    for (int k = 0; k < n; ++k) {
        if (f[k]->empty()) {
            continue;
        }
        channels = std::max(channels, f[k]->channels());
        for (const float d : f[k]->depths()) {
            w.depths.push_back(d);
        }
        w.runEnds.push_back(w.depths.size());
        for (const float d : f[k]->depths()) {
            w.depths.push_back(static_cast<float>((double(d) + shift) / (1.0 - shiftSlope)));
        }
        w.runEnds.push_back(w.depths.size());
    }
    if (w.depths.empty()) {
        return false; // all empty: 1 everywhere
    }
    mergeSortedRuns(w.depths, w.runEnds, w.mergedDepths);
    w.depths.erase(std::unique(w.depths.begin(), w.depths.end()), w.depths.end());
    for (int c = 0; c < channels; ++c) {
        w.nextLeft.assign(static_cast<std::size_t>(n), 0);
        w.nextRight.assign(static_cast<std::size_t>(n), 0);
        for (const float zf : w.depths) {
            const double z = zf, shifted = z - (shift + shiftSlope * z);
            double hi = 0.0, lo = 1.0;
            for (int k = 0; k < n; ++k) {
                const TransmittanceFunction& fk = *f[k];
                if (fk.empty()) { // 1 everywhere
                    hi = 1.0;
                    continue;
                }
                hi = std::max(hi, double(valueAt(fk, z, c, true, w.nextLeft[std::size_t(k)])));
                lo = std::min(lo, double(valueAt(fk, shifted, c, false, w.nextRight[std::size_t(k)])));
            }
            if (hi - lo > threshold) {
                return true;
            }
        }
    }
    return false;
}

} // namespace

// Adaptive sampling's first pass: every pixel of the region [rx0, rx0 + rw) x [ry0, ry0 +
// rh) and of a ring one pixel wide around it is traced with the coarse pattern. A region
// pixel is refined (w.counts: all its slots) when coarse samples disagree near it: with
// m x m >= 2 x 2, its own or those of one of its 8 neighbours (the neighbours catch a
// strand that slips between one pixel's samples); with 1 x 1, its sample and its 8
// neighbours' together. The coarse samples of a pixel not refined stay in its slots.
void Baker::chooseRefinedPixels(const Bucket& b, int rx0, int ry0, int rw, int rh, Worker& w) const
{
    const int spp = mPattern.samplesPerPixel(), coarse = mCoarse.samplesPerPixel();
    // Nested: the coarse samples are some of the full pattern's (SamplePattern::nestedSample).
    const SamplePattern& coarsePattern = mNested ? mPattern : mCoarse;
    const int cw = rw + 2, ch = rh + 2;
    const std::size_t ringPixels = static_cast<std::size_t>(cw) * ch;
    w.coarse.resize(ringPixels * coarse, TransmittanceFunction(1));
    w.coarseOffsets.resize(2 * ringPixels * coarse);
    w.disagree.assign(ringPixels, 0);
    for (int cy = 0; cy < ch; ++cy) {
        const std::size_t rowFirst = static_cast<std::size_t>(cy) * cw * coarse;
        for (int cx = 0; cx < cw; ++cx) {
            const std::size_t slot = rowFirst + static_cast<std::size_t>(cx) * coarse;
            if (mNested) {
                nestedSamples(rx0 - 1 + cx, ry0 - 1 + cy, w);
            }
            for (int k = 0; k < coarse; ++k) {
                w.reuseSpare(w.coarse[slot + static_cast<std::size_t>(k)]);
            }
            addPixelToBatch(rx0 - 1 + cx, ry0 - 1 + cy, coarsePattern, mNested ? w.nested.data() : nullptr, coarse,
                            &w.coarse[slot], &w.coarseOffsets[2 * slot], static_cast<int>(slot - rowFirst), w);
        }
        traceBatch(&w.coarse[rowFirst], w);
        for (int cx = 0; cx < cw; ++cx) {
            const std::size_t slot = rowFirst + static_cast<std::size_t>(cx) * coarse;
            if (coarse > 1) {
                w.compared.clear();
                for (int k = 0; k < coarse; ++k) {
                    w.compared.push_back(&w.coarse[slot + k]);
                }
                w.disagree[static_cast<std::size_t>(cy) * cw + cx] =
                    disagree(w.compared.data(), coarse, mShift, mShiftSlope, mRefineThreshold, w);
            }
        }
    }
    w.counts.assign(static_cast<std::size_t>(rw) * rh, static_cast<std::uint16_t>(coarse));
    for (int y = 0; y < rh; ++y) {
        for (int x = 0; x < rw; ++x) {
            bool refine = false; // the 3 x 3 block around (x, y): (x .. x + 2, y .. y + 2) in the ring grid
            if (coarse > 1) {
                for (int dy = 0; dy < 3 && !refine; ++dy) {
                    for (int dx = 0; dx < 3 && !refine; ++dx) {
                        refine = w.disagree[static_cast<std::size_t>(y + dy) * cw + (x + dx)] != 0;
                    }
                }
            } else {
                w.compared.clear();
                for (int dy = 0; dy < 3; ++dy) {
                    for (int dx = 0; dx < 3; ++dx) {
                        w.compared.push_back(&w.coarse[static_cast<std::size_t>(y + dy) * cw + (x + dx)]);
                    }
                }
                refine = disagree(w.compared.data(), 9, mShift, mShiftSlope, mRefineThreshold, w);
            }
            const std::size_t pixel = static_cast<std::size_t>(y) * rw + x;
            if (refine) {
                w.counts[pixel] = static_cast<std::uint16_t>(spp);
                const int px = rx0 + x, py = ry0 + y;
                if (px >= b.x0 && px < b.x1 && py >= b.y0 && py < b.y1) {
                    ++w.refined;
                }
            }
        }
    }
    // The coarse samples of pixels not refined become theirs, in their first slots; with
    // nested patterns, those of refined pixels go to their slots of the full pattern
    // (trading memory, not copying).
    for (int y = 0; y < rh; ++y) {
        for (int x = 0; x < rw; ++x) {
            const std::size_t pixel = static_cast<std::size_t>(y) * rw + x;
            const bool refined = w.counts[pixel] == spp;
            if (refined && !mNested) {
                continue;
            }
            if (refined) {
                nestedSamples(rx0 + x, ry0 + y, w);
            }
            const std::size_t from = (static_cast<std::size_t>(y + 1) * cw + (x + 1)) * coarse;
            for (int k = 0; k < coarse; ++k) {
                const std::size_t to = pixel * spp + static_cast<std::size_t>(refined ? w.nested[std::size_t(k)] : k);
                std::swap(w.samples[to], w.coarse[from + static_cast<std::size_t>(k)]);
                w.offsets[2 * to] = w.coarseOffsets[2 * (from + static_cast<std::size_t>(k))];
                w.offsets[2 * to + 1] = w.coarseOffsets[2 * (from + static_cast<std::size_t>(k)) + 1];
            }
        }
    }
}

// Adaptive sampling with nested patterns: the samples of the n x n pattern pixel (px,
// py) starts from, one per coarse stratum, into w.nested.
void Baker::nestedSamples(int px, int py, Worker& w) const
{
    const int m = mCoarse.samplesPerSide(), coarse = mCoarse.samplesPerPixel();
    w.nested.resize(static_cast<std::size_t>(coarse));
    for (int c = 0; c < coarse; ++c) {
        w.nested[static_cast<std::size_t>(c)] = mPattern.nestedSample(px, py, m, c);
    }
}

} // namespace detail
} // namespace dsm
