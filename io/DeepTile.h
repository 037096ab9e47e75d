#pragma once
/// @file DeepTile.h
/// @brief A loaded tile of a deep shadow map and its per-pixel index (no file knowledge).

#include "core/TransmittanceFunction.h"

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace dsm {

/// @brief One allocation holding a tile's three arrays (pixel starts, depths, values),
/// uninitialised: the loader writes every element, and zero-filling first cost as much as
/// decoding. Large blocks come straight from the OS with their 2 MiB-aligned interior
/// advised to use transparent huge pages where the OS has them, so loading a big tile
/// takes a few page faults instead of one per 4 KiB (and random lookups fewer TLB misses).
class TileBuffer
{
public:
    /// @throw std::bad_alloc
    TileBuffer(std::size_t pixels, std::size_t nodes, int channels);

    std::uint32_t* pixelStarts() { return mWords.get(); }               ///< pixels + 1
    float* depths() { return reinterpret_cast<float*>(mWords.get() + mPixels + 1); } ///< nodes
    float* values() { return depths() + mNodes; }                       ///< nodes * channels
    std::size_t pixels() const { return mPixels; }
    std::size_t nodes() const { return mNodes; }
    int channels() const { return mChannels; }
    /// Bytes the block takes (as the cache counts it).
    std::size_t bytes() const { return mBytes; }

private:
    friend class DeepTile;
    struct Free
    {
        std::size_t bytes;
        void operator()(std::uint32_t* p) const;
    };
    std::size_t mPixels, mNodes;
    int mChannels;
    std::size_t mBytes;
    std::unique_ptr<std::uint32_t[], Free> mWords;
};

/// @brief Evaluates a pixel's function at depth @a z into out[0 .. channels-1], starting the
/// search at @a cursor (the node used last, relative to the pixel) and leaving it at the node
/// used. The same results as TransmittanceFunction::evaluate (empty: 1; before the first node:
/// the first node's values; a step returns the value after it). A NaN depth reads as "before
/// the first node". Hot path: no checks.
void evaluatePixel(const PixelNodes& pixel, double z, float* out, EvaluationCursor& cursor,
                   Interpretation interpretation);

/// @brief A rectangle of pixels, each with its visibility function, stored flat.
///
/// The tile covers pixels [x0, x0 + width) x [y0, y0 + height) of the image; boundary tiles
/// are simply smaller. Pixels are row-major inside the tile. Depths and values are float32 in
/// memory whatever the file encoding. The sampling code reaches a pixel with pixel() and
/// never sees the file; TileSource builds tiles after validating them, so nothing here
/// re-checks the data.
class DeepTile
{
public:
    /// @param pixelStarts width*height + 1 node indices: pixel p owns nodes
    ///        [pixelStarts[p], pixelStarts[p+1]); the last equals depths.size()
    /// @param values depths.size() * channels values, node-major
    /// @throw ValueError if the sizes are inconsistent (a programming error, not a file error)
    DeepTile(int x0, int y0, int width, int height, int channels, const std::vector<std::uint32_t>& pixelStarts,
             const std::vector<float>& depths, const std::vector<float>& values);
    /// The same from a filled TileBuffer it adopts (what TileSource uses: no copy).
    /// @throw ValueError if the sizes are inconsistent
    DeepTile(int x0, int y0, int width, int height, TileBuffer buffer);

    /// A tile whose pixels are all empty (visibility 1).
    static DeepTile emptyTile(int x0, int y0, int width, int height, int channels);

    int x0() const { return mX0; }
    int y0() const { return mY0; }
    int width() const { return mWidth; }
    int height() const { return mHeight; }
    int channels() const { return mChannels; }
    std::size_t nodeCount() const { return mNodes; }
    /// Memory held by the tile, as the cache counts it.
    std::size_t byteSize() const;
    /// byteSize() of a tile of @a pixels pixels and @a nodes nodes, before loading it.
    static std::size_t byteSizeFor(std::size_t pixels, std::size_t nodes, int channels);

    /// Pixel (lx, ly) in tile-local coordinates. Hot path: no bounds checks.
    PixelNodes pixel(int lx, int ly) const
    {
        const std::size_t p = static_cast<std::size_t>(ly) * static_cast<std::size_t>(mWidth) +
                              static_cast<std::size_t>(lx);
        const std::uint32_t begin = mPixelStarts[p];
        PixelNodes nodes;
        nodes.depths = mDepths + begin;
        nodes.values = mValues + static_cast<std::size_t>(begin) * static_cast<std::size_t>(mChannels);
        nodes.count = mPixelStarts[p + 1] - begin;
        nodes.channels = mChannels;
        return nodes;
    }

    /// A copy of pixel (lx, ly)'s function (tile-local coordinates, bounds-checked).
    /// @throw ValueError if the pixel is outside the tile
    VisibilityFunction function(int lx, int ly) const;

private:
    void checkSizes() const;

    int mX0, mY0, mWidth, mHeight, mChannels;
    TileBuffer mBuffer;
    const std::uint32_t* mPixelStarts; // pointers into mBuffer
    const float* mDepths;
    const float* mValues;
    std::size_t mNodes;
};

} // namespace dsm
