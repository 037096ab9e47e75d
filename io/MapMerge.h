#pragma once
/// @file MapMerge.h
/// @brief Combines deep shadow maps of one light baked separately (hair and smoke on
/// different farm jobs, a character and its set) into one map, as Houdini's dsmmerge does.

#include "io/DtexFormat.h"

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

namespace dsm {

class DeepShadowMap;

/// How maps are merged.
struct MapMergeOptions
{
    /// Compression tolerance of the merged map, >= 0; negative: the largest of the inputs'.
    float epsilon = -1.0f;
    int threads = 0; ///< 0: every core
    TileCompression compression = TileCompression::Zstd;
    int compressionLevel = 0; ///< 0: the codec's default
    bool durable = true;      ///< fsync before the rename (DtexWriterSettings::durable)
    /// When set and true, the merge stops before its next tile and throws InterruptedError
    /// (no file is left).
    const std::atomic<bool>* cancel = nullptr;
    /// Refuse an input given twice, by another path or as a copy (the same bytes): a map merged
    /// with itself squares its shadow. Off only to check that square (the fuzz target).
    bool refuseRepeatedInputs = true;
    /// Which image (name or index) of each input that is an image set (`dsm pack`) to merge;
    /// a point light's and a mip-mapped map are merged whole whatever it says.
    std::string image;
};

/// What a merge did.
struct MapMergeSummary
{
    int width = 0, height = 0, channels = 1;
    Interpretation interpretation = Interpretation::Continuous;
    ValueEncoding valueEncoding = ValueEncoding::Float32;
    /// The tolerance the merged map was compressed with.
    float epsilon = 0.0f;
    /// The merged map against the product of the inputs' exact visibilities: epsilon plus
    /// every input's epsilon (each stored value is within its epsilon of its own exact V, and
    /// all values are in [0, 1]). It is what the merged file records as its epsilon.
    double errorBound = 0.0;
    /// The largest difference, measured, between the merged map and the product of the
    /// stored inputs (compression and the chord error of multiplyStored together).
    double maxError = 0.0;
    std::uint64_t inputNodes = 0;   ///< nodes of every input map together
    std::uint64_t productNodes = 0; ///< nodes of the exact products, before compression
    std::uint64_t nodes = 0;        ///< nodes of the merged map
    std::uint64_t fileBytes = 0;
    double seconds = 0.0;
    std::vector<std::string> warnings; ///< one line each (e.g. different bake filters)
    int mipLevels = 0; ///< levels rebuilt above the merged map, when an input had them
};

/// @brief Refuses maps that cannot be merged into one, naming the map and what differs:
/// fewer than two maps, another resolution, another light (world-to-light or light-to-raster
/// matrices differing by more than 1e-9 relative), or another interpretation.
/// @param names the maps' names for messages, one per map
/// @throw ValueError
void checkMergeable(const std::vector<const DeepShadowMap*>& maps, const std::vector<std::string>& names);

/// @brief Writes the merge of @a inputs to @a output: per pixel the product of their stored
/// visibility functions (multiplyStored, in the maps' interpretation; its chord error gets an
/// eighth of epsilon, or 1e-5 when epsilon is 0), compressed within the rest of epsilon.
///
/// The result is grey unless an input is RGB, float16 only if every input is, and takes the
/// first input's tile size and light metadata; it records each input and the bound in its
/// metadata ("merge", "merge_input_N"). Tiles are merged in parallel and written in order,
/// so the file is the same for any thread count. Multiplying pixel functions is exact for
/// what each map stores, but not the same as baking everything together when occluders of
/// different maps correlate inside a pixel (docs/MERGE.md).
///
/// An input given twice, by another path or as a copy (the same bytes), is refused
/// (options.refuseRepeatedInputs): a map merged with itself squares its shadow. An image set of `dsm pack` needs options.image;
/// when any input is mip-mapped, the merged map gets its levels again (io/MipMap.h).
/// @throw ValueError as checkMergeable; FormatError or IoError from reading the inputs or
///        writing the output (nothing is left at @a output); InterruptedError on cancel
MapMergeSummary mergeMaps(const std::vector<std::string>& inputs, const std::string& output,
                          const MapMergeOptions& options = {});

} // namespace dsm
