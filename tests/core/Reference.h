#pragma once
// Slow, obvious references and random inputs for the core property tests.

#include "core/TransmittanceFunction.h"

#include <algorithm>
#include <random>
#include <vector>

namespace dsm::test {

/// Linear scan, right-continuous at steps: the definition of V(z) in TransmittanceFunction.h.
inline double referenceValue(const TransmittanceFunction& f, double z, int c)
{
    const int cc = f.channels() == 1 ? 0 : c;
    if (f.empty()) {
        return 1.0;
    }
    if (z < f.depth(0)) {
        return f.value(0, cc);
    }
    std::size_t i = 0;
    for (std::size_t k = 0; k < f.size(); ++k) {
        if (f.depth(k) <= z) {
            i = k;
        }
    }
    if (i + 1 == f.size()) {
        return f.value(i, cc);
    }
    const double t = (z - f.depth(i)) / (static_cast<double>(f.depth(i + 1)) - f.depth(i));
    return f.value(i, cc) + t * (static_cast<double>(f.value(i + 1, cc)) - f.value(i, cc));
}

/// @brief V(z) of raw nodes by linear scan, written from the definition in docs/CORE.md and
/// docs/FORMAT.md, not from evaluateNodes: no nodes is 1 everywhere; before the first node
/// (and for a NaN z, which is at or after no node) the first node's value; otherwise node i is
/// the last one at or before z, so on a step (several nodes at z) it is the last of them and
/// the value after the step is returned. Discrete: node i's value. Continuous: linear from
/// node i to node i + 1 (whose depth is then > z), constant after the last node.
inline double referenceNodesValue(const float* depths, const float* values, std::size_t count, int channels,
                                  double z, int c, Interpretation interpretation)
{
    if (count == 0) {
        return 1.0;
    }
    std::size_t last = count; // none yet
    for (std::size_t k = 0; k < count; ++k) {
        if (static_cast<double>(depths[k]) <= z) {
            last = k;
        }
    }
    if (last == count) {
        return values[c];
    }
    const double v0 = values[last * static_cast<std::size_t>(channels) + static_cast<std::size_t>(c)];
    if (interpretation == Interpretation::Discrete || last + 1 == count) {
        return v0;
    }
    const double v1 = values[(last + 1) * static_cast<std::size_t>(channels) + static_cast<std::size_t>(c)];
    const double z0 = depths[last], z1 = depths[last + 1];
    return v0 + (z - z0) / (z1 - z0) * (v1 - v0);
}

/// The same for a function (a grey function standing for every channel).
inline double referenceValue(const TransmittanceFunction& f, double z, int c, Interpretation interpretation)
{
    return referenceNodesValue(f.depths().data(), f.valueData().data(), f.size(), f.channels(), z,
                               f.channels() == 1 ? 0 : c, interpretation);
}

/// The left limit at z by linear scan: the value before any step at z.
inline double referenceValueBefore(const TransmittanceFunction& f, double z, int c)
{
    const int cc = f.channels() == 1 ? 0 : c;
    if (f.empty()) {
        return 1.0;
    }
    std::size_t j = f.size();
    for (std::size_t k = f.size(); k-- > 0;) {
        if (f.depth(k) >= z) {
            j = k;
        }
    }
    if (j == 0) {
        return f.value(0, cc);
    }
    if (j == f.size()) {
        return f.value(j - 1, cc);
    }
    const double t = (z - f.depth(j - 1)) / (static_cast<double>(f.depth(j)) - f.depth(j - 1));
    return f.value(j - 1, cc) + t * (static_cast<double>(f.value(j, cc)) - f.value(j - 1, cc));
}

/// The discrete left limit at z by linear scan: the value of the last node strictly before z
/// (the first node's value if none).
inline double referenceDiscreteValueBefore(const TransmittanceFunction& f, double z, int c)
{
    const int cc = f.channels() == 1 ? 0 : c;
    if (f.empty()) {
        return 1.0;
    }
    double v = f.value(0, cc);
    for (std::size_t k = 0; k < f.size(); ++k) {
        if (f.depth(k) < z) {
            v = f.value(k, cc);
        }
    }
    return v;
}

/// Every depth where either function has a node, plus midpoints between consecutive ones and
/// points before the first and after the last.
inline std::vector<double> probeDepths(const std::vector<const TransmittanceFunction*>& functions)
{
    std::vector<double> depths;
    for (const TransmittanceFunction* f : functions) {
        depths.insert(depths.end(), f->depths().begin(), f->depths().end());
    }
    std::sort(depths.begin(), depths.end());
    depths.erase(std::unique(depths.begin(), depths.end()), depths.end());
    std::vector<double> probes;
    if (depths.empty()) {
        return {0.0};
    }
    probes.push_back(depths.front() - 1.0);
    for (std::size_t i = 0; i < depths.size(); ++i) {
        probes.push_back(depths[i]);
        if (i + 1 < depths.size()) {
            probes.push_back(0.5 * (depths[i] + depths[i + 1]));
        }
    }
    probes.push_back(depths.back() + 1.0);
    return probes;
}

/// A random non-increasing function in [0, 1] with steps (pairs at one depth), runs of
/// coincident depths, flat parts and slopes. Depths are on a coarse grid so that several
/// functions share depths.
inline TransmittanceFunction randomFunction(std::mt19937& rng, int channels, int maxNodes)
{
    std::uniform_int_distribution<int> count(0, maxNodes);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    std::uniform_int_distribution<int> grid(0, 64);
    const int n = count(rng);
    std::vector<float> z(static_cast<std::size_t>(n));
    for (float& d : z) {
        d = static_cast<float>(grid(rng)) * 0.25f;
    }
    std::sort(z.begin(), z.end());
    TransmittanceFunction f(channels);
    float v[3] = {1.0f, 1.0f, 1.0f};
    if (unit(rng) < 0.3) { // not every function starts at 1
        for (int c = 0; c < channels; ++c) {
            v[c] = static_cast<float>(unit(rng));
        }
    }
    for (float d : z) {
        for (int c = 0; c < channels; ++c) {
            const double kind = unit(rng);
            if (kind < 0.3) {
                // flat
            } else if (kind < 0.9) {
                v[c] = static_cast<float>(v[c] * (1.0 - 0.5 * unit(rng)));
            } else {
                v[c] = 0.0f;
            }
        }
        f.append(d, v);
    }
    return f;
}

} // namespace dsm::test
