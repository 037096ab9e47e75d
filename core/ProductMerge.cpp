#include "core/ProductMerge.h"

#include <algorithm>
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

private:
    const TransmittanceFunction& mF;
    std::size_t mI = 0;
};

} // namespace

TransmittanceFunction multiply(const TransmittanceFunction& a, const TransmittanceFunction& b)
{
    const int channels = std::max(a.channels(), b.channels());
    if (a.empty() || b.empty()) {
        const TransmittanceFunction& other = a.empty() ? b : a;
        if (other.channels() == channels) {
            return other;
        }
        TransmittanceFunction widened(channels);
        widened.reserve(other.size());
        for (std::size_t i = 0; i < other.size(); ++i) {
            widened.appendUniform(other.depth(i), other.value(i));
        }
        return widened;
    }

    TransmittanceFunction result(channels);
    result.reserve(a.size() + b.size());
    MergeCursor ca(a), cb(b);
    float values[MAX_CHANNELS];
    while (true) {
        const float z = std::min(ca.nextDepth(), cb.nextDepth());
        if (z == std::numeric_limits<float>::infinity()) {
            break;
        }
        const std::size_t na = ca.countAt(z), nb = cb.countAt(z);
        // Steps in both inputs at one depth pair up node for node: max(na, nb) nodes.
        const std::size_t count = std::max(na, nb);
        for (std::size_t k = 0; k < count; ++k) {
            for (int c = 0; c < channels; ++c) {
                values[c] = static_cast<float>(ca.valueAt(z, na, k, c) * cb.valueAt(z, nb, k, c));
            }
            result.append(z, values);
        }
        ca.advance(na);
        cb.advance(nb);
    }
    return result;
}

} // namespace dsm
