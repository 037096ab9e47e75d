#pragma once
/// @file ProductMerge.h
/// @brief The product of two transmittance functions by the interpolated union merge.

#include "core/TransmittanceFunction.h"

namespace dsm {

/// @brief T(z) = a(z) * b(z): surface times volume transmittance of one sample ray.
///
/// Walks both node lists in depth order; at each depth of either, the other function is
/// interpolated there and the values are multiplied. A depth present in both appears once
/// (per node at it: a step in each pairs up node for node), so the result has
/// |a| + |b| - (nodes at shared depths) nodes; steps in either survive. The product is exact
/// at every node and, since both are linear between nodes, within (|slope a| |slope b| dz^2/4)
/// of the true product in between. A grey and an RGB input give RGB. An empty input is 1
/// everywhere, so the result is the other input.
TransmittanceFunction multiply(const TransmittanceFunction& a, const TransmittanceFunction& b);

} // namespace dsm
