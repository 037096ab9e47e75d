#include "core/Compressor.h"

#include "core/Error.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace dsm {

VisibilityFunction compress(const VisibilityFunction& input, float epsilon)
{
    if (!(epsilon >= 0.0f) || !std::isfinite(epsilon)) {
        DSM_THROW(ValueError, "compression tolerance is " << epsilon << ", expected a finite value >= 0");
    }
    const int channels = input.channels();
    const std::size_t n = input.size();
    VisibilityFunction out(channels);
    if (n == 0) {
        return out;
    }
    const double eps = epsilon;

    // The origin: the last emitted node. Its value is on the output, which may differ from the
    // input by up to eps.
    double zo = input.depth(0);
    double vo[MAX_CHANNELS];
    for (int c = 0; c < channels; ++c) {
        vo[c] = input.value(0, c);
    }
    out.append(input.depth(0), input.values(0));

    double lo[MAX_CHANNELS], hi[MAX_CHANNELS];
    bool haveWindow = false;
    std::size_t accepted = 0; // last input node inside the current window

    auto lastAtDepth = [&](std::size_t j) {
        while (j + 1 < n && input.depth(j + 1) == input.depth(j)) {
            ++j;
        }
        return j;
    };
    // Emits the end of the current window at node `accepted`, on the line of slope `slope`.
    auto emit = [&](const double* slope) {
        const double z = input.depth(accepted);
        float v[MAX_CHANNELS];
        for (int c = 0; c < channels; ++c) {
            const double target = input.value(accepted, c);
            double value = vo[c] + slope[c] * (z - zo);
            // The line is within eps of the target by construction; clamping only removes
            // rounding (and makes eps = 0 exact).
            value = std::clamp(value, std::max(target - eps, 0.0), std::min(target + eps, 1.0));
            v[c] = static_cast<float>(value);
            vo[c] = v[c];
        }
        out.append(input.depth(accepted), v);
        zo = z;
        haveWindow = false;
    };

    std::size_t j = 1;
    while (j < n) {
        const double z = input.depth(j);
        if (z == zo) {
            // Nodes at the origin's depth: only the last one (the value after the step)
            // matters. Keep the step if it is taller than eps.
            const std::size_t r = lastAtDepth(j);
            bool within = true;
            for (int c = 0; c < channels; ++c) {
                within = within && std::abs(input.value(r, c) - vo[c]) <= eps;
            }
            if (!within) {
                // Channels that step by more than eps take the exact value after the step;
                // the others keep the origin's value, so no channel rises.
                float v[MAX_CHANNELS];
                for (int c = 0; c < channels; ++c) {
                    const double after = input.value(r, c);
                    vo[c] = std::abs(after - vo[c]) <= eps ? vo[c] : std::min(after, vo[c]);
                    v[c] = static_cast<float>(vo[c]);
                }
                out.append(input.depth(r), v);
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
            const double v = input.value(j, c);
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
        const double dz = input.depth(accepted) - zo;
        for (int c = 0; c < channels; ++c) {
            const double exact = (input.value(accepted, c) - vo[c]) / dz;
            slope[c] = exact >= lo[c] && exact <= hi[c] ? exact : 0.5 * (lo[c] + hi[c]);
        }
        emit(slope);
    }
    return out;
}

} // namespace dsm
