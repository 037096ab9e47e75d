#include "core/TransmittanceFunction.h"

#include "core/Error.h"

#include <algorithm>
#include <cmath>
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

void TransmittanceFunction::appendUniform(float z, float value)
{
    mDepths.push_back(z);
    mValues.insert(mValues.end(), static_cast<std::size_t>(mChannels), value);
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

double maxAbsDifference(const TransmittanceFunction& a, const TransmittanceFunction& b)
{
    const int channels = std::max(a.channels(), b.channels());
    std::vector<double> depths(a.depths().begin(), a.depths().end());
    depths.insert(depths.end(), b.depths().begin(), b.depths().end());
    std::sort(depths.begin(), depths.end());
    depths.erase(std::unique(depths.begin(), depths.end()), depths.end());

    auto channelOf = [](const float* v, int channelCount, int c) { return v[channelCount == 1 ? 0 : c]; };
    double worst = 0.0;
    float va[MAX_CHANNELS], vb[MAX_CHANNELS];
    auto compare = [&]() {
        for (int c = 0; c < channels; ++c) {
            const double d = std::abs(static_cast<double>(channelOf(va, a.channels(), c)) -
                                      channelOf(vb, b.channels(), c));
            worst = std::max(worst, std::isnan(d) ? INFINITY : d);
        }
    };
    EvaluationCursor ca, cb;
    for (double z : depths) {
        a.evaluateBefore(z, va);
        b.evaluateBefore(z, vb);
        compare();
        a.evaluate(z, va, ca);
        b.evaluate(z, vb, cb);
        compare();
    }
    if (depths.empty()) { // both empty: both 1 everywhere
        return 0.0;
    }
    return worst;
}

} // namespace dsm
