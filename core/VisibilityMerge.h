#pragma once
/// @file VisibilityMerge.h
/// @brief A pixel's visibility as the filter-weighted sum of its sample rays' transmittance.

#include "core/TransmittanceFunction.h"

#include <cstdint>
#include <vector>

namespace dsm {

/// @brief V(z) = sum_k w_k T_k(z), with the weights normalised to sum to 1.
///
/// A k-way merge of the sorted node lists through a heap of cursors, with an O(1) update of
/// the running value and slope at each node: O(N log n) for N nodes over n functions. The
/// result has one node per distinct input depth, two where some input steps there (the
/// values before and after). Sums run in double; the result is clamped to [0, 1] and made
/// non-increasing, which only removes rounding noise.
///
/// Functions with zero weight are skipped. An empty function counts as 1 everywhere. The
/// result has 3 channels if any weighted input does, else 1.
///
/// @param functions the sample functions
/// @param weights   one per function, >= 0, not all 0; normalised here
/// @throw ValueError if the sizes differ, a weight is negative or not finite, or all are 0
VisibilityFunction mergeVisibility(const std::vector<const TransmittanceFunction*>& functions,
                                   const std::vector<float>& weights);

/// Convenience overload for functions held by value.
VisibilityFunction mergeVisibility(const std::vector<TransmittanceFunction>& functions,
                                   const std::vector<float>& weights);

/// @brief mergeVisibility with reusable scratch memory: one per thread, never shared, so
/// merging pixel after pixel allocates nothing once it is warm. (The bake filters whole
/// buckets at once with BucketFilter, which gives the same functions bit for bit.)
///
/// Instead of a heap of cursors, every function contributes one sort key per distinct node
/// depth, (depth, function index); each function's keys are already in order, so the runs
/// are merged pairwise (log2 n streaming passes), then swept in order. Ties resolve as the
/// heap did (by function index), so the result is bit for bit that of mergeVisibility.
class VisibilityMerger
{
public:
    /// Merges into @a out (reusing its memory). Same contract and exceptions as
    /// mergeVisibility.
    void merge(const std::vector<const TransmittanceFunction*>& functions, const std::vector<float>& weights,
               VisibilityFunction& out);

private:
    struct Track
    {
        const TransmittanceFunction* f;
        double weight;
        std::size_t next;
        double slope[MAX_CHANNELS];
        bool sloped;
    };
    std::vector<Track> mTracks;
    std::vector<std::uint64_t> mKeys, mScratch;
    std::vector<std::size_t> mRuns, mRunsScratch;
};

} // namespace dsm
