#include "core/ProductMerge.h"

#include "core/Error.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace dsm {

namespace {

/// Walks one input in depth order for the union merge.
class MergeCursor
{
public:
    explicit MergeCursor(const TransmittanceFunction& f) : mF(f) {}

    float nextDepth() const
    {
        return mI < mF.size() ? mF.depth(mI) : std::numeric_limits<float>::infinity();
    }

    /// Number of nodes at depth z from the current position.
    std::size_t countAt(float z) const
    {
        std::size_t k = mI;
        while (k < mF.size() && mF.depth(k) == z) {
            ++k;
        }
        return k - mI;
    }

    /// Channel c of the k-th node at the current depth; with no node there, the
    /// interpolated value at z (the function is continuous there).
    double valueAt(float z, std::size_t count, std::size_t k, int c) const
    {
        if (mF.empty()) {
            return 1.0; // an empty function is 1 everywhere
        }
        const int cc = mF.channels() == 1 ? 0 : c;
        if (count > 0) {
            return mF.value(mI + std::min(k, count - 1), cc);
        }
        if (mI == 0) {
            return mF.value(0, cc);
        }
        if (mI == mF.size()) {
            return mF.value(mI - 1, cc);
        }
        const double z0 = mF.depth(mI - 1), z1 = mF.depth(mI); // z0 < z < z1
        const double t = (z - z0) / (z1 - z0);
        const double v0 = mF.value(mI - 1, cc);
        return v0 + t * (mF.value(mI, cc) - v0);
    }

    void advance(std::size_t count) { mI += count; }

    /// Channel c of the value readers holding node values see at depth z, the cursor
    /// already past every node at z: the last node at or before z (the first before any).
    double heldValue(int c) const
    {
        if (mF.empty()) {
            return 1.0;
        }
        const int cc = mF.channels() == 1 ? 0 : c;
        return mF.value(mI == 0 ? 0 : mI - 1, cc);
    }

private:
    const TransmittanceFunction& mF;
    std::size_t mI = 0;
};


// The interpolated union merge into out (of max(channels) channels): a node at every depth
// of either input, pairing steps node for node. REFINE: also nodes inside intervals where
// both inputs slope, until the chord is within tolerance of the parabola; returns the
// largest chord error left (0 without REFINE: multiply() states its bound instead).
template <bool REFINE>
double multiplyUnion(const TransmittanceFunction& a, const TransmittanceFunction& b, double tolerance,
                     TransmittanceFunction& out)
{
    constexpr int MAX_PIECES = 256;
    const int channels = out.channels();
    MergeCursor ca(a), cb(b);
    float values[MAX_CHANNELS];
    double aRight[MAX_CHANNELS] = {}, bRight[MAX_CHANNELS] = {}; // both inputs after the last depth
    double zRight = 0.0;
    bool started = false;
    double worst = 0.0;
    while (true) {
        const float z = std::min(ca.nextDepth(), cb.nextDepth());
        if (z == std::numeric_limits<float>::infinity()) {
            break;
        }
        const std::size_t na = ca.countAt(z), nb = cb.countAt(z);
        const std::size_t count = std::max(na, nb);
        if (REFINE && started) {
            // The interval (zRight, z): both inputs linear from their right values to their
            // left values at z.
            double da[MAX_CHANNELS], db[MAX_CHANNELS];
            double chord = 0.0;
            for (int c = 0; c < channels; ++c) {
                da[c] = ca.valueAt(z, na, 0, c) - aRight[c];
                db[c] = cb.valueAt(z, nb, 0, c) - bRight[c];
                chord = std::max(chord, std::abs(da[c] * db[c]) / 4.0);
            }
            if (chord > tolerance) {
                const int pieces = std::min(MAX_PIECES, static_cast<int>(std::ceil(std::sqrt(chord / tolerance))));
                const double span = double(z) - zRight;
                double tPrev = 0.0;
                for (int k = 1; k <= pieces; ++k) {
                    // Float depths strictly inside the interval; the last piece ends at z.
                    double t = 1.0;
                    if (k < pieces) {
                        const float zk = static_cast<float>(zRight + span * k / pieces);
                        if (!(zk > out.depth(out.size() - 1)) || !(zk < z)) {
                            continue;
                        }
                        t = (double(zk) - zRight) / span;
                        for (int c = 0; c < channels; ++c) {
                            values[c] = static_cast<float>((aRight[c] + t * da[c]) * (bRight[c] + t * db[c]));
                        }
                        out.append(zk, values);
                    }
                    worst = std::max(worst, chord * (t - tPrev) * (t - tPrev));
                    tPrev = t;
                }
            } else {
                worst = std::max(worst, chord);
            }
        }
        // Steps in both inputs at one depth pair up node for node: max(na, nb) nodes.
        for (std::size_t k = 0; k < count; ++k) {
            for (int c = 0; c < channels; ++c) {
                values[c] = static_cast<float>(ca.valueAt(z, na, k, c) * cb.valueAt(z, nb, k, c));
            }
            out.append(z, values);
        }
        if (REFINE) {
            for (int c = 0; c < channels; ++c) {
                aRight[c] = ca.valueAt(z, na, count - 1, c);
                bRight[c] = cb.valueAt(z, nb, count - 1, c);
            }
        }
        zRight = z;
        started = true;
        ca.advance(na);
        cb.advance(nb);
    }
    return worst;
}

} // namespace

TransmittanceFunction multiply(const TransmittanceFunction& a, const TransmittanceFunction& b)
{
    TransmittanceFunction result(std::max(a.channels(), b.channels()));
    multiply(a, b, result);
    return result;
}

void multiply(const TransmittanceFunction& a, const TransmittanceFunction& b, TransmittanceFunction& out)
{
    const int channels = std::max(a.channels(), b.channels());
    if (a.empty() || b.empty()) {
        const TransmittanceFunction& other = a.empty() ? b : a;
        if (other.channels() == channels) {
            out = other; // the vectors' assignment keeps out's memory when it is large enough
            return;
        }
        out.reset(channels);
        out.reserve(other.size());
        for (std::size_t i = 0; i < other.size(); ++i) {
            out.appendUniform(other.depth(i), other.value(i));
        }
        return;
    }
    out.reset(channels);
    out.reserve(a.size() + b.size());
    multiplyUnion<false>(a, b, 0.0, out);
}

namespace {

// The held product: a step wherever the product of the held values changes.
void multiplyHeld(const TransmittanceFunction& a, const TransmittanceFunction& b, TransmittanceFunction& out)
{
    const int channels = out.channels();
    MergeCursor ca(a), cb(b);
    float before[MAX_CHANNELS], after[MAX_CHANNELS];
    for (int c = 0; c < channels; ++c) { // what readers hold before either's first node
        before[c] = static_cast<float>(ca.heldValue(c) * cb.heldValue(c));
    }
    bool any = false;
    float firstDepth = 0.0f;
    while (true) {
        const float z = std::min(ca.nextDepth(), cb.nextDepth());
        if (z == std::numeric_limits<float>::infinity()) {
            break;
        }
        if (!any) {
            firstDepth = z;
            any = true;
        }
        ca.advance(ca.countAt(z));
        cb.advance(cb.countAt(z));
        bool changed = false;
        for (int c = 0; c < channels; ++c) {
            after[c] = static_cast<float>(ca.heldValue(c) * cb.heldValue(c));
            changed = changed || after[c] != before[c];
        }
        if (changed) {
            out.append(z, before);
            out.append(z, after);
            std::copy(after, after + channels, before);
        }
    }
    if (out.empty() && any) {
        out.append(firstDepth, before); // a constant product
    }
}

} // namespace

double multiplyStored(const TransmittanceFunction& a, const TransmittanceFunction& b, Interpretation interpretation,
                      double chordTolerance, TransmittanceFunction& out)
{
    if (!(chordTolerance > 0.0) || !std::isfinite(chordTolerance)) {
        DSM_THROW(ValueError, "product chord tolerance is " << chordTolerance << ", expected a finite value > 0");
    }
    out.reset(std::max(a.channels(), b.channels()));
    if (a.empty() && b.empty()) {
        return 0.0;
    }
    if (interpretation == Interpretation::Discrete) {
        multiplyHeld(a, b, out);
        return 0.0;
    }
    return multiplyUnion<true>(a, b, chordTolerance, out);
}

} // namespace dsm
