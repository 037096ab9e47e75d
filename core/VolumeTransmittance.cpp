#include "core/VolumeTransmittance.h"

#include "core/Error.h"

#include <algorithm>
#include <cmath>

namespace dsm {

VolumeTransmittanceBuilder::VolumeTransmittanceBuilder(int channels, float cutoff)
    : mFunction(channels), mCutoff(cutoff)
{
    if (!(cutoff >= 0.0f && cutoff < 1.0f)) {
        DSM_THROW(ValueError, "transmittance cutoff is " << cutoff << ", expected a value in [0, 1)");
    }
}

void VolumeTransmittanceBuilder::beginSegment()
{
    mInSegment = false;
}

void VolumeTransmittanceBuilder::emit(double z)
{
    const int channels = mFunction.channels();
    float values[MAX_CHANNELS];
    for (int c = 0; c < channels; ++c) {
        values[c] = static_cast<float>(mTransmittance[c]);
    }
    const float zf = static_cast<float>(z);
    const std::size_t n = mFunction.size();
    // A run of nodes with one value needs only its ends: move the run's last node instead of
    // adding one (nodes only where transmittance changes).
    if (n >= 2 && std::equal(values, values + channels, mFunction.values(n - 1)) &&
        std::equal(values, values + channels, mFunction.values(n - 2))) {
        mFunction.popBack();
    } else if (n >= 1 && mFunction.depth(n - 1) == zf &&
               std::equal(values, values + channels, mFunction.values(n - 1))) {
        return; // the same node again
    }
    mFunction.append(zf, values);
}

bool VolumeTransmittanceBuilder::addSample(double z, const float* sigma)
{
    if (mDone) {
        return false;
    }
    const int channels = mFunction.channels();
    double s[MAX_CHANNELS];
    for (int c = 0; c < channels; ++c) {
        // NaN and negative noise count as empty space; +inf is an opaque wall.
        s[c] = sigma[c] > 0.0f ? static_cast<double>(sigma[c]) : 0.0;
    }
    const double dz = z - mPrevZ;
    if (mInSegment && dz > 0.0) {
        for (int c = 0; c < channels; ++c) {
            mOpticalDepth[c] += 0.5 * dz * (mPrevSigma[c] + s[c]);
            // exp(-tau) underflows to exactly 0 past tau ~ 745: no NaN, no negative value.
            mTransmittance[c] = std::exp(-mOpticalDepth[c]);
        }
    }
    mInSegment = true;
    mPrevZ = z;
    std::copy(s, s + channels, mPrevSigma);
    emit(z);
    if (*std::max_element(mTransmittance, mTransmittance + channels) <= mCutoff) {
        mDone = true;
    }
    return !mDone;
}

TransmittanceFunction VolumeTransmittanceBuilder::finish()
{
    TransmittanceFunction result(mFunction.channels());
    finish(result);
    return result;
}

void VolumeTransmittanceBuilder::finish(TransmittanceFunction& out)
{
    const int channels = mFunction.channels();
    std::swap(out, mFunction);
    mFunction.reset(channels); // keeps out's old memory for the next ray
    mDone = false;
    mInSegment = false;
    mPrevZ = 0.0;
    std::fill(mPrevSigma, mPrevSigma + MAX_CHANNELS, 0.0);
    std::fill(mOpticalDepth, mOpticalDepth + MAX_CHANNELS, 0.0);
    std::fill(mTransmittance, mTransmittance + MAX_CHANNELS, 1.0);
}

} // namespace dsm
