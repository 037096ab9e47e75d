#pragma once
/// @file SurfaceTransmittance.h
/// @brief Surface transmittance of one light ray from its hits: E_out = (1 - O) E_in.

#include "core/TransmittanceFunction.h"

#include <algorithm>
#include <array>
#include <cstddef>
#include <vector>

namespace dsm {

/// One surface crossing along a light ray.
struct SurfaceHit
{
    float z = 0.0f;                              ///< depth along the ray
    std::array<float, MAX_CHANNELS> opacity{};   ///< per channel; grey hits fill all three
};

/// @brief Builds the surface transmittance of a ray from its hits.
///
/// Hits are sorted by depth with a stable sort, so coincident hits are applied in the order
/// given (the bake gives them in a deterministic order). Starting at E = 1, each hit
/// multiplies the energy by (1 - O). Each depth where the energy changes gets two nodes, E
/// before and E after, so the function is a staircase of vertical steps; coincident hits share
/// one pair of nodes and hits of opacity 0 add none (nodes only where transmittance changes).
/// The walk stops once the energy in every channel is <= @a cutoff (default 0: only an opaque
/// hit stops it); the function then stays at that energy, so cutting off early errs by at
/// most the cutoff.
///
/// @param hits      the ray's hits, in any order (sorted in place)
/// @param channels  1 (uses opacity[0]) or 3
/// @param cutoff    stop once every channel's energy is <= cutoff, in [0, 1)
/// @throw ValueError if an opacity is NaN or outside [0, 1], or a depth is not finite
TransmittanceFunction surfaceTransmittance(std::vector<SurfaceHit>& hits, int channels,
                                           float cutoff = 0.0f);

/// The same into @a out, reusing its memory (the bake's hot path: no allocation per ray).
void surfaceTransmittance(std::vector<SurfaceHit>& hits, int channels, float cutoff, TransmittanceFunction& out);

/// @brief Builds a surface transmittance hit by hit, for tracers that produce hits in depth
/// order: the same function as surfaceTransmittanceOfSortedHits() without a list of hits in
/// between, and it tells the tracer when later hits no longer matter.
///
/// @code
/// SurfaceTransmittanceBuilder builder;
/// builder.begin(function, 1, 0.0f);
/// for (each hit in depth order) if (!builder.addHit(z, opacity)) break;
/// builder.finish();
/// @endcode
class SurfaceTransmittanceBuilder
{
public:
    /// @brief Starts a ray's function in @a out, reusing its memory; @a out holds the new
    /// function once finish() has been called (until then its nodes are unspecified).
    /// @a expectedHits sizes the function once for that many hits, so that adding them writes
    /// nodes by index; more hits are still taken (the function then grows).
    void begin(TransmittanceFunction& out, int channels, float cutoff, std::size_t expectedHits = 0)
    {
        // Not cleared: the nodes are overwritten and finish() trims the rest. The vectors'
        // capacity stays from ray to ray, so a bake allocates only for its longest ray.
        if (out.channels() != channels) {
            out.reset(channels);
        }
        mOut = &out;
        mChannels = channels;
        mCutoff = cutoff;
        for (int c = 0; c < MAX_CHANNELS; ++c) {
            mEnergy[c] = 1.0; // in double: 10,000 layers must not drift
            mBefore[c] = 1.0f;
        }
        mPending = false;
        mDone = false;
        mNodes = 0;
        if (out.size() < 2 * expectedHits) { // a step is two nodes
            out.resize(2 * expectedHits);
        }
        mCapacity = out.size();
        mDepths = out.mutableDepths();
        mValues = out.mutableValues();
    }

    /// @brief Adds a hit at depth @a z (not before the previous hit) with @a opacity
    /// (channels values in [0, 1]; not checked). Hits at one depth share one step.
    /// @return false once the energy has fallen to the cutoff: this and later hits change nothing
    bool addHit(float z, const float* opacity)
    {
        if (mDone) {
            return false;
        }
        if (mPending && z != mZ) {
            flush();
            if (mDone) {
                return false;
            }
        }
        const int channels = mChannels == 1 ? 1 : MAX_CHANNELS; // a constant loop bound for grey
        if (!mPending) {
            mZ = z;
            for (int c = 0; c < channels; ++c) {
                mBefore[c] = static_cast<float>(mEnergy[c]);
            }
            mPending = true;
        }
        for (int c = 0; c < channels; ++c) {
            mEnergy[c] = opacity[c] >= 1.0f ? 0.0 : mEnergy[c] * (1.0 - static_cast<double>(opacity[c]));
        }
        return true;
    }

    /// Completes the function (the last depth's step) and trims it to the nodes written.
    void finish()
    {
        if (mPending) {
            flush();
        }
        mOut->resize(mNodes);
    }

private:
    // Emits the pending depth's step (the energy as stored decides: a float channel that
    // reached 0 stays there) and notes whether the ray is done.
    void flush()
    {
        if (mNodes + 2 > mCapacity) {
            grow();
        }
        if (mChannels == 1) { // the case almost every bake takes
            // Members read into locals first: the stores below may alias them (all floats).
            const float z = mZ, before = mBefore[0];
            const float after = static_cast<float>(mEnergy[0]);
            if (after != before) {
                float* depths = mDepths + mNodes;
                float* values = mValues + mNodes;
                depths[0] = z;
                depths[1] = z;
                values[0] = before;
                values[1] = after;
                mNodes += 2;
            }
            mDone = after <= mCutoff;
            mPending = false;
            return;
        }
        float after[MAX_CHANNELS];
        bool changed = false;
        float brightest = 0.0f;
        for (int c = 0; c < MAX_CHANNELS; ++c) {
            after[c] = static_cast<float>(mEnergy[c]);
            changed = changed || after[c] != mBefore[c];
            brightest = std::max(brightest, after[c]);
        }
        if (changed) { // else no change, or below float precision: no nodes
            mDepths[mNodes] = mZ;
            mDepths[mNodes + 1] = mZ;
            float* values = mValues + MAX_CHANNELS * mNodes;
            for (int c = 0; c < MAX_CHANNELS; ++c) {
                values[c] = mBefore[c];
                values[MAX_CHANNELS + c] = after[c];
            }
            mNodes += 2;
        }
        mDone = brightest <= mCutoff;
        mPending = false;
    }

    // Makes room for more nodes than begin() was told of (out of line: rare).
    void grow();

    TransmittanceFunction* mOut = nullptr;
    float* mDepths = nullptr;   // mOut's storage, sized to mCapacity nodes
    float* mValues = nullptr;
    std::size_t mNodes = 0;     // nodes written
    std::size_t mCapacity = 0;
    int mChannels = 1;
    float mCutoff = 0.0f;
    double mEnergy[MAX_CHANNELS] = {1, 1, 1};
    float mBefore[MAX_CHANNELS] = {1, 1, 1};
    float mZ = 0.0f;
    bool mPending = false;
    bool mDone = false;
};

/// @brief The same for hits a SurfaceHitTracer returned: already sorted by depth, finite, with
/// opacities in [0, 1]. Hot path: checks none of that (use surfaceTransmittance otherwise).
void surfaceTransmittanceOfSortedHits(const std::vector<SurfaceHit>& hits, int channels, float cutoff,
                                      TransmittanceFunction& out);

} // namespace dsm
