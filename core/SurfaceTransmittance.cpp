#include "core/SurfaceTransmittance.h"

#include "core/Error.h"

#include <algorithm>
#include <cmath>

namespace dsm {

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
    SurfaceTransmittanceBuilder builder;
    builder.begin(result, channels, cutoff);
    result.reserve(2 * hits.size());
    for (const SurfaceHit& hit : hits) {
        if (!builder.addHit(hit.z, hit.opacity.data())) {
            break;
        }
    }
    builder.finish();
}

void SurfaceTransmittanceBuilder::begin(TransmittanceFunction& out, int channels, float cutoff)
{
    out.reset(channels);
    mOut = &out;
    mChannels = channels;
    mCutoff = cutoff;
    std::fill(mEnergy, mEnergy + MAX_CHANNELS, 1.0); // in double: 10,000 layers must not drift
    mPending = false;
    mDone = false;
}

} // namespace dsm
