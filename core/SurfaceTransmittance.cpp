#include "core/SurfaceTransmittance.h"

#include "core/Error.h"

#include <algorithm>
#include <cmath>

namespace dsm {

namespace {

inline double attenuate(double energy, float opacity)
{
    return opacity >= 1.0f ? 0.0 : energy * (1.0 - static_cast<double>(opacity));
}

// The grey case, the one almost every bake takes: the same walk with scalars.
void applyGrey(const std::vector<SurfaceHit>& hits, float cutoff, TransmittanceFunction& result)
{
    double energy = 1.0;
    const std::size_t n = hits.size();
    std::size_t i = 0;
    while (i < n) {
        const float z = hits[i].z;
        const float before = static_cast<float>(energy);
        do {
            energy = attenuate(energy, hits[i].opacity[0]);
            ++i;
        } while (i < n && hits[i].z == z);
        const float after = static_cast<float>(energy);
        if (after != before) {
            result.appendStep(z, before, after);
        }
        if (after <= cutoff) {
            break;
        }
    }
}

} // namespace

TransmittanceFunction surfaceTransmittance(std::vector<SurfaceHit>& hits, int channels, float cutoff)
{
    TransmittanceFunction result(channels);
    surfaceTransmittance(hits, channels, cutoff, result);
    return result;
}

void surfaceTransmittance(std::vector<SurfaceHit>& hits, int channels, float cutoff, TransmittanceFunction& result)
{
    result.reset(channels);
    if (!(cutoff >= 0.0f && cutoff < 1.0f)) {
        DSM_THROW(ValueError, "transmittance cutoff is " << cutoff << ", expected a value in [0, 1)");
    }
    for (std::size_t i = 0; i < hits.size(); ++i) {
        if (!std::isfinite(hits[i].z)) {
            DSM_THROW(ValueError, "surface hit " << i << " has depth " << hits[i].z << ", expected a finite number");
        }
        for (int c = 0; c < channels; ++c) {
            const float o = hits[i].opacity[c];
            if (!(o >= 0.0f && o <= 1.0f)) {
                DSM_THROW(ValueError, "surface hit " << i << " at depth " << hits[i].z << " has opacity " << o
                                                     << " in channel " << c << ", expected a value in [0, 1]");
            }
        }
    }
    const auto byDepth = [](const SurfaceHit& a, const SurfaceHit& b) { return a.z < b.z; };
    if (!std::is_sorted(hits.begin(), hits.end(), byDepth)) { // tracers hand them sorted
        std::stable_sort(hits.begin(), hits.end(), byDepth);
    }
    surfaceTransmittanceOfSortedHits(hits, channels, cutoff, result);
}

void surfaceTransmittanceOfSortedHits(const std::vector<SurfaceHit>& hits, int channels, float cutoff,
                                      TransmittanceFunction& result)
{
    result.reset(channels);
    result.reserve(2 * hits.size());

    if (channels == 1) {
        applyGrey(hits, cutoff, result);
        return;
    }
    // Energy in double: 10,000 coincident layers of opacity 1e-4 must not drift.
    double energy[MAX_CHANNELS] = {1.0, 1.0, 1.0};
    float before[MAX_CHANNELS], after[MAX_CHANNELS];
    std::size_t i = 0;
    while (i < hits.size()) {
        const float z = hits[i].z;
        for (int c = 0; c < channels; ++c) {
            before[c] = static_cast<float>(energy[c]);
        }
        // All hits at this depth share one pair of nodes.
        for (; i < hits.size() && hits[i].z == z; ++i) {
            for (int c = 0; c < channels; ++c) {
                energy[c] = attenuate(energy[c], hits[i].opacity[c]);
            }
        }
        for (int c = 0; c < channels; ++c) {
            after[c] = static_cast<float>(energy[c]);
        }
        // The energy as stored decides: once a float channel reaches 0 it stays there.
        const bool exhausted = *std::max_element(after, after + channels) <= cutoff;
        if (!std::equal(before, before + channels, after)) { // else no change, or below float precision
            result.append(z, before);
            result.append(z, after);
        }
        if (exhausted) {
            break;
        }
    }
}

} // namespace dsm
