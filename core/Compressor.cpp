#include "core/Compressor.h"

#include "core/Error.h"

#include <algorithm>
#include <cmath>
#include <limits>

#if defined(__GNUC__)
#define DSM_ALWAYS_INLINE __attribute__((always_inline))
#else
#define DSM_ALWAYS_INLINE
#endif

namespace dsm {

namespace {

float identity(float v) { return v; }

// out.append(z, v) for an output of C channels, reading only v[0 .. C - 1].
template <int C> void appendNode(VisibilityFunction& out, float z, const float* v)
{
    if constexpr (C == 1) {
        out.appendUniform(z, v[0]);
    } else {
        out.append(z, v);
    }
}

// The slope-range algorithm (Compressor.h), keeping within eps of the input before the
// emitted values are rounded by quantize; each origin is the rounded value, as stored.
//
// Returns the error the output has, maxAbsDifference(input, out), measured on the way: both
// functions are linear between input depths (the output's depths are a subset of them), so
// the error is the largest difference at an input depth, before or after a step there. Each
// input depth is measured once its output is final: a depth inside a segment when the
// segment's end is emitted, an origin's depth when the compressor leaves it (a step there
// may add a node). The arithmetic is maxAbsDifference's, so the number is the same; a
// negative result (depths out of order: the input is not valid) asks for the general measure.
template <int C>
double compressContinuous(const PixelNodes& input, double eps, float (*quantize)(float), VisibilityFunction& out)
{
    constexpr int channels = C;
    const std::size_t n = input.count;
    out.reset(channels);
    if (n == 0) {
        return 0.0;
    }
    // Raw arrays and a constant channel count keep the window in registers.
    const float* depth = input.depths;
    const float* values = input.values;
    auto valueAt = [values](std::size_t i, int c) { return values[i * C + static_cast<std::size_t>(c)]; };

    // The origin: the last emitted node. Its value is on the output, which may differ from the
    // input by up to eps (plus the rounding).
    double zo = depth[0];
    double vo[MAX_CHANNELS];
    float first[MAX_CHANNELS];
    for (int c = 0; c < channels; ++c) {
        first[c] = quantize(valueAt(0, c));
        vo[c] = first[c];
    }
    appendNode<C>(out, depth[0], first);

    double lo[MAX_CHANNELS] = {}, hi[MAX_CHANNELS] = {};
    bool haveWindow = false;
    std::size_t accepted = 0; // last input node inside the current window

    auto lastAtDepth = [&](std::size_t j) {
        while (j + 1 < n && depth[j + 1] == depth[j]) {
            ++j;
        }
        return j;
    };

    // The error measure. originFirst: the first input node at the origin's depth.
    double worst = 0.0;
    bool ordered = true;
    std::size_t originFirst = 0;
    auto account = [&worst](double d) { worst = std::max(worst, std::isnan(d) ? INFINITY : d); };
    for (int c = 0; c < channels; ++c) { // the first depth, before any step there
        account(std::abs(double(valueAt(0, c)) - vo[c]));
    }
    // The origin's depth, after its last output node (vo): the value after the input's step.
    auto leaveOrigin = [&]() {
        const std::size_t last = lastAtDepth(originFirst);
        for (int c = 0; c < channels; ++c) {
            account(std::abs(double(valueAt(last, c)) - vo[c]));
        }
        return last + 1;
    };

    // Emits the end of the current window at node `accepted`, on the line of slope `slope`.
    // Inlined, so that the window and the origin it shares with the loop stay in registers
    // (called out of line, they lived in memory, reloaded and stored at every node).
    auto emit = [&](const double* slope) DSM_ALWAYS_INLINE {
        const double z = depth[accepted];
        float v[MAX_CHANNELS];
        for (int c = 0; c < channels; ++c) {
            const double target = valueAt(accepted, c);
            double value = vo[c] + slope[c] * (z - zo);
            // The line is within eps of the target by construction; clamping only removes
            // rounding (and makes eps = 0 exact).
            value = std::clamp(value, std::max(target - eps, 0.0), std::min(target + eps, 1.0));
            v[c] = quantize(static_cast<float>(value));
        }
        // The input depths the new segment spans, strictly inside it, against its line (vo
        // is the value of the origin's last output node).
        std::size_t i = leaveOrigin();
        std::size_t endFirst = accepted;
        while (endFirst > 0 && depth[endFirst - 1] == depth[accepted]) {
            --endFirst;
        }
        const double z0 = zo, span = z - zo;
        while (i < endFirst) {
            const float zi = depth[i];
            std::size_t e = i + 1;
            while (e < endFirst && depth[e] == zi) {
                ++e;
            }
            ordered = ordered && zi > z0 && zi < z;
            const double t = (static_cast<double>(zi) - z0) / span;
            for (int c = 0; c < channels; ++c) {
                const double a = vo[c];
                const double line = t == 0.0 ? a : a + t * (double(v[c]) - a);
                account(std::abs(double(valueAt(i, c)) - line));
                account(std::abs(double(valueAt(e - 1, c)) - line));
            }
            i = e;
        }
        // The segment's end, before any step there.
        for (int c = 0; c < channels; ++c) {
            account(std::abs(double(valueAt(endFirst, c)) - double(v[c])));
            vo[c] = v[c];
        }
        appendNode<C>(out, depth[accepted], v);
        zo = z;
        originFirst = endFirst;
        haveWindow = false;
    };

    std::size_t j = 1;
    while (j < n) {
        const double z = depth[j];
        if (z == zo) {
            // Nodes at the origin's depth: only the last one (the value after the step)
            // matters. Keep the step if it is taller than eps.
            const std::size_t r = lastAtDepth(j);
            bool within = true;
            for (int c = 0; c < channels; ++c) {
                within = within && std::abs(valueAt(r, c) - vo[c]) <= eps;
            }
            if (!within) {
                // Channels that step by more than eps take the exact value after the step;
                // the others keep the origin's value, so no channel rises.
                float v[MAX_CHANNELS];
                for (int c = 0; c < channels; ++c) {
                    const double after = valueAt(r, c);
                    vo[c] = std::abs(after - vo[c]) <= eps ? vo[c] : quantize(static_cast<float>(std::min(after, vo[c])));
                    v[c] = static_cast<float>(vo[c]);
                }
                appendNode<C>(out, depth[r], v);
            }
            j = r + 1;
            continue;
        }
        const double dz = z - zo;
        double newLo[MAX_CHANNELS], newHi[MAX_CHANNELS];
        bool empty = false;
        for (int c = 0; c < channels; ++c) {
            // The target range at node j, kept inside [0, 1] so that the line never leaves
            // it (clamping the emitted value afterwards would bend the whole segment).
            const double v = valueAt(j, c);
            const double l = (std::max(v - eps, 0.0) - vo[c]) / dz;
            const double h = std::min((std::min(v + eps, 1.0) - vo[c]) / dz, 0.0); // never rising
            newLo[c] = haveWindow ? std::max(lo[c], l) : l;
            newHi[c] = haveWindow ? std::min(hi[c], h) : std::max(h, l);
            empty = empty || newLo[c] > newHi[c];
        }
        if (empty) { // haveWindow is true here: a first node always fits
            double mid[MAX_CHANNELS];
            for (int c = 0; c < channels; ++c) {
                mid[c] = 0.5 * (lo[c] + hi[c]);
            }
            emit(mid);
            continue; // node j again, from the new origin
        }
        std::copy(newLo, newLo + channels, lo);
        std::copy(newHi, newHi + channels, hi);
        haveWindow = true;
        accepted = j;
        ++j;
    }
    if (haveWindow) {
        // The last node: end exactly on the input when that line is admissible, since the
        // value after the last node holds for every depth behind it.
        double slope[MAX_CHANNELS];
        const double dz = depth[accepted] - zo;
        for (int c = 0; c < channels; ++c) {
            const double exact = (valueAt(accepted, c) - vo[c]) / dz;
            slope[c] = exact >= lo[c] && exact <= hi[c] ? exact : 0.5 * (lo[c] + hi[c]);
        }
        emit(slope);
    }
    leaveOrigin();
    return ordered ? worst : -1.0;
}

// The staircase for discrete readers (Compressor.h). A stair starts at depth zs and records
// the range [lo, hi] of the input from zs up to the current depth; it holds the middle.
void compressDiscrete(const VisibilityFunction& input, double eps, float (*quantize)(float), VisibilityFunction& out)
{
    const int channels = input.channels();
    const std::size_t n = input.size();
    out.reset(channels);
    if (n == 0) {
        return;
    }
    const double range = 2.0 * eps; // the most one stair may cover
    double zs = input.depth(0);
    double lo[MAX_CHANNELS], hi[MAX_CHANNELS];
    auto startStair = [&](double z, const double* v) {
        zs = z;
        std::copy(v, v + channels, lo);
        std::copy(v, v + channels, hi);
    };
    // Emits the stair started at zs. A stair of no length is dropped, except the first one:
    // its value is what readers return before the first node.
    auto endStair = [&](double zEnd) {
        if (zEnd == zs && !out.empty()) {
            return;
        }
        float v[MAX_CHANNELS];
        bool same = !out.empty();
        for (int c = 0; c < channels; ++c) {
            v[c] = quantize(static_cast<float>(std::clamp(0.5 * (lo[c] + hi[c]), 0.0, 1.0)));
            same = same && v[c] == out.value(out.size() - 1, c);
        }
        // A stair holding the value of the one before (rounding makes that common) is that
        // stair continued: each is within epsilon of the input under the same value.
        if (!same) {
            out.append(static_cast<float>(zs), v);
        }
    };
    auto include = [&](const double* v) {
        for (int c = 0; c < channels; ++c) {
            lo[c] = std::min(lo[c], v[c]);
            hi[c] = std::max(hi[c], v[c]);
        }
    };
    auto fits = [&](const double* v) {
        for (int c = 0; c < channels; ++c) {
            if (std::max(hi[c], v[c]) - std::min(lo[c], v[c]) > range) {
                return false;
            }
        }
        return true;
    };

    double vp[MAX_CHANNELS]; // the value after the previous node
    for (int c = 0; c < channels; ++c) {
        vp[c] = input.value(0, c);
    }
    // The first stair covers the value before the first node too (readers hold it there).
    startStair(input.depth(0), vp);
    double zp = input.depth(0);
    for (std::size_t i = 1; i < n; ++i) {
        const double zi = input.depth(i);
        double vi[MAX_CHANNELS];
        for (int c = 0; c < channels; ++c) {
            vi[c] = input.value(i, c);
        }
        if (zi > zp && range > 0.0) {
            // A sloped (or flat) segment from (zp, vp) to (zi, vi): while its end does not fit
            // the stair, start a new stair where the first channel leaves the range.
            while (!fits(vi)) {
                double zCross = zi;
                for (int c = 0; c < channels; ++c) {
                    const double drop = vp[c] - vi[c];
                    if (hi[c] - vi[c] > range && drop > 0.0) {
                        const double t = (vp[c] - (hi[c] - range)) / drop;
                        zCross = std::min(zCross, zp + std::max(t, 0.0) * (zi - zp));
                    }
                }
                // The stored depth is a float: round down, so the stair ends before the
                // input leaves its range; always move forward from the stair's start.
                float zf = static_cast<float>(zCross);
                if (zf > zCross) {
                    zf = std::nextafter(zf, -std::numeric_limits<float>::infinity());
                }
                if (!(zf > zs)) {
                    zf = std::nextafter(static_cast<float>(zs), std::numeric_limits<float>::infinity());
                }
                if (!(zf < zi)) {
                    break; // steeper than float depths resolve: the stair ends at zi below
                }
                double v[MAX_CHANNELS];
                const double t = (zf - zp) / (zi - zp);
                for (int c = 0; c < channels; ++c) {
                    v[c] = vp[c] + t * (vi[c] - vp[c]);
                }
                include(v); // the input is continuous at zf: the stair reaches v from above
                endStair(zf);
                startStair(zf, v);
            }
        }
        if (!fits(vi)) {
            // A step (or a segment that cannot be split): the stair ends here. A sloped
            // segment's end still counts in its range, since the stair holds up to zi.
            if (zi > zp) {
                include(vi);
            }
            endStair(zi);
            startStair(zi, vi);
        } else {
            include(vi);
        }
        zp = zi;
        std::copy(vi, vi + channels, vp);
    }
    endStair(std::numeric_limits<double>::infinity());
}

} // namespace

VisibilityFunction compress(const VisibilityFunction& input, float epsilon)
{
    CompressionOptions options;
    options.epsilon = epsilon;
    return compress(input, options);
}

VisibilityFunction compress(const VisibilityFunction& input, const CompressionOptions& options)
{
    VisibilityFunction out(input.channels());
    compress(input, options, out);
    return out;
}

namespace {

// compress() of nodes, with the function holding them if there is one (the discrete
// staircase and the general error measure read functions).
double compressNodes(const PixelNodes& input, const VisibilityFunction* function, const CompressionOptions& options,
                     VisibilityFunction& out)
{
    const float epsilon = options.epsilon;
    if (!(epsilon >= 0.0f) || !std::isfinite(epsilon)) {
        DSM_THROW(ValueError, "compression tolerance is " << epsilon << ", expected a finite value >= 0");
    }
    if (!(options.quantizationError >= 0.0f && options.quantizationError <= epsilon)) {
        DSM_THROW(ValueError, "the stored values round by up to " << options.quantizationError
                                                                  << ", more than the compression tolerance "
                                                                  << epsilon << ": the map could not be within it");
    }
    // Keep within what the rounding leaves of epsilon, so the stored values are within it.
    const double eps = static_cast<double>(epsilon) - options.quantizationError;
    float (*quantize)(float) = options.quantize ? options.quantize : identity;
    // Where a function is needed, nodes held elsewhere are copied into one the thread keeps
    // (no allocation per pixel once it is warm).
    thread_local VisibilityFunction copy;
    auto asFunction = [&]() -> const VisibilityFunction& {
        if (function) {
            return *function;
        }
        input.copyTo(copy);
        return copy;
    };
    if (options.interpretation == Interpretation::Discrete) {
        // Stairs start between input depths: the general measure.
        const VisibilityFunction& f = asFunction();
        compressDiscrete(f, eps, quantize, out);
        return maxAbsDifference(f, Interpretation::Continuous, out, Interpretation::Discrete);
    }
    const double error = input.channels == 1 ? compressContinuous<1>(input, eps, quantize, out)
                                             : compressContinuous<3>(input, eps, quantize, out);
    return error >= 0.0 ? error : maxAbsDifference(asFunction(), out);
}

} // namespace

double compress(const VisibilityFunction& input, const CompressionOptions& options, VisibilityFunction& out)
{
    return compressNodes(nodesOf(input), &input, options, out);
}

double compress(const PixelNodes& input, const CompressionOptions& options, VisibilityFunction& out)
{
    return compressNodes(input, nullptr, options, out);
}

} // namespace dsm
