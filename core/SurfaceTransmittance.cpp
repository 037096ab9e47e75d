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
    builder.begin(result, channels, cutoff, hits.size());
    for (const SurfaceHit& hit : hits) {
        if (!builder.addHit(hit.z, hit.opacity.data())) {
            break;
        }
    }
    builder.finish();
}

void SurfaceTransmittanceBuilder::grow()
{
    mCapacity = std::max<std::size_t>(2 * mCapacity, 16);
    mOut->resize(mCapacity); // keeps the nodes written so far
    mDepths = mOut->mutableDepths();
    mValues = mOut->mutableValues();
}

} // namespace dsm
