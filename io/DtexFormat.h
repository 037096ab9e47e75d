#pragma once
/// @file DtexFormat.h
/// @brief The DTEX deep shadow map file layout: constants, limits, header and tile table.
///
/// docs/FORMAT.md is the contract; this header mirrors it field by field. All multi-byte
/// fields are little-endian. Readers validate everything against the limits below before
/// allocating (see TileSource).

#include "core/Math.h"
#include "core/TransmittanceFunction.h"

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace dsm {

/// PNG-style magic: a high byte (detects 7-bit transfers), "DSM", CR LF (detects line-ending
/// conversion), Ctrl-Z (stops DOS `type`), LF (detects LF -> CRLF).
constexpr std::array<std::uint8_t, 8> DTEX_MAGIC = {0x89, 'D', 'S', 'M', 0x0D, 0x0A, 0x1A, 0x0A};

constexpr std::uint16_t DTEX_VERSION_MAJOR = 1;
constexpr std::uint16_t DTEX_VERSION_MINOR = 0;

/// Size of the fixed part of the file header; key/value metadata follows it.
constexpr std::uint32_t DTEX_FIXED_HEADER_SIZE = 360;
/// Size of one tile table entry in version 1.0 (the header stores it, so it can grow).
constexpr std::uint32_t DTEX_TABLE_ENTRY_SIZE = 48;
/// Size of a tile's header before its per-pixel offsets: node count u64, width u32, height u32.
constexpr std::uint32_t DTEX_TILE_HEADER_SIZE = 16;

/// Feature flags. Bits 0-15 are required features: a reader that does not know a set bit
/// must refuse the file. Bits 16-31 are informational and may be ignored.
constexpr std::uint32_t DTEX_FEATURE_ZLIB_TILES = 1u << 0; ///< some tile is zlib-compressed
constexpr std::uint32_t DTEX_FEATURE_ZSTD_TILES = 1u << 1; ///< some tile is zstd-compressed
constexpr std::uint32_t DTEX_REQUIRED_FEATURES_MASK = 0xffffu;
constexpr std::uint32_t DTEX_KNOWN_REQUIRED_FEATURES = DTEX_FEATURE_ZLIB_TILES | DTEX_FEATURE_ZSTD_TILES;

/// Limits a reader enforces before allocating anything (OpenEXR-style caps against hostile files).
constexpr std::uint32_t DTEX_MAX_IMAGE_SIDE = 1u << 20;
constexpr std::uint32_t DTEX_MAX_TILE_SIDE = 4096;
constexpr std::uint32_t DTEX_MAX_TILE_PIXELS = 1u << 20;
constexpr std::uint32_t DTEX_MAX_TILE_COUNT = 1u << 24;
constexpr std::uint32_t DTEX_MAX_HEADER_SIZE = 16u << 20;
constexpr std::uint32_t DTEX_MAX_METADATA_ENTRIES = 4096;
constexpr std::uint32_t DTEX_MAX_METADATA_KEY_BYTES = 1024;
constexpr std::uint32_t DTEX_MAX_METADATA_VALUE_BYTES = 1u << 20;
constexpr std::uint32_t DTEX_MAX_TABLE_ENTRY_SIZE = 1024;
/// The largest uncompressed tile (header, offsets and nodes). The writer refuses bigger
/// tiles (use smaller tiles); the reader refuses files that claim them.
constexpr std::uint64_t DTEX_MAX_TILE_BYTES = 1ull << 30;
/// A compressed tile may expand at most this much; the writer stores tiles that would
/// compress better uncompressed, so a small hostile tile cannot claim a huge buffer.
constexpr std::uint64_t DTEX_MAX_COMPRESSION_RATIO = 1024;

/// How node values are stored. Depths are always float32: they need the precision.
enum class ValueEncoding : std::uint8_t {
    Float32 = 0,
    Float16 = 1, ///< IEEE binary16; values are quantised to the nearest half when written
};

/// Lossless compression of a tile's bytes, chosen per tile.
enum class TileCompression : std::uint8_t {
    None = 0,
    Zlib = 1, ///< zlib stream (RFC 1950), as OpenEXR's ZIP
    Zstd = 2, ///< one zstd frame
};

const char* toString(ValueEncoding encoding);
const char* toString(TileCompression compression);
/// Bytes per stored value: 4 or 2.
inline std::uint32_t valueBytes(ValueEncoding encoding) { return encoding == ValueEncoding::Float16 ? 2u : 4u; }

/// Key/value metadata, in file order (bake settings, software version...).
using DtexMetadata = std::vector<std::pair<std::string, std::string>>;

/// @brief The file header: the fixed 360 bytes plus the metadata records after them.
struct DtexHeader
{
    std::uint16_t versionMajor = DTEX_VERSION_MAJOR;
    std::uint16_t versionMinor = DTEX_VERSION_MINOR;
    std::uint32_t featureFlags = 0;
    std::uint32_t headerSize = DTEX_FIXED_HEADER_SIZE; ///< fixed part + metadata records
    std::uint32_t tableEntrySize = DTEX_TABLE_ENTRY_SIZE;
    std::uint64_t fileSize = 0;    ///< the whole file, in bytes
    std::uint64_t dataSize = 0;    ///< the sum of the stored tile sizes ("the deep data alone")
    std::uint64_t tableOffset = 0; ///< where the tile table starts
    std::uint64_t dataOffset = 0;  ///< where the tile data region starts (after the table)
    std::uint32_t width = 0;
    std::uint32_t height = 0;
    std::uint32_t tileWidth = 0;
    std::uint32_t tileHeight = 0;
    std::uint32_t tilesX = 0;
    std::uint32_t tilesY = 0;
    std::uint32_t tileCount = 0;
    std::uint8_t channels = 1;
    std::uint8_t depthEncoding = 0; ///< 0: float32 (the only one in 1.0)
    ValueEncoding valueEncoding = ValueEncoding::Float32;
    Interpretation interpretation = Interpretation::Continuous;
    float epsilon = 0.0f; ///< the compression tolerance the map was baked with
    Matrix4 worldToLight;  ///< world -> light camera space (the light looks down +z)
    Matrix4 lightToRaster; ///< light camera space -> raster (pixel) coordinates
    std::uint32_t headerCrc = 0; ///< CRC-32 of the header with this field's 4 bytes skipped
    std::uint32_t tableCrc = 0;  ///< CRC-32 of the whole tile table
    DtexMetadata metadata;

    /// The value of metadata @a key, or @a fallback if absent.
    std::string metadataValue(const std::string& key, const std::string& fallback = "") const;
};

/// @brief One entry of the tile table (48 bytes in 1.0), one per tile, row-major tile order.
struct TileTableEntry
{
    std::uint32_t tileX = 0;
    std::uint32_t tileY = 0;
    std::uint64_t offset = 0;           ///< file offset of the stored bytes; 0: empty tile (V = 1)
    std::uint64_t storedSize = 0;       ///< bytes on disk
    std::uint64_t uncompressedSize = 0; ///< bytes after decompression (== storedSize if None)
    std::uint64_t nodeCount = 0;        ///< nodes in the whole tile
    std::uint32_t crc = 0;              ///< CRC-32 of the stored bytes
    TileCompression compression = TileCompression::None;

    bool empty() const { return offset == 0; }
};

/// Bytes taken by the metadata records (8 + key + value bytes each).
std::uint64_t metadataBytes(const DtexMetadata& metadata);

/// @brief The header's bytes (size DTEX_FIXED_HEADER_SIZE + metadataBytes), written as the
/// fields say, with headerCrc computed over them (the given headerCrc is ignored).
/// headerSize is written as given, so tests can craft inconsistent headers.
std::vector<std::uint8_t> encodeHeader(const DtexHeader& header);

/// Writes @a entry's DTEX_TABLE_ENTRY_SIZE bytes at @a out.
void encodeTableEntry(const TileTableEntry& entry, std::uint8_t* out);
/// Reads an entry; the compression byte is returned raw through @a compressionByte so the
/// caller can reject unknown values before converting.
TileTableEntry decodeTableEntry(const std::uint8_t* in, std::uint8_t& compressionByte);

/// The CRC-32 of a header's bytes, skipping the headerCrc field (bytes 352-355).
std::uint32_t headerChecksum(const std::uint8_t* headerBytes, std::size_t size);

/// Bytes of an uncompressed tile of @a pixels pixels holding @a nodes nodes:
/// 16 + 12 pixels + nodes (4 + channels * valueBytes). No overflow for nodes below 2^40.
inline std::uint64_t tileBytes(std::uint64_t pixels, std::uint64_t nodes, std::uint32_t channels,
                               ValueEncoding encoding)
{
    return DTEX_TILE_HEADER_SIZE + 12u * pixels + nodes * (4u + channels * valueBytes(encoding));
}

/// Field offsets of the fixed header (see docs/FORMAT.md).
namespace dtexoffset {
constexpr std::size_t MAGIC = 0;
constexpr std::size_t VERSION_MAJOR = 8;
constexpr std::size_t VERSION_MINOR = 10;
constexpr std::size_t FEATURE_FLAGS = 12;
constexpr std::size_t HEADER_SIZE = 16;
constexpr std::size_t TABLE_ENTRY_SIZE = 20;
constexpr std::size_t FILE_SIZE = 24;
constexpr std::size_t DATA_SIZE = 32;
constexpr std::size_t TABLE_OFFSET = 40;
constexpr std::size_t DATA_OFFSET = 48;
constexpr std::size_t WIDTH = 56;
constexpr std::size_t HEIGHT = 60;
constexpr std::size_t TILE_WIDTH = 64;
constexpr std::size_t TILE_HEIGHT = 68;
constexpr std::size_t TILES_X = 72;
constexpr std::size_t TILES_Y = 76;
constexpr std::size_t TILE_COUNT = 80;
constexpr std::size_t CHANNELS = 84;
constexpr std::size_t DEPTH_ENCODING = 85;
constexpr std::size_t VALUE_ENCODING = 86;
constexpr std::size_t INTERPRETATION = 87;
constexpr std::size_t EPSILON = 88;
constexpr std::size_t METADATA_COUNT = 92;
constexpr std::size_t WORLD_TO_LIGHT = 96;
constexpr std::size_t LIGHT_TO_RASTER = 224;
constexpr std::size_t HEADER_CRC = 352;
constexpr std::size_t TABLE_CRC = 356;
} // namespace dtexoffset

} // namespace dsm
