#pragma once
/// @file BucketFilter.h
/// @brief Every pixel's visibility in a bucket from the bucket's traced samples, in one sweep
/// over all their nodes in depth order.

#include "core/PixelFilter.h"
#include "core/TransmittanceFunction.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

namespace dsm {

/// @brief The traced samples of a rectangle of pixels [x0, x0 + width) x [y0, y0 + height),
/// samplesPerPixel per pixel. Sample s of pixel (px, py) is at index
/// ((py - y0) * width + (px - x0)) * samplesPerPixel + s of both arrays.
struct SampleRegion
{
    int x0 = 0, y0 = 0, width = 0, height = 0;
    int samplesPerPixel = 1;
    /// Each sample's transmittance.
    const TransmittanceFunction* functions = nullptr;
    /// Each sample's position (u, v) in [0, 1)^2 inside its pixel: two doubles per sample.
    const double* offsets = nullptr;
    /// Adaptive sampling: per region pixel (row-major), how many of its samplesPerPixel slots
    /// hold samples (the first ones; the others are ignored). A sample of a pixel with n of
    /// them stands for 1/n of its pixel, so its filter weight is scaled by samplesPerPixel / n.
    /// Null: every slot of every pixel, unscaled.
    const std::uint16_t* counts = nullptr;
};

/// @brief The filtered visibility of every pixel of a bucket: pixel (i, j) gets the weighted
/// average of the samples its filter reaches, weight float(filter.weight(dx, dy)) for the
/// offset (dx, dy) from the sample to the pixel's centre where |dx|, |dy| <= radius and the
/// weight is > 0, bit for bit what mergeVisibility gives for that footprint in sample order.
///
/// Merging each pixel's footprint on its own repays every sample's preprocessing and every
/// comparison once per pixel the sample reaches (about 4 with the default Gaussian width 2, 9
/// samples in 16 out of a 3 x 3 block of pixels). Here instead:
/// 1. each sample's distinct node depths become events (its step there and its change of
///    slope), computed once;
/// 2. all the region's events are sorted by depth at once (a stable radix sort, so events at
///    one depth stay in sample order, the order the pixel merge sums them in);
/// 3. one sweep applies each event, with its weight, to each pixel it reaches; a pixel emits
///    its nodes for a depth when its next event is deeper.
/// The cost is one sort of the region's events plus O(1) per (event, pixel) pair: a wider
/// filter costs what it adds, the pairs. Nothing is allocated once the buffers are warm.
///
/// One per thread, reused bucket after bucket; never shared.
class BucketFilter
{
public:
    /// @brief Filters the pixels [x0, x1) x [y0, y1) from @a region, which must hold every
    /// sample their filter reaches (a margin of ceil(radius - 0.5) pixels on every side).
    /// A pixel no sample reaches with a positive weight (possible only for a filter about
    /// one pixel wide whose samples all lie at its edge) averages its own samples equally.
    /// @throw ValueError if the region does not cover the pixels and their margin
    void filter(const SampleRegion& region, const PixelFilter& filter, int x0, int y0, int x1, int y1);

    /// Pixel (i, j)'s visibility, for i in [x0, x1), j in [y0, y1) of the last filter() call;
    /// valid until the next call. (The pixels' nodes share one buffer, written in place by
    /// the sweep: no vector grows node by node.)
    PixelNodes pixel(int i, int j) const
    {
        const std::size_t t = static_cast<std::size_t>(j - mY0) * static_cast<std::size_t>(mX1 - mX0) +
                              static_cast<std::size_t>(i - mX0);
        return {mNodeDepths.get() + mNodeStart[t], mNodeValues.get() + mNodeStart[t] * mValueStride, mNodeCount[t],
                mChannels[t]};
    }

    /// The filter margin, in pixels, that a region must have around the pixels it filters.
    static int margin(const PixelFilter& filter);

    /// @brief Along one axis: the pixels of [lo, hi) whose centre a sample at @a offset in
    /// pixel @a p reaches within the radius at a positive weight1d, in order, into @a cells
    /// and their weight1d into @a weights (each null, or room for 2 margin + 1); returns how
    /// many. @a margin is margin(filter). A sample's pixels are those of both axes: the bake
    /// skips tracing a margin sample that reaches none of its bucket's, by this arithmetic.
    static int reachAlongAxis(const PixelFilter& filter, int margin, int p, double offset, int lo, int hi,
                              int* cells, double* weights)
    {
        const double radius = filter.radius();
        int n = 0;
        // Offsets from the sample to the centre: the box filter's half-open (-r, r] then
        // keeps a sample at offset 0, which pixel [i, i + 1) owns.
        for (int t = std::max(lo, p - margin); t <= std::min(hi - 1, p + margin); ++t) {
            const double d = (t + 0.5) - (p + offset);
            if (!(std::abs(d) > radius)) {
                const double weight = filter.weight1d(d);
                if (weight > 0.0) {
                    if (cells) {
                        cells[n] = t;
                    }
                    if (weights) {
                        weights[n] = weight;
                    }
                    ++n;
                }
            }
        }
        return n;
    }

    /// The events (distinct node depths) of the samples that last filter() call swept.
    std::uint64_t events() const { return mEventCount; }

private:
    // A sample reaching a pixel: the pixel's index in the filtered rectangle, its float weight
    // (as the pixel merge gets it) and the weight normalised by the pixel's total.
    struct Reach
    {
        double weight;
        float rawWeight;
        std::uint32_t pixel;
    };
    // A sample's node depth: its step there and its change of slope after it, per channel.
    template <int C> struct Event
    {
        double jump[C];
        double slopeChange[C];
        float depth;
        std::uint32_t reachBegin; // the sample's reaches: [reachBegin, reachBegin + reachCount)
        std::uint32_t reachCount;
        std::int8_t slopedChange; // +1: the sample starts a slope here, -1: ends one
        bool stepped;
    };
    // A pixel's running sum, as the pixel merge keeps it, and the depth it is at.
    template <int C> struct PixelState
    {
        double value[C], slope[C], jump[C];
        double depth;
        float before[C], last[C];
        std::uint32_t depthKey;
        std::int32_t slopedSamples;
        int channels;
        bool open, stepped, started;
    };
    template <int C> void sweep(const SampleRegion& region);
    void reserveNodes(std::size_t nodes, int valueStride);
    void findReaches(const SampleRegion& region, const PixelFilter& filter, bool withFallback);

    int mX0 = 0, mY0 = 0, mX1 = 0, mY1 = 0;
    std::uint64_t mEventCount = 0;
    // The pixels' nodes: pixel t's at [mNodeStart[t], + mNodeCount[t]) of mNodeDepths, its
    // values from mNodeStart[t] * mValueStride of mNodeValues (channels per node). Room for
    // two nodes per (event, pixel) pair, the most a pixel's depth adds; grown, never cleared.
    std::unique_ptr<float[]> mNodeDepths, mNodeValues;
    std::size_t mNodeCapacity = 0, mValueCapacity = 0;
    int mValueStride = 1;
    std::vector<std::size_t> mNodeStart; // per pixel; filled with its pair count first
    std::vector<std::uint32_t> mNodeCount;
    std::vector<Reach> mReaches;            // sample-major
    std::vector<std::uint32_t> mReachStart; // per region sample, into mReaches; one past the end last
    std::vector<double> mWeightX, mWeightY; // scratch: a sample's weight1d per column, row
    std::vector<int> mReachX, mReachY;      // scratch: which columns and rows those are
    std::vector<double> mTotals;            // per pixel: the sum of its float weights
    std::vector<std::uint8_t> mHasFootprint, mFallback;
    std::vector<double> mStartValues; // per pixel, 3 channels: V before any node
    std::vector<int> mChannels;       // per pixel
    std::vector<std::uint64_t> mKeys, mKeysScratch;
    std::vector<Event<1>> mEvents1;
    std::vector<Event<3>> mEvents3;
    std::vector<PixelState<1>> mStates1;
    std::vector<PixelState<3>> mStates3;
};

} // namespace dsm
