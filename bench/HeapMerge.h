#pragma once
// The visibility merge as it was before VisibilityMerger (a heap of cursors, one pop and push
// per node), kept as the baseline the core benchmark measures the merger against. Same
// result bit for bit; no argument checks.

#include "core/TransmittanceFunction.h"

#include <algorithm>
#include <functional>
#include <queue>
#include <utility>
#include <vector>

namespace dsm::bench {

namespace heapmerge {
struct Track
{
    const TransmittanceFunction* f;
    double weight;
    std::size_t next = 0;
    double slope[MAX_CHANNELS] = {0, 0, 0};
    bool sloped = false;
};
} // namespace heapmerge

inline VisibilityFunction heapMergeVisibility(const std::vector<const TransmittanceFunction*>& functions,
                                              const std::vector<float>& weights)
{
    using heapmerge::Track;
    double total = 0.0;
    for (float w : weights) {
        total += w;
    }
    int channels = 1;
    double value[MAX_CHANNELS] = {0, 0, 0}; // V at the current depth, just before its nodes
    std::vector<Track> tracks;
    tracks.reserve(functions.size());
    std::size_t totalNodes = 0;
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
        tracks.push_back(Track{&f, w});
        totalNodes += f.size();
    }

    VisibilityFunction result(channels);
    result.reserve(totalNodes);
    // Min-heap of (next depth, track); ties go to the lower track index, so the result does
    // not depend on the heap's internals.
    using Entry = std::pair<float, std::size_t>;
    std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> heap;
    for (std::size_t t = 0; t < tracks.size(); ++t) {
        heap.emplace(tracks[t].f->depth(0), t);
    }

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

    while (!heap.empty()) {
        const float zf = heap.top().first;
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
        while (!heap.empty() && heap.top().first == zf) {
            Track& track = tracks[heap.top().second];
            const std::size_t t = heap.top().second;
            heap.pop();
            const TransmittanceFunction& f = *track.f;
            const int fc = f.channels();
            const std::size_t firstNode = track.next;
            std::size_t lastNode = firstNode;
            while (lastNode + 1 < f.size() && f.depth(lastNode + 1) == zf) {
                ++lastNode;
            }
            double newSlope[MAX_CHANNELS] = {0, 0, 0};
            const bool hasNext = lastNode + 1 < f.size();
            bool sloped = false;
            for (int c = 0; c < MAX_CHANNELS; ++c) {
                const int cc = fc == 1 ? 0 : c;
                const double v0 = f.value(firstNode, cc), v1 = f.value(lastNode, cc);
                if (v1 != v0) {
                    jump[c] += track.weight * (v1 - v0);
                    stepped = true;
                }
                if (hasNext) {
                    const double dz = static_cast<double>(f.depth(lastNode + 1)) - zf; // > 0
                    newSlope[c] = (f.value(lastNode + 1, cc) - v1) / dz;
                    sloped = sloped || newSlope[c] != 0.0;
                }
                slope[c] += track.weight * (newSlope[c] - track.slope[c]);
                track.slope[c] = newSlope[c];
            }
            slopedTracks += static_cast<std::size_t>(sloped) - static_cast<std::size_t>(track.sloped);
            track.sloped = sloped;
            track.next = lastNode + 1;
            if (hasNext) {
                heap.emplace(f.depth(track.next), t);
            }
        }
        if (slopedTracks == 0) {
            std::fill(slope, slope + MAX_CHANNELS, 0.0); // drop accumulated rounding exactly
        }
        result.append(zf, before);
        if (stepped) {
            for (int c = 0; c < MAX_CHANNELS; ++c) {
                value[c] += jump[c];
            }
            store(value, after);
            if (!std::equal(before, before + channels, after)) {
                result.append(zf, after);
            }
        }
    }
    return result;
}

} // namespace dsm::bench
