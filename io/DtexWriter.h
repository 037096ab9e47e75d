#pragma once
/// @file DtexWriter.h
/// @brief Streams finished pixel visibility functions into a tiled DTEX file.

#include "core/Math.h"
#include "core/TransmittanceFunction.h"
#include "io/DtexFormat.h"

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

namespace dsm {

/// @brief Everything the writer needs to know before the first pixel arrives.
struct DtexWriterSettings
{
    int width = 0;  ///< image width in pixels, 1 .. 2^20
    int height = 0; ///< image height in pixels, 1 .. 2^20
    int tileWidth = 64;
    int tileHeight = 64;
    int channels = 1; ///< 1 (grey) or 3 (RGB)
    ValueEncoding valueEncoding = ValueEncoding::Float32;
    TileCompression compression = TileCompression::None;
    int compressionLevel = 0; ///< 0: the default (zlib 6, zstd 1: io/TileCodec.cpp says why)
    Matrix4 worldToLight;     ///< world -> light camera space (the light looks down +z)
    Matrix4 lightToRaster;    ///< light camera space -> raster: pixel (i, j) covers [i, i+1) x [j, j+1)
    float epsilon = 0.0f;     ///< the compression tolerance used (recorded, not applied)
    Interpretation interpretation = Interpretation::Continuous;
    DtexMetadata metadata; ///< stored in this order; "software" is added if absent
    /// @brief Only the pixels of this rectangle will be written (empty, the default: all).
    /// The others are empty (V = 1) and count as written, so a tile completes when its
    /// pixels inside have arrived, and tiles wholly outside are stored empty at once: a
    /// region bake's file streams like a whole map's.
    PixelRect region;
    /// fsync the file before renaming it into place, so a power cut leaves either the old map
    /// or the whole new one. Costs a disk flush; off for scratch output.
    bool durable = true;
    /// Testing only: leave a hole of this many bytes (sparse on Linux file systems) before
    /// the first tile, so tests can exercise offsets past 4 GiB without writing 4 GiB.
    std::uint64_t sparseGapBytes = 0;
};

/// The level a writer compresses tiles with: @a level, or for 0 the default (zlib 6, zstd 1);
/// 0 for TileCompression::None.
int compressionLevelUsed(TileCompression compression, int level);

/// @brief The bytes of a tile of @a width x @a height pixels before compression (docs/
/// FORMAT.md: header, pixel offsets, each pixel's count, depths and values), row-major
/// @a pixels. The writer stores them; the bake's estimate compresses a sample of them.
std::vector<std::uint8_t> encodeRawTile(const VisibilityFunction* pixels, std::uint32_t width, std::uint32_t height,
                                        int channels, ValueEncoding encoding);

/// @brief Writes a deep shadow map, one pixel (or bucket) at a time, in any order.
///
/// The single entry point for the baker: it tiles, encodes, compresses and checksums the
/// data and writes the headers and the table. Each tile is encoded as soon as all its pixels
/// have arrived; tiles go to disk in row-major tile order (so the file is byte-identical
/// whatever order or thread the pixels came from), and a tile completed before an earlier
/// one waits in memory until the earlier ones are written. Memory therefore holds the tiles
/// still being filled plus the completed tiles ahead of the oldest unfinished one; a bake
/// that proceeds in roughly row-major bucket order keeps that to about one row of tiles.
/// A pixel never written is empty (V = 1), but its tile is only flushed by finish(), so
/// write every pixel (an empty function costs 4 bytes) to keep memory bounded.
///
/// The file is written to a temporary name beside @a path ("<path>.partial-<pid>-<n>") and
/// renamed to @a path by finish(); a crash or an exception never leaves a partial file under
/// the final name. The destructor of an unfinished writer deletes the temporary file.
///
/// writePixel() and writeBucket() may be called concurrently from many threads; finish()
/// must not run concurrently with them.
///
/// @code
/// DtexWriterSettings s;
/// s.width = 512; s.height = 512; s.worldToLight = view; s.lightToRaster = projection;
/// DtexWriter writer("key.dtex", s);
/// for (each pixel) writer.writePixel(x, y, visibility);   // any order, any thread
/// writer.finish();                                        // header, table, rename
/// @endcode
class DtexWriter
{
public:
    /// @throw ValueError on invalid settings; IoError if the temporary file cannot be created
    DtexWriter(const std::string& path, const DtexWriterSettings& settings);
    ~DtexWriter();
    DtexWriter(const DtexWriter&) = delete;
    DtexWriter& operator=(const DtexWriter&) = delete;

    /// @brief Stores pixel (x, y)'s visibility. A grey function in an RGB map is replicated.
    /// @throw ValueError if the pixel is outside the image or written twice, the channel
    ///        count is wrong (3 into a grey map), a depth is not finite or decreases, or a
    ///        value is outside [0, 1]; IoError if writing a completed tile fails
    void writePixel(int x, int y, const VisibilityFunction& function);
    void writePixel(int x, int y, VisibilityFunction&& function);

    /// @brief Stores a bucket of w x h pixels at (x0, y0), @a functions row-major (w * h).
    /// A bucket that is exactly one tile none of whose pixels were written yet is encoded
    /// straight from @a functions (the bake's buckets are tiles): no copy, no allocation
    /// per pixel, and the caller may reuse @a functions as soon as this returns.
    /// @throw as writePixel, and ValueError if functions.size() != w * h
    void writeBucket(int x0, int y0, int w, int h, const std::vector<VisibilityFunction>& functions);

    /// @brief Stores tile @a tileIndex (row-major) as the bytes @a stored another writer with
    /// the same settings encoded (TileSource::loadTile's stored bytes), so it is copied, not encoded
    /// again: how `dsm stitch` copies the tiles one part holds whole. @a entry gives the
    /// bytes' compression, sizes, node count and checksum; its offset is assigned here.
    /// @throw ValueError if the tile is outside the grid, already (partly) written, or the
    ///        entry does not describe the bytes; IoError if writing fails
    void writeStoredTile(int tileIndex, const TileTableEntry& entry, std::vector<std::uint8_t> stored);

    /// @brief Flushes the remaining tiles, writes header and table, syncs and renames the
    /// temporary file to the destination. Calling it twice is an error.
    /// @throw IoError on any write, sync or rename failure (the temporary file is removed)
    void finish();

    const std::string& path() const { return mPath; }
    const DtexWriterSettings& settings() const { return mSettings; }

    /// Counters for logs and benchmarks.
    struct Stats
    {
        std::uint64_t tilesStored = 0;   ///< non-empty tiles written
        std::uint64_t emptyTiles = 0;    ///< tiles stored as offset 0
        std::uint64_t nodes = 0;         ///< nodes in the file
        std::uint64_t tileBytes = 0;     ///< stored tile bytes (after compression)
        std::uint64_t rawTileBytes = 0;  ///< tile bytes before compression
        std::size_t peakBufferedTiles = 0; ///< most tiles held in memory at once
    };
    Stats stats() const;

    /// The temporary files of this path that killed writers had left, removed when this
    /// writer was created (io/TemporaryFile.h).
    const std::vector<std::string>& removedStaleFiles() const { return mRemovedStale; }

private:
    struct PendingTile
    {
        std::vector<VisibilityFunction> pixels;
        std::vector<std::uint8_t> written;
        std::size_t remaining = 0;
    };
    struct EncodedTile
    {
        TileTableEntry entry;
        std::vector<std::uint8_t> bytes;
        std::uint64_t rawBytes = 0;
    };
    enum class TileState : std::uint8_t { Untouched, Filling, Encoding, Done };

    // A tile's pixel rectangle, and how many of its pixels the settings' region leaves to write.
    PixelRect tileRect(int tileIndex) const;
    std::size_t pixelsToWrite(int tileIndex) const;

    template <class Function> void store(int x, int y, Function&& function);
    void checkFunction(int x, int y, const VisibilityFunction& function) const;
    // Called with the lock held: moves the completed tile out, unlocks while encoding.
    void completeTile(std::unique_lock<std::mutex>& lock, int tileIndex);
    // Called with the lock held, for a tile in state Encoding: encodes @a pixels (the tile's
    // functions in row-major order) without the lock, then queues and flushes it.
    void encodeAndQueue(std::unique_lock<std::mutex>& lock, int tileIndex, const VisibilityFunction* pixels);
    EncodedTile encodeTile(int tileIndex, const VisibilityFunction* pixels) const;
    void flushReadyTiles();
    void writeAt(std::uint64_t offset, const std::uint8_t* data, std::size_t size);
    void failIfBroken() const;
    void removeTemporary() noexcept;

    std::string mPath;
    std::string mTempPath;
    std::vector<std::string> mRemovedStale;
    DtexWriterSettings mSettings;
    int mFd = -1;
    int mTilesX = 0;
    int mTilesY = 0;
    std::uint64_t mDataOffset = 0;
    std::uint64_t mNextOffset = 0;

    mutable std::mutex mMutex;
    std::vector<TileState> mStates;
    std::unordered_map<int, std::unique_ptr<PendingTile>> mPending;
    std::map<int, EncodedTile> mReady; // completed, waiting for earlier tiles
    std::vector<TileTableEntry> mTable;
    int mNextTile = 0; // the first tile not yet placed in the file
    std::size_t mEncodingCount = 0;
    bool mFinished = false;
    bool mBroken = false;
    std::string mBrokenReason;
    Stats mStats;
};

} // namespace dsm
