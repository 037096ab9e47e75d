#include "core/VisibilityMerge.h"

#include "core/DepthKey.h"
#include "core/Error.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace dsm {

VisibilityFunction mergeVisibility(const std::vector<const TransmittanceFunction*>& functions,
                                   const std::vector<float>& weights)
{
    VisibilityMerger merger;
    VisibilityFunction out(1);
    merger.merge(functions, weights, out);
    return out;
}

void VisibilityMerger::merge(const std::vector<const TransmittanceFunction*>& functions,
                             const std::vector<float>& weights, VisibilityFunction& result)
{
    if (functions.size() != weights.size()) {
        DSM_THROW(ValueError, "visibility merge got " << functions.size() << " functions but " << weights.size()
                                                      << " weights; expected one weight per function");
    }
    double total = 0.0;
    for (std::size_t k = 0; k < weights.size(); ++k) {
        if (!(weights[k] >= 0.0f) || !std::isfinite(weights[k])) {
            DSM_THROW(ValueError, "filter weight " << k << " is " << weights[k] << ", expected a finite value >= 0");
        }
        total += weights[k];
    }
    if (weights.empty()) {
        DSM_THROW(ValueError, "visibility merge got no sample functions; expected at least one");
    }
    if (!(total > 0.0)) {
        DSM_THROW(ValueError, "all " << weights.size() << " filter weights are 0; expected at least one positive weight");
    }

    // 1. The tracks (weighted non-empty functions), the value before every node, and one key
    // per distinct node depth of each track: a sorted run per track.
    int channels = 1;
    double value[MAX_CHANNELS] = {0, 0, 0}; // V at the current depth, just before its nodes
    mTracks.clear();
    mKeys.clear();
    mRuns.clear();
    for (std::size_t k = 0; k < functions.size(); ++k) {
        if (weights[k] == 0.0f) {
            continue;
        }
        const double w = weights[k] / total;
        const TransmittanceFunction& f = *functions[k];
        if (f.empty()) { // 1 everywhere
            for (double& v : value) {
                v += w;
            }
            continue;
        }
        channels = std::max(channels, f.channels());
        for (int c = 0; c < MAX_CHANNELS; ++c) {
            value[c] += w * f.value(0, f.channels() == 1 ? 0 : c);
        }
        const std::uint64_t t = mTracks.size();
        mTracks.push_back(Track{&f, w, 0, {0, 0, 0}, false});
        mRuns.push_back(mKeys.size());
        const float* z = f.depths().data();
        for (std::size_t i = 0; i < f.size(); ++i) {
            if (i == 0 || z[i] != z[i - 1]) {
                mKeys.push_back(std::uint64_t(orderedDepthBits(z[i])) << 32 | t);
            }
        }
    }
    mRuns.push_back(mKeys.size());

    // 2. Merge the runs pairwise into one sorted list: (depth, track), as the heap popped them.
    mScratch.resize(mKeys.size());
    while (mRuns.size() > 2) {
        mRunsScratch.clear();
        std::size_t r = 0;
        for (; r + 2 < mRuns.size(); r += 2) {
            std::merge(mKeys.begin() + std::ptrdiff_t(mRuns[r]), mKeys.begin() + std::ptrdiff_t(mRuns[r + 1]),
                       mKeys.begin() + std::ptrdiff_t(mRuns[r + 1]), mKeys.begin() + std::ptrdiff_t(mRuns[r + 2]),
                       mScratch.begin() + std::ptrdiff_t(mRuns[r]));
            mRunsScratch.push_back(mRuns[r]);
        }
        if (r + 1 < mRuns.size()) { // an odd run out: copied as it is
            std::copy(mKeys.begin() + std::ptrdiff_t(mRuns[r]), mKeys.begin() + std::ptrdiff_t(mRuns[r + 1]),
                      mScratch.begin() + std::ptrdiff_t(mRuns[r]));
            mRunsScratch.push_back(mRuns[r]);
        }
        mRunsScratch.push_back(mKeys.size());
        mKeys.swap(mScratch);
        mRuns.swap(mRunsScratch);
    }

    // 3. The sweep: at each distinct depth the running value moves along the slope, then each
    // track with nodes there adds its step and changes its slope, in O(1).
    result.reset(channels);
    result.reserve(2 * mKeys.size()); // a node per depth, two where something steps
    double slope[MAX_CHANNELS] = {0, 0, 0};
    std::size_t slopedTracks = 0;
    double z = 0.0;
    bool first = true;
    float before[MAX_CHANNELS], after[MAX_CHANNELS];
    float last[MAX_CHANNELS] = {1, 1, 1};
    auto store = [&](const double* v, float* out) {
        for (int c = 0; c < channels; ++c) {
            // Clamping only removes rounding noise: the exact sum is in [0, 1] and non-increasing.
            out[c] = std::min(last[c], static_cast<float>(std::clamp(v[c], 0.0, 1.0)));
            last[c] = out[c];
        }
    };

    const std::size_t keyCount = mKeys.size();
    std::size_t k = 0;
    while (k < keyCount) {
        const Track& head = mTracks[static_cast<std::uint32_t>(mKeys[k])];
        const float zf = head.f->depth(head.next);
        if (!first) {
            for (int c = 0; c < channels; ++c) {
                value[c] += slope[c] * (zf - z);
            }
        }
        first = false;
        z = zf;
        store(value, before);
        double jump[MAX_CHANNELS] = {0, 0, 0};
        bool stepped = false;
        const std::uint64_t depthKey = mKeys[k] >> 32;
        for (; k < keyCount && (mKeys[k] >> 32) == depthKey; ++k) {
            Track& track = mTracks[static_cast<std::uint32_t>(mKeys[k])];
            const TransmittanceFunction& f = *track.f;
            const int fc = f.channels();
            const std::size_t firstNode = track.next;
            std::size_t lastNode = firstNode;
            while (lastNode + 1 < f.size() && f.depth(lastNode + 1) == zf) {
                ++lastNode;
            }
            const bool hasNext = lastNode + 1 < f.size();
            const double dz = hasNext ? static_cast<double>(f.depth(lastNode + 1)) - zf : 0.0; // > 0
            bool sloped = false;
            for (int c = 0; c < channels; ++c) {
                const int cc = fc == 1 ? 0 : c;
                const double v0 = f.value(firstNode, cc), v1 = f.value(lastNode, cc);
                if (v1 != v0) {
                    jump[c] += track.weight * (v1 - v0);
                    stepped = true;
                }
                double newSlope = 0.0;
                if (hasNext) {
                    newSlope = (f.value(lastNode + 1, cc) - v1) / dz;
                    sloped = sloped || newSlope != 0.0;
                }
                slope[c] += track.weight * (newSlope - track.slope[c]);
                track.slope[c] = newSlope;
            }
            slopedTracks += static_cast<std::size_t>(sloped) - static_cast<std::size_t>(track.sloped);
            track.sloped = sloped;
            track.next = lastNode + 1;
        }
        if (slopedTracks == 0) {
            std::fill(slope, slope + MAX_CHANNELS, 0.0); // drop accumulated rounding exactly
        }
        result.append(zf, before);
        if (stepped) {
            for (int c = 0; c < channels; ++c) {
                value[c] += jump[c];
            }
            store(value, after);
            if (!std::equal(before, before + channels, after)) {
                result.append(zf, after);
            }
        }
    }
}

VisibilityFunction mergeVisibility(const std::vector<TransmittanceFunction>& functions,
                                   const std::vector<float>& weights)
{
    std::vector<const TransmittanceFunction*> pointers;
    pointers.reserve(functions.size());
    for (const TransmittanceFunction& f : functions) {
        pointers.push_back(&f);
    }
    return mergeVisibility(pointers, weights);
}

} // namespace dsm
