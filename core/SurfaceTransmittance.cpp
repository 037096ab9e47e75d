#include "core/SurfaceTransmittance.h"

#include "core/Error.h"

#include <algorithm>
#include <cmath>

namespace dsm {

TransmittanceFunction surfaceTransmittance(std::vector<SurfaceHit>& hits, int channels, float cutoff)
{
    TransmittanceFunction result(channels);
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
    std::stable_sort(hits.begin(), hits.end(),
                     [](const SurfaceHit& a, const SurfaceHit& b) { return a.z < b.z; });

    // Energy in double: 10,000 coincident layers of opacity 1e-4 must not drift.
    double energy[MAX_CHANNELS] = {1.0, 1.0, 1.0};
    float before[MAX_CHANNELS], after[MAX_CHANNELS];
    std::size_t i = 0;
    while (i < hits.size()) {
        const float z = hits[i].z;
        bool changed = false;
        for (int c = 0; c < channels; ++c) {
            before[c] = static_cast<float>(energy[c]);
        }
        // All hits at this depth share one pair of nodes.
        for (; i < hits.size() && hits[i].z == z; ++i) {
            for (int c = 0; c < channels; ++c) {
                const float o = hits[i].opacity[c];
                if (o > 0.0f) {
                    energy[c] = o >= 1.0f ? 0.0 : energy[c] * (1.0 - static_cast<double>(o));
                    changed = true;
                }
            }
        }
        if (!changed) {
            continue;
        }
        for (int c = 0; c < channels; ++c) {
            after[c] = static_cast<float>(energy[c]);
        }
        // The energy as stored decides: once a float channel reaches 0 it stays there.
        const bool exhausted = *std::max_element(after, after + channels) <= cutoff;
        if (!std::equal(before, before + channels, after)) { // else below float precision
            result.append(z, before);
            result.append(z, after);
        }
        if (exhausted) {
            break;
        }
    }
    return result;
}

} // namespace dsm
