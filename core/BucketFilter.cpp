#include "core/BucketFilter.h"

#include "core/DepthKey.h"
#include "core/Error.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace dsm {

namespace {

// Sorts keys (depth key << 32 | event index) by their depth key, stably: a least-significant
// digit radix sort over the four bytes of the depth key, skipping bytes every key shares
// (depths in a narrow range share their sign and exponent bytes).
void sortByDepth(std::vector<std::uint64_t>& keys, std::vector<std::uint64_t>& scratch)
{
    const std::size_t n = keys.size();
    if (n < 2) {
        return;
    }
    std::size_t counts[4][256] = {};
    for (const std::uint64_t key : keys) {
        for (int d = 0; d < 4; ++d) {
            ++counts[d][(key >> (32 + 8 * d)) & 0xffu];
        }
    }
    scratch.resize(n);
    for (int d = 0; d < 4; ++d) {
        const int shift = 32 + 8 * d;
        if (counts[d][(keys[0] >> shift) & 0xffu] == n) {
            continue; // every key has this byte
        }
        std::size_t start[256];
        std::size_t sum = 0;
        for (int b = 0; b < 256; ++b) {
            start[b] = sum;
            sum += counts[d][b];
        }
        for (const std::uint64_t key : keys) {
            scratch[start[(key >> shift) & 0xffu]++] = key;
        }
        keys.swap(scratch);
    }
}

} // namespace

void BucketFilter::reserveNodes(std::size_t nodes, int valueStride)
{
    // Grown by half again so that bands of slowly growing depth do not reallocate each time;
    // the contents need no initialising (every node is written before it is read).
    if (nodes > mNodeCapacity) {
        mNodeCapacity = nodes + nodes / 2;
        mNodeDepths.reset(new float[mNodeCapacity]);
    }
    const std::size_t values = nodes * static_cast<std::size_t>(valueStride);
    if (values > mValueCapacity) {
        mValueCapacity = values + values / 2;
        mNodeValues.reset(new float[mValueCapacity]);
    }
    mValueStride = valueStride;
}

int BucketFilter::margin(const PixelFilter& filter)
{
    return std::max(0, static_cast<int>(std::ceil(filter.radius() - 0.5)));
}

// Which pixels each sample reaches and with what weight, in sample order (so every pixel
// sees its samples in the order the pixel merge sums them). A fallback pixel takes its own
// samples at weight 1 instead.
void BucketFilter::findReaches(const SampleRegion& region, const PixelFilter& filter, bool withFallback)
{
    const int m = margin(filter);
    const int spp = region.samplesPerPixel;
    const int w = mX1 - mX0;
    const std::size_t pixelCount = static_cast<std::size_t>(w) * static_cast<std::size_t>(mY1 - mY0);
    mReaches.clear();
    mReachStart.clear();
    mTotals.assign(pixelCount, 0.0);
    mHasFootprint.assign(pixelCount, 0);
    // The columns (cx) and rows (cy) a sample reaches, with their weight1d (wx, wy)
    mWeightX.resize(static_cast<std::size_t>(2 * m + 1));
    mWeightY.resize(static_cast<std::size_t>(2 * m + 1));
    mReachX.resize(static_cast<std::size_t>(2 * m + 1));
    mReachY.resize(static_cast<std::size_t>(2 * m + 1));
    double* wx = mWeightX.data();
    double* wy = mWeightY.data();
    int* cx = mReachX.data();
    int* cy = mReachY.data();
    for (int ry = 0; ry < region.height; ++ry) {
        const int py = region.y0 + ry;
        const int ty0 = std::max(mY0, py - m), ty1 = std::min(mY1 - 1, py + m);
        for (int rx = 0; rx < region.width; ++rx) {
            const int px = region.x0 + rx;
            const int tx0 = std::max(mX0, px - m), tx1 = std::min(mX1 - 1, px + m);
            const std::size_t pixel = static_cast<std::size_t>(ry) * region.width + rx;
            const std::size_t base = pixel * spp;
            // Adaptive sampling: the pixel's first `used` slots hold its samples, each standing
            // for 1 / used of its area (the filter integrates over area).
            const int used = region.counts ? std::clamp<int>(region.counts[pixel], 1, spp) : spp;
            const double area = region.counts ? double(spp) / double(used) : 1.0;
            const bool ownFallback = withFallback && px >= mX0 && px < mX1 && py >= mY0 && py < mY1 &&
                                     mFallback[static_cast<std::size_t>(py - mY0) * w + (px - mX0)];
            for (int s = 0; s < spp; ++s) {
                mReachStart.push_back(static_cast<std::uint32_t>(mReaches.size()));
                if (tx0 > tx1 || ty0 > ty1 || s >= used) {
                    continue;
                }
                // Only the columns and rows within the radius at a positive weight (2 of 3
                // each under the Gaussian of width 2), in order.
                const int nx = reachAlongAxis(filter, m, px, region.offsets[2 * (base + s)], mX0, mX1, cx, wx);
                const int ny = reachAlongAxis(filter, m, py, region.offsets[2 * (base + s) + 1], mY0, mY1, cy, wy);
                for (int iy = 0; iy < ny; ++iy) {
                    for (int ix = 0; ix < nx; ++ix) {
                        const std::size_t t = static_cast<std::size_t>(cy[iy] - mY0) * w + (cx[ix] - mX0);
                        if (withFallback && mFallback[t]) {
                            continue;
                        }
                        const double weight = wx[ix] * wy[iy] * area; // PixelFilter::weight
                        if (!(weight > 0.0)) {
                            continue;
                        }
                        mHasFootprint[t] = 1;
                        const float raw = static_cast<float>(weight);
                        mTotals[t] += raw;
                        if (raw != 0.0f) { // the pixel merge skips weights that round to 0
                            mReaches.push_back(Reach{0.0, raw, static_cast<std::uint32_t>(t)});
                        }
                    }
                }
                if (ownFallback) {
                    const std::size_t t = static_cast<std::size_t>(py - mY0) * w + (px - mX0);
                    mHasFootprint[t] = 1;
                    mTotals[t] += 1.0;
                    mReaches.push_back(Reach{0.0, 1.0f, static_cast<std::uint32_t>(t)});
                }
            }
        }
    }
    mReachStart.push_back(static_cast<std::uint32_t>(mReaches.size()));
}

void BucketFilter::filter(const SampleRegion& region, const PixelFilter& filter, int x0, int y0, int x1, int y1)
{
    const int m = margin(filter);
    if (x0 >= x1 || y0 >= y1 || x0 - m < region.x0 || y0 - m < region.y0 || x1 + m > region.x0 + region.width ||
        y1 + m > region.y0 + region.height || region.samplesPerPixel < 1) {
        DSM_THROW(ValueError, "bucket filter of pixels [" << x0 << ", " << x1 << ") x [" << y0 << ", " << y1
                                                          << ") with a margin of " << m
                                                          << " is not covered by the traced region at (" << region.x0
                                                          << ", " << region.y0 << ") of " << region.width << " x "
                                                          << region.height << " pixels");
    }
    mX0 = x0;
    mY0 = y0;
    mX1 = x1;
    mY1 = y1;
    const std::size_t pixelCount = static_cast<std::size_t>(x1 - x0) * static_cast<std::size_t>(y1 - y0);
    const std::size_t sampleCount = static_cast<std::size_t>(region.width) * region.height * region.samplesPerPixel;
    if (sampleCount >= std::numeric_limits<std::uint32_t>::max() / 16) {
        DSM_THROW(ValueError, "bucket filter region of " << sampleCount << " samples is too large");
    }

    // 1. Who reaches whom, with the weights the pixel merge would get; pixels no sample
    // reaches with a positive weight fall back to their own samples.
    mFallback.assign(pixelCount, 0);
    findReaches(region, filter, false);
    bool fallback = false;
    for (std::size_t t = 0; t < pixelCount; ++t) {
        if (!mHasFootprint[t] || !(mTotals[t] > 0.0)) {
            mFallback[t] = 1;
            fallback = true;
        }
    }
    if (fallback) {
        findReaches(region, filter, true);
    }

    // 2. Normalised weights, and every pixel's channel count (from the functions' headers
    // alone: their nodes are first read when they become events).
    mChannels.assign(pixelCount, 1);
    int regionChannels = 1;
    for (std::size_t g = 0; g < sampleCount; ++g) {
        const TransmittanceFunction& f = region.functions[g];
        const int fc = f.empty() ? 1 : f.channels();
        regionChannels = std::max(regionChannels, mReachStart[g] < mReachStart[g + 1] ? fc : 1);
        for (std::uint32_t r = mReachStart[g]; r < mReachStart[g + 1]; ++r) {
            Reach& reach = mReaches[r];
            reach.weight = reach.rawWeight / mTotals[reach.pixel];
            mChannels[reach.pixel] = std::max(mChannels[reach.pixel], fc);
        }
    }

    // 3. and 4. Events, sorted, swept: grey maps never pay for three channels.
    if (regionChannels == 1) {
        sweep<1>(region);
    } else {
        sweep<3>(region);
    }
}

template <int C> void BucketFilter::sweep(const SampleRegion& region)
{
    auto& events = [this]() -> std::vector<Event<C>>& {
        if constexpr (C == 1) {
            return mEvents1;
        } else {
            return mEvents3;
        }
    }();
    auto& states = [this]() -> std::vector<PixelState<C>>& {
        if constexpr (C == 1) {
            return mStates1;
        } else {
            return mStates3;
        }
    }();

    // 3. One event per distinct node depth of every sample that reaches a pixel: its step
    // (after minus before) and its change of slope, as the pixel merge computes them; and
    // each pixel's value before any node, summed in sample order as the pixel merge does.
    events.clear();
    mKeys.clear();
    const std::size_t pixelCount = mChannels.size();
    mStartValues.assign(3 * pixelCount, 0.0);
    mNodeStart.assign(pixelCount, 0); // each pixel's (event, pixel) pairs, for now
    const std::size_t sampleCount = mReachStart.size() - 1;
    for (std::size_t g = 0; g < sampleCount; ++g) {
        const TransmittanceFunction& f = region.functions[g];
        if (g + 2 < sampleCount && !region.functions[g + 2].empty()) {
            // Each sample's nodes are a heap block of their own: fetch them ahead.
            __builtin_prefetch(region.functions[g + 2].depths().data());
            __builtin_prefetch(region.functions[g + 2].valueData().data());
        }
        for (std::uint32_t r = mReachStart[g]; r < mReachStart[g + 1]; ++r) {
            const Reach& reach = mReaches[r];
            double* value = &mStartValues[3 * std::size_t(reach.pixel)];
            for (int c = 0; c < 3; ++c) { // an empty function is 1 everywhere
                value[c] += f.empty() ? reach.weight : reach.weight * f.value(0, f.channels() == 1 ? 0 : c);
            }
        }
        if (f.empty() || mReachStart[g] == mReachStart[g + 1]) {
            continue;
        }
        const int fc = f.channels();
        const float* z = f.depths().data();
        const std::size_t n = f.size();
        const std::size_t eventsBefore = events.size();
        double slope[C] = {};
        bool sloped = false;
        for (std::size_t first = 0; first < n;) {
            std::size_t last = first;
            while (last + 1 < n && z[last + 1] == z[first]) {
                ++last;
            }
            const bool hasNext = last + 1 < n;
            const double dz = hasNext ? static_cast<double>(z[last + 1]) - z[first] : 0.0; // > 0
            // Built in place: a copy of one assembled on the stack reloads its narrow
            // stores as wide loads, which stall (11% of the sweep on the hair).
            mKeys.push_back(std::uint64_t(orderedDepthBits(z[first])) << 32 | events.size());
            Event<C>& e = events.emplace_back();
            e.depth = z[first];
            e.reachBegin = mReachStart[g];
            e.reachCount = mReachStart[g + 1] - mReachStart[g];
            e.stepped = false;
            bool nowSloped = false;
            for (int c = 0; c < C; ++c) {
                const int cc = fc == 1 ? 0 : c;
                const double v0 = f.value(first, cc), v1 = f.value(last, cc);
                e.jump[c] = v1 - v0;
                e.stepped = e.stepped || v1 != v0;
                double newSlope = 0.0;
                if (hasNext) {
                    newSlope = (f.value(last + 1, cc) - v1) / dz;
                    nowSloped = nowSloped || newSlope != 0.0;
                }
                e.slopeChange[c] = newSlope - slope[c];
                slope[c] = newSlope;
            }
            e.slopedChange = static_cast<std::int8_t>(static_cast<int>(nowSloped) - static_cast<int>(sloped));
            sloped = nowSloped;
            first = last + 1;
        }
        for (std::uint32_t r = mReachStart[g]; r < mReachStart[g + 1]; ++r) {
            mNodeStart[mReaches[r].pixel] += events.size() - eventsBefore;
        }
    }
    mEventCount = events.size();
    if (events.size() >= std::numeric_limits<std::uint32_t>::max()) {
        DSM_THROW(ValueError, "bucket filter region has " << events.size() << " events; expected fewer than 2^32");
    }
    sortByDepth(mKeys, mKeysScratch);

    // Room for each pixel's nodes: a pixel adds at most two (before and after a step) at each
    // depth, and it has at most one depth per pair.
    std::size_t nodes = 0;
    for (std::size_t t = 0; t < pixelCount; ++t) {
        const std::size_t pairs = mNodeStart[t];
        if (2 * pairs > std::numeric_limits<std::uint32_t>::max()) {
            DSM_THROW(ValueError, "a pixel of the bucket filter reaches " << pairs
                                                                          << " sample nodes; expected fewer than 2^31");
        }
        mNodeStart[t] = nodes;
        nodes += 2 * pairs;
    }
    reserveNodes(nodes, C);
    mNodeCount.assign(pixelCount, 0);
    float* const nodeDepths = mNodeDepths.get();
    float* const nodeValues = mNodeValues.get();

    // 4. The sweep. Each event opens the pixels it reaches at its depth (their running value
    // moves along the slope to it, as in the pixel merge) and adds its step and change of
    // slope there.
    states.resize(pixelCount);
    for (std::size_t t = 0; t < pixelCount; ++t) {
        PixelState<C>& s = states[t];
        for (int c = 0; c < C; ++c) {
            s.value[c] = mStartValues[3 * t + static_cast<std::size_t>(c)];
            s.slope[c] = 0.0;
            s.jump[c] = 0.0;
            s.last[c] = 1.0f;
        }
        s.depth = 0.0;
        s.depthKey = 0;
        s.slopedSamples = 0;
        s.channels = mChannels[t];
        s.open = s.stepped = s.started = false;
    }
    // A grey sweep knows its pixels are grey.
    auto channelsOf = [](const PixelState<C>& s) { return C == 1 ? 1 : s.channels; };
    auto store = [&](PixelState<C>& s, float* out) {
        for (int c = 0; c < channelsOf(s); ++c) {
            // Clamping only removes rounding noise: the exact sum is in [0, 1] and non-increasing.
            out[c] = std::min(s.last[c], static_cast<float>(std::clamp(s.value[c], 0.0, 1.0)));
            s.last[c] = out[c];
        }
    };
    // Pixel t's next node; a grey pixel of a colour sweep keeps one value per node.
    auto append = [&](const PixelState<C>& s, std::size_t t, float z, const float* values) {
        const std::size_t k = mNodeStart[t] + mNodeCount[t]++;
        nodeDepths[k] = z;
        float* v = nodeValues + mNodeStart[t] * C + (k - mNodeStart[t]) * static_cast<std::size_t>(channelsOf(s));
        for (int c = 0; c < channelsOf(s); ++c) {
            v[c] = values[c];
        }
    };
    auto close = [&](PixelState<C>& s, std::size_t t) {
        if (s.slopedSamples == 0) {
            std::fill(s.slope, s.slope + C, 0.0); // drop accumulated rounding exactly
        }
        const float zf = static_cast<float>(s.depth);
        append(s, t, zf, s.before);
        if (s.stepped) {
            for (int c = 0; c < channelsOf(s); ++c) {
                s.value[c] += s.jump[c];
            }
            float after[C] = {};
            store(s, after);
            if (!std::equal(s.before, s.before + channelsOf(s), after)) {
                append(s, t, zf, after);
            }
        }
        s.open = false;
    };

    const std::size_t keyCount = mKeys.size();
    // Events and their reaches are visited in depth order, at random in memory: both are
    // fetched ahead (the event 16 keys ahead, its reaches 8 ahead once the event is in).
    constexpr std::size_t EVENT_AHEAD = 16, REACH_AHEAD = 8;
    for (std::size_t k = 0; k < keyCount; ++k) {
        if (k + EVENT_AHEAD < keyCount) {
            __builtin_prefetch(&events[static_cast<std::uint32_t>(mKeys[k + EVENT_AHEAD])]);
        }
        if (k + REACH_AHEAD < keyCount) {
            __builtin_prefetch(&mReaches[events[static_cast<std::uint32_t>(mKeys[k + REACH_AHEAD])].reachBegin]);
        }
        const std::uint32_t depthKey = static_cast<std::uint32_t>(mKeys[k] >> 32);
        const Event<C>& e = events[static_cast<std::uint32_t>(mKeys[k])];
        const std::uint32_t reachEnd = e.reachBegin + e.reachCount;
        for (std::uint32_t r = e.reachBegin; r < reachEnd; ++r) {
            const Reach& reach = mReaches[r];
            PixelState<C>& s = states[reach.pixel];
            // A pixel emits a depth's nodes when its next event is deeper (or at the end).
            if (s.open && s.depthKey != depthKey) {
                close(s, reach.pixel);
            }
            if (!s.open) {
                if (s.started) {
                    for (int c = 0; c < channelsOf(s); ++c) {
                        s.value[c] += s.slope[c] * (e.depth - s.depth);
                    }
                }
                s.started = true;
                s.depth = e.depth; // the first event's depth, as the pixel merge takes it (-0 or +0)
                s.depthKey = depthKey;
                store(s, s.before);
                std::fill(s.jump, s.jump + C, 0.0);
                s.stepped = false;
                s.open = true;
            }
            const double w = reach.weight;
            if (e.stepped) {
                for (int c = 0; c < C; ++c) {
                    if (e.jump[c] != 0.0) {
                        s.jump[c] += w * e.jump[c];
                    }
                }
                s.stepped = true;
            }
            for (int c = 0; c < C; ++c) {
                s.slope[c] += w * e.slopeChange[c];
            }
            s.slopedSamples += e.slopedChange;
        }
    }
    for (std::size_t t = 0; t < pixelCount; ++t) {
        if (states[t].open) {
            close(states[t], t);
        }
    }
}

} // namespace dsm
