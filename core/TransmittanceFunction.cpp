#include "core/TransmittanceFunction.h"

#include "core/Error.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <ostream>
#include <sstream>

namespace dsm {

const char* toString(Interpretation interpretation)
{
    return interpretation == Interpretation::Continuous ? "continuous" : "discrete";
}

TransmittanceFunction::TransmittanceFunction(int channels) : mChannels(channels)
{
    if (channels != 1 && channels != 3) {
        DSM_THROW(ValueError, "a transmittance function has 1 or 3 channels, not " << channels);
    }
}

void TransmittanceFunction::reserve(std::size_t nodes)
{
    mDepths.reserve(nodes);
    mValues.reserve(nodes * mChannels);
}

void TransmittanceFunction::clear()
{
    mDepths.clear();
    mValues.clear();
}

void TransmittanceFunction::reset(int channels)
{
    if (channels != 1 && channels != 3) {
        DSM_THROW(ValueError, "a transmittance function has 1 or 3 channels, not " << channels);
    }
    mChannels = channels;
    clear();
}

void TransmittanceFunction::popBack()
{
    mDepths.pop_back();
    mValues.resize(mValues.size() - mChannels);
}

void TransmittanceFunction::setValues(std::size_t i, const float* values)
{
    std::copy(values, values + mChannels, mValues.begin() + static_cast<std::ptrdiff_t>(i * mChannels));
}

namespace {

// The last node with depth <= z, given depths[0] <= z: exponential search outward from the
// hint, then bisection inside the bracket. O(1) for coherent lookups, O(log n) at worst.
std::size_t findNode(const float* depths, std::size_t n, double z, std::size_t hint)
{
    std::size_t lo = std::min(hint, n - 1);
    std::size_t hi;
    if (depths[lo] <= z) {
        std::size_t step = 1;
        hi = lo + 1;
        while (hi < n && depths[hi] <= z) {
            lo = hi;
            hi = std::min(n, hi + step);
            step *= 2;
        }
    } else {
        std::size_t step = 1;
        hi = lo;
        while (true) { // depths[0] <= z: stops at 0 at the latest
            const std::size_t next = hi > step ? hi - step : 0;
            if (depths[next] <= z) {
                lo = next;
                break;
            }
            hi = next;
            step *= 2;
        }
    }
    // Invariant: depth(lo) <= z, and hi == n or depth(hi) > z.
    while (hi - lo > 1) {
        const std::size_t mid = lo + (hi - lo) / 2;
        if (depths[mid] <= z) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

} // namespace

std::size_t TransmittanceFunction::findSegment(double z, EvaluationCursor& cursor) const
{
    const std::size_t n = mDepths.size();
    if (n == 0 || !(z >= mDepths[0])) { // NaN reads as "before the first node", never loops
        return n;
    }
    cursor.node = findNode(mDepths.data(), n, z, cursor.node);
    return cursor.node;
}

void evaluateNodes(const float* depths, const float* values, std::size_t n, int channels, double z, float* out,
                   EvaluationCursor& cursor, Interpretation interpretation)
{
    if (n == 0) {
        std::fill(out, out + channels, 1.0f);
        return;
    }
    if (!(z >= depths[0])) { // before the first node (or NaN)
        std::copy(values, values + channels, out);
        return;
    }
    const std::size_t i = findNode(depths, n, z, cursor.node);
    cursor.node = i;
    const float* a = values + i * channels;
    if (i + 1 == n || interpretation == Interpretation::Discrete) {
        std::copy(a, a + channels, out);
        return;
    }
    const double z0 = depths[i];
    const double z1 = depths[i + 1]; // > z >= z0, so z1 > z0: no division by zero
    const double t = (z - z0) / (z1 - z0);
    const float* b = a + channels;
    for (int c = 0; c < channels; ++c) {
        out[c] = static_cast<float>(a[c] + t * (static_cast<double>(b[c]) - a[c]));
    }
}

void TransmittanceFunction::evaluate(double z, float* out, EvaluationCursor& cursor,
                                     Interpretation interpretation) const
{
    evaluateNodes(mDepths.data(), mValues.data(), mDepths.size(), mChannels, z, out, cursor, interpretation);
}

float TransmittanceFunction::evaluate(double z, int channel, Interpretation interpretation) const
{
    float out[MAX_CHANNELS];
    EvaluationCursor cursor;
    cursor.node = mDepths.size() / 2;
    evaluate(z, out, cursor, interpretation);
    return out[channel];
}

void TransmittanceFunction::evaluateBefore(double z, float* out) const
{
    const std::size_t n = mDepths.size();
    if (n == 0) {
        std::fill(out, out + mChannels, 1.0f);
        return;
    }
    // First node at depth >= z: the left limit at z lies on the segment ending there.
    const auto it = std::lower_bound(mDepths.begin(), mDepths.end(), z,
                                     [](float a, double b) { return a < b; });
    const std::size_t j = static_cast<std::size_t>(it - mDepths.begin());
    if (j == 0) {
        std::copy(values(0), values(0) + mChannels, out);
        return;
    }
    if (j == n) {
        std::copy(values(n - 1), values(n - 1) + mChannels, out);
        return;
    }
    const double z0 = mDepths[j - 1];
    const double z1 = mDepths[j];
    const double t = (z - z0) / (z1 - z0); // z1 >= z > z0
    for (int c = 0; c < mChannels; ++c) {
        const double a = value(j - 1, c);
        out[c] = static_cast<float>(a + t * (value(j, c) - a));
    }
}

void TransmittanceFunction::validate(float slack) const
{
    for (std::size_t i = 0; i < mDepths.size(); ++i) {
        if (!std::isfinite(mDepths[i])) {
            DSM_THROW(ValueError, "node " << i << " has depth " << mDepths[i] << ", expected a finite number");
        }
        if (i > 0 && mDepths[i] < mDepths[i - 1]) {
            DSM_THROW(ValueError, "node " << i << " has depth " << mDepths[i] << " before node " << i - 1
                                          << " at " << mDepths[i - 1] << ": depths must not decrease");
        }
        for (int c = 0; c < mChannels; ++c) {
            const float v = value(i, c);
            if (!(v >= 0.0f && v <= 1.0f)) {
                DSM_THROW(ValueError, "node " << i << " channel " << c << " has value " << v
                                              << ", expected a value in [0, 1]");
            }
            if (i > 0 && v > value(i - 1, c) + slack) {
                DSM_THROW(ValueError, "node " << i << " channel " << c << " rises from " << value(i - 1, c)
                                              << " to " << v << ": transmittance must not increase with depth");
            }
        }
    }
}

std::string TransmittanceFunction::toString() const
{
    std::ostringstream os;
    os.precision(9);
    os << "TransmittanceFunction(" << mChannels << " channel" << (mChannels > 1 ? "s" : "") << ", "
       << size() << " nodes)";
    for (std::size_t i = 0; i < size(); ++i) {
        os << "\n  z " << mDepths[i] << ":";
        for (int c = 0; c < mChannels; ++c) {
            os << ' ' << value(i, c);
        }
    }
    return os.str();
}

bool TransmittanceFunction::operator==(const TransmittanceFunction& other) const
{
    return mChannels == other.mChannels && mDepths == other.mDepths && mValues == other.mValues;
}

std::ostream& operator<<(std::ostream& os, const TransmittanceFunction& function)
{
    return os << function.toString();
}

namespace {

// Walks one function's nodes in depth order for maxAbsDifference: at each depth of the walk
// it gives the left limit (the value the function approaches from smaller depths) and the
// value at the depth (after any step there), in the function's interpretation.
class OrderedReader
{
public:
    OrderedReader(const TransmittanceFunction& f, Interpretation interpretation)
        : mF(f), mDiscrete(interpretation == Interpretation::Discrete)
    {
    }
    bool done() const { return mNext == mF.size(); }
    double nextDepth() const { return mF.depth(mNext); }

    // Both limits at z (not below the previous call's z) in channels [0, channels), and moves
    // past z's nodes.
    void read(double z, int channels, double* before, double* at)
    {
        const std::size_t n = mF.size();
        const std::size_t k = mNext; // the first node at depth >= z
        std::size_t end = k;         // past the nodes at z
        while (end < n && mF.depth(end) == z) {
            ++end;
        }
        mNext = end;
        const int fc = mF.channels();
        if (n == 0) {
            std::fill(before, before + channels, 1.0);
            std::fill(at, at + channels, 1.0);
            return;
        }
        // The left limit: held from node k - 1, or arriving at node k (continuous).
        const float* held = mF.values(k == 0 ? 0 : k - 1);
        const float* next = k < n ? mF.values(k) : held;
        double t = 0.0; // how far from node k - 1 towards node k
        if (k == 0 || (!mDiscrete && k < n && mF.depth(k) == z)) {
            held = next;
        } else if (!mDiscrete && k < n) {
            const double z0 = mF.depth(k - 1), z1 = mF.depth(k);
            t = (z - z0) / (z1 - z0);
        }
        const float* after = end > k ? mF.values(end - 1) : nullptr;
        for (int c = 0; c < channels; ++c) {
            const int cc = fc == 1 ? 0 : c;
            const double a = held[cc];
            before[c] = t == 0.0 ? a : a + t * (double(next[cc]) - a);
            at[c] = after ? double(after[cc]) : before[c];
        }
    }

private:
    const TransmittanceFunction& mF;
    bool mDiscrete;
    std::size_t mNext = 0; // the first node not yet passed
};

} // namespace

double maxAbsDifference(const TransmittanceFunction& a, Interpretation ia, const TransmittanceFunction& b,
                        Interpretation ib)
{
    // Between consecutive depths of either function, each side is linear or constant, so the
    // difference is linear there and its largest value is at an end: checking both limits at
    // every node depth of both is exact.
    const int channels = std::max(a.channels(), b.channels());
    OrderedReader ra(a, ia), rb(b, ib);
    double worst = 0.0;
    while (!ra.done() || !rb.done()) {
        const double z = ra.done() ? rb.nextDepth() : rb.done() ? ra.nextDepth() : std::min(ra.nextDepth(), rb.nextDepth());
        if (std::isnan(z)) {
            return INFINITY; // not a function of depth: as different as can be (and no walk past it)
        }
        double a0[MAX_CHANNELS], a1[MAX_CHANNELS], b0[MAX_CHANNELS], b1[MAX_CHANNELS];
        ra.read(z, channels, a0, a1);
        rb.read(z, channels, b0, b1);
        for (int c = 0; c < channels; ++c) {
            for (const double d : {std::abs(a0[c] - b0[c]), std::abs(a1[c] - b1[c])}) {
                worst = std::max(worst, std::isnan(d) ? INFINITY : d);
            }
        }
    }
    return worst;
}

double maxAbsDifference(const TransmittanceFunction& a, const TransmittanceFunction& b)
{
    return maxAbsDifference(a, Interpretation::Continuous, b, Interpretation::Continuous);
}

TransmittanceFunction PixelNodes::toFunction() const
{
    TransmittanceFunction f(channels);
    copyTo(f);
    return f;
}

void PixelNodes::copyTo(TransmittanceFunction& f) const
{
    f.reset(channels);
    f.resize(count);
    std::copy(depths, depths + count, f.mutableDepths());
    std::copy(values, values + static_cast<std::size_t>(count) * static_cast<std::size_t>(channels), f.mutableValues());
}

PixelNodes nodesOf(const TransmittanceFunction& f)
{
    if (f.size() > std::numeric_limits<std::uint32_t>::max()) {
        DSM_THROW(ValueError, "a function of " << f.size() << " nodes; a pixel holds fewer than 2^32");
    }
    return {f.depths().data(), f.valueData().data(), static_cast<std::uint32_t>(f.size()), f.channels()};
}

} // namespace dsm
