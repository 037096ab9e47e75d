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

/// multiply(a, b) into @a out, reusing its memory (a bake's sample slots); @a out must be
/// neither input.
void multiply(const TransmittanceFunction& a, const TransmittanceFunction& b, TransmittanceFunction& out);

/// @brief out = a(z) b(z) for two stored pixel functions read in @a interpretation (merging
/// maps): a function whose continuous reading is that product, for compress() to take as
/// exact, and the largest error left in it.
///
/// - Continuous: the union merge above, plus nodes inside an interval where both inputs
///   slope. There each is linear, so the product is a parabola that its chord misses by
///   max over channels of |da db| / 4 (da, db: the inputs' changes over the interval); n - 1
///   evenly spaced nodes divide that by n^2, and n is the smallest that brings it within
///   @a chordTolerance (at most 256 pieces, and none where float depths run out). Returns the
///   largest chord error left.
/// - Discrete: readers hold each node's value, so the product is a staircase with a stair
///   wherever either input has one, exact; it is returned as steps (two nodes at a depth:
///   the value before and after), and 0.
/// A grey and an RGB input give RGB; an empty input is 1 everywhere.
/// @throw ValueError if chordTolerance is not finite and > 0
double multiplyStored(const TransmittanceFunction& a, const TransmittanceFunction& b, Interpretation interpretation,
                      double chordTolerance, TransmittanceFunction& out);

} // namespace dsm
