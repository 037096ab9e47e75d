#pragma once
/// @file VolumeTransmittance.h
/// @brief Volume transmittance of one light ray from extinction samples along it.

#include "core/TransmittanceFunction.h"

namespace dsm {

/// @brief Accumulates extinction samples along a ray into T(z) = exp(-optical depth).
///
/// Samples come in depth order, grouped into segments: the spans of the ray that are inside a
/// volume. Within a segment the optical depth between consecutive samples is integrated with
/// the trapezoid rule, tau += (z1 - z0) (sigma0 + sigma1) / 2, which is exact for extinction
/// linear in depth (a homogeneous slab or a ramp) at every node. Between nodes the function is
/// linear, so for a homogeneous slab of extinction sigma sampled at step h the error between
/// nodes is at most (sigma h)^2 / 8 times the transmittance at the segment's start. Between
/// segments nothing is integrated: outside a volume T is constant and gets no nodes.
///
/// Each sample makes a node, except that a run of samples that leave T unchanged (zero
/// extinction) keeps only its first and last node. The first sample of the first segment
/// makes a node with T = 1. Once every channel's T is <= the cutoff, `addSample` returns false
/// and later samples are ignored.
///
/// @code
/// VolumeTransmittanceBuilder builder(1);
/// builder.beginSegment();
/// for (double z = z0; z < z1; z += h) builder.addSample(z, &sigma);
/// builder.addSample(z1, &sigma);  // exact at the segment's end
/// TransmittanceFunction t = builder.finish();
/// @endcode
class VolumeTransmittanceBuilder
{
public:
    /// @param channels 1 or 3
    /// @param cutoff   stop once every channel's T is <= cutoff, in [0, 1)
    explicit VolumeTransmittanceBuilder(int channels, float cutoff = 0.0f);

    /// Starts a new span: the next sample is not integrated against the previous one.
    void beginSegment();

    /// @brief Adds the extinction @a sigma (channels() values, per unit depth) at depth @a z.
    /// Depth must not decrease. Negative or NaN extinction is treated as 0 (density grids
    /// often carry small negative noise); infinite extinction makes T = 0.
    /// @return false once the transmittance has fallen to the cutoff: stop marching
    bool addSample(double z, const float* sigma);

    /// True once the transmittance has fallen to the cutoff in every channel.
    bool done() const { return mDone; }

    int channels() const { return mFunction.channels(); }

    /// The current transmittance (the value of the last node), channel @a c.
    double transmittance(int c) const { return mTransmittance[c]; }

    /// Returns the function built so far and resets the builder for the next ray.
    TransmittanceFunction finish();
    /// The same into @a out, trading buffers with it so that neither allocates per ray.
    void finish(TransmittanceFunction& out);

private:
    void emit(double z);

    TransmittanceFunction mFunction;
    float mCutoff;
    bool mDone = false;
    bool mInSegment = false;
    double mPrevZ = 0.0;
    double mPrevSigma[MAX_CHANNELS] = {0, 0, 0};
    double mOpticalDepth[MAX_CHANNELS] = {0, 0, 0};
    double mTransmittance[MAX_CHANNELS] = {1, 1, 1};
};

} // namespace dsm
