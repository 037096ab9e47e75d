#pragma once
/// @file TileSource.h
/// @brief The file layer of the reader: opens a DTEX file, validates it, loads tiles.

#include "io/DeepTile.h"
#include "io/DtexFormat.h"
#include "io/DtexImageSet.h"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace dsm {

/// @brief Retrieves validated tiles from a DTEX file by tile coordinate.
///
/// The constructor reads and checks the header, the metadata and the whole tile table
/// against the file size and the format limits before allocating anything they size:
/// magic, version, feature flags, checksums, dimensions, matrices, table entries within
/// the data region and not overlapping, node counts consistent with the byte sizes. Each
/// loaded tile is checked in full (checksum, decompressed size, per-pixel offsets and
/// counts, sorted finite depths, values in [0, 1]) before it is returned, so the sampling
/// code never checks anything. Every failure is a FormatError naming the file, what was
/// expected, what was found and the byte offset.
///
/// Thread-safe: loadTile() may run concurrently (positioned reads, no shared file position).
///
/// @code
/// auto source = std::make_shared<TileSource>("key.dtex");
/// std::shared_ptr<const DeepTile> tile = source->loadTile(2, 1);
/// @endcode
class TileSource
{
public:
    /// @param image null: the file is one image (DTEX 1.0); else the image of an image set
    ///        (readDtexImages) to read: its bytes are read as a file of their own, and
    ///        messages name it
    /// @throw IoError if the file cannot be opened or read; FormatError if it is not a valid
    ///        DTEX file
    explicit TileSource(const std::string& path, const DtexImageEntry* image = nullptr);
    ~TileSource();
    TileSource(const TileSource&) = delete;
    TileSource& operator=(const TileSource&) = delete;

    const std::string& path() const { return mPath; }
    /// The file, and the image's name for an image of an image set: for messages.
    const std::string& label() const { return mLabel; }
    const DtexHeader& header() const { return mHeader; }
    int width() const { return static_cast<int>(mHeader.width); }
    int height() const { return static_cast<int>(mHeader.height); }
    int tileWidth() const { return static_cast<int>(mHeader.tileWidth); }
    int tileHeight() const { return static_cast<int>(mHeader.tileHeight); }
    int tilesX() const { return static_cast<int>(mHeader.tilesX); }
    int tilesY() const { return static_cast<int>(mHeader.tilesY); }
    int tileCount() const { return static_cast<int>(mHeader.tileCount); }
    int channels() const { return mHeader.channels; }

    /// The table entry of tile @a index (row-major: index = tileY * tilesX + tileX).
    const TileTableEntry& entry(int index) const { return mTable[static_cast<std::size_t>(index)]; }
    /// True if the tile stores no bytes (every pixel has V = 1).
    bool isEmpty(int index) const { return mTable[static_cast<std::size_t>(index)].empty(); }

    /// @brief Reads, checks and decodes tile (tileX, tileY). An empty tile gives a tile of
    /// empty pixels.
    /// @throw ValueError if the coordinates are outside the tile grid; FormatError if the
    ///        tile's bytes are corrupt; IoError if reading fails
    std::shared_ptr<const DeepTile> loadTile(int tileX, int tileY) const;
    /// The same, by row-major tile index.
    std::shared_ptr<const DeepTile> loadTile(int index) const;
    /// The same, also handing back in @a stored the tile's stored (possibly compressed)
    /// bytes, checked as above (empty for an empty tile): for copying a tile whole into
    /// another file (DtexWriter::writeStoredTile) after one read.
    std::shared_ptr<const DeepTile> loadTile(int index, std::vector<std::uint8_t>& stored) const;

private:
    std::shared_ptr<const DeepTile> loadTile(int tileX, int tileY, std::vector<std::uint8_t>* stored) const;
    void readHeader();
    void readTable();
    void readAt(std::uint64_t offset, std::uint8_t* out, std::size_t size, const char* what) const;

    std::string mPath;
    std::string mLabel;
    std::uint64_t mBase = 0; // where the image starts in the file
    int mFd = -1;
    std::uint64_t mActualSize = 0;
    DtexHeader mHeader;
    std::vector<TileTableEntry> mTable;
};

} // namespace dsm
