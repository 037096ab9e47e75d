#pragma once
/// @file Compressor.h
/// @brief Lokovic-Veach compression of a visibility function with a guaranteed error bound,
/// in the interpretation the map is read in, and for the values the file stores.

#include "core/TransmittanceFunction.h"

namespace dsm {

/// How a function is compressed: its tolerance, how readers will interpolate it, and how the
/// file rounds its values.
struct CompressionOptions
{
    /// Absolute tolerance, >= 0 (RenderMan's default is 0.01, 3Delight's 0.02).
    float epsilon = 0.0f;
    /// The reading the bound is kept for (the map's interpretation).
    Interpretation interpretation = Interpretation::Continuous;
    /// Rounds a value to what the file stores (e.g. to the nearest float16), or null for
    /// float32. Must be monotone and idempotent.
    float (*quantize)(float) = nullptr;
    /// The most @c quantize moves a value in [0, 1] (2^-12 for float16). The compressor keeps
    /// within epsilon - quantizationError before rounding, so the stored values are within
    /// epsilon; it must not exceed epsilon.
    float quantizationError = 0.0f;
};

/// @brief Removes nodes while staying within @a epsilon of the input at every depth, as
/// readers of a continuous map see it (CompressionOptions{epsilon}).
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
/// @param epsilon  absolute tolerance, >= 0 (0 is lossless)
/// @throw ValueError if epsilon is negative or NaN
VisibilityFunction compress(const VisibilityFunction& input, float epsilon);

/// @brief Compresses @a input (read as continuous: it is the exact visibility) into the
/// function a map of @a options.interpretation stores, within options.epsilon of the input
/// at every depth as that map's readers evaluate it, with the stored (quantised) values.
///
/// - Continuous: the slope-range algorithm above.
/// - Discrete (readers hold each node's value until the next node): a staircase. A stair
///   starts at a depth and holds the middle of the range the input covers until the next
///   stair, so a stair may cover a range of at most 2 epsilon; where the input's range since
///   the stair's start would exceed that, a new stair starts. Steps of the input start a
///   stair at their exact depth. Inside a sloped segment the new stair's depth is where the
///   segment leaves the range, which need not be an input depth (a line dropping by D needs
///   about D / (2 epsilon) stairs). With epsilon = 0 (or equal to the quantisation error) no
///   depths are added: every input node is kept and a sloped segment is held at its middle,
///   so the error is half the largest drop between neighbouring nodes (measure it with
///   maxAbsDifference).
///
/// @throw ValueError if epsilon is negative or NaN, or quantizationError is negative or
///        larger than epsilon
VisibilityFunction compress(const VisibilityFunction& input, const CompressionOptions& options);

/// @brief compress(input, options) into @a out, reusing its memory (the bake compresses every
/// pixel through one per thread), returning the error the result has:
/// maxAbsDifference(input, Interpretation::Continuous, out, options.interpretation), exactly.
///
/// For a continuous map it is measured inside the compressor, on the input's own depths
/// (where the output's are), as each segment is emitted, over the nodes the compressor has
/// just read; for a discrete map by maxAbsDifference, since stairs start between input depths.
/// @throw as compress(input, options)
double compress(const VisibilityFunction& input, const CompressionOptions& options, VisibilityFunction& out);

/// compress(input, options, out) of nodes stored elsewhere (a BucketFilter's pixels).
double compress(const PixelNodes& input, const CompressionOptions& options, VisibilityFunction& out);

} // namespace dsm
