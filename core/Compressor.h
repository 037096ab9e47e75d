#pragma once
/// @file Compressor.h
/// @brief Lokovic-Veach compression of a visibility function with a guaranteed error bound.

#include "core/TransmittanceFunction.h"

namespace dsm {

/// @brief Removes nodes while staying within @a epsilon of the input at every depth.
///
/// The slope-range algorithm of Lokovic and Veach (2000): from an origin, keep the window of
/// slopes [lo, hi] whose line passes within epsilon of every input node so far (every channel
/// at once); when the next node would empty the window, emit a node at the previous depth on
/// the line of mid slope and restart from it. Properties, all tested:
/// - output depths are a subset of the input depths; the first node is kept exactly;
/// - |out(z) - in(z)| <= epsilon at every depth (both are linear between input depths, so
///   holding it at the nodes holds it everywhere), up to float rounding (about 1e-7);
/// - a step taller than 2 epsilon stays a step; epsilon = 0 removes only exactly collinear
///   nodes (and repeated nodes);
/// - the output does not increase with depth and stays in [0, 1] when the input does.
///
/// @param input    a function that does not increase with depth (validate() passes)
/// @param epsilon  absolute tolerance, >= 0 (3Delight's default is 0.02; 0 is lossless)
/// @throw ValueError if epsilon is negative or NaN
VisibilityFunction compress(const VisibilityFunction& input, float epsilon);

} // namespace dsm
