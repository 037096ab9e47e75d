#include "io/DtexFormat.h"

#include "core/ByteOrder.h"
#include "io/Crc32.h"

namespace dsm {

using namespace detail;

const char* toString(ValueEncoding encoding)
{
    return encoding == ValueEncoding::Float16 ? "float16" : "float32";
}

const char* toString(TileCompression compression)
{
    switch (compression) {
    case TileCompression::None: return "none";
    case TileCompression::Zlib: return "zlib";
    case TileCompression::Zstd: return "zstd";
    }
    return "unknown";
}

std::string DtexHeader::metadataValue(const std::string& key, const std::string& fallback) const
{
    for (const auto& kv : metadata) {
        if (kv.first == key) {
            return kv.second;
        }
    }
    return fallback;
}

std::uint64_t metadataBytes(const DtexMetadata& metadata)
{
    std::uint64_t total = 0;
    for (const auto& kv : metadata) {
        total += 8u + kv.first.size() + kv.second.size();
    }
    return total;
}

std::uint32_t headerChecksum(const std::uint8_t* headerBytes, std::size_t size)
{
    std::uint32_t crc = dsm::crc32(headerBytes, dtexoffset::HEADER_CRC);
    const std::size_t rest = dtexoffset::HEADER_CRC + 4;
    if (size > rest) {
        crc = dsm::crc32(headerBytes + rest, size - rest, crc);
    }
    return crc;
}

std::vector<std::uint8_t> encodeHeader(const DtexHeader& h)
{
    std::vector<std::uint8_t> out(DTEX_FIXED_HEADER_SIZE + metadataBytes(h.metadata), 0);
    std::uint8_t* p = out.data();
    for (std::size_t i = 0; i < DTEX_MAGIC.size(); ++i) {
        p[i] = DTEX_MAGIC[i];
    }
    putU16(p + dtexoffset::VERSION_MAJOR, h.versionMajor);
    putU16(p + dtexoffset::VERSION_MINOR, h.versionMinor);
    putU32(p + dtexoffset::FEATURE_FLAGS, h.featureFlags);
    putU32(p + dtexoffset::HEADER_SIZE, h.headerSize);
    putU32(p + dtexoffset::TABLE_ENTRY_SIZE, h.tableEntrySize);
    putU64(p + dtexoffset::FILE_SIZE, h.fileSize);
    putU64(p + dtexoffset::DATA_SIZE, h.dataSize);
    putU64(p + dtexoffset::TABLE_OFFSET, h.tableOffset);
    putU64(p + dtexoffset::DATA_OFFSET, h.dataOffset);
    putU32(p + dtexoffset::WIDTH, h.width);
    putU32(p + dtexoffset::HEIGHT, h.height);
    putU32(p + dtexoffset::TILE_WIDTH, h.tileWidth);
    putU32(p + dtexoffset::TILE_HEIGHT, h.tileHeight);
    putU32(p + dtexoffset::TILES_X, h.tilesX);
    putU32(p + dtexoffset::TILES_Y, h.tilesY);
    putU32(p + dtexoffset::TILE_COUNT, h.tileCount);
    putU8(p + dtexoffset::CHANNELS, h.channels);
    putU8(p + dtexoffset::DEPTH_ENCODING, h.depthEncoding);
    putU8(p + dtexoffset::VALUE_ENCODING, static_cast<std::uint8_t>(h.valueEncoding));
    putU8(p + dtexoffset::INTERPRETATION, h.interpretation == Interpretation::Discrete ? 1 : 0);
    putF32(p + dtexoffset::EPSILON, h.epsilon);
    putU32(p + dtexoffset::METADATA_COUNT, static_cast<std::uint32_t>(h.metadata.size()));
    for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) {
            putF64(p + dtexoffset::WORLD_TO_LIGHT + 8 * (4 * r + c), h.worldToLight.m[r][c]);
            putF64(p + dtexoffset::LIGHT_TO_RASTER + 8 * (4 * r + c), h.lightToRaster.m[r][c]);
        }
    }
    putU32(p + dtexoffset::TABLE_CRC, h.tableCrc);
    std::size_t pos = DTEX_FIXED_HEADER_SIZE;
    for (const auto& kv : h.metadata) {
        putU32(p + pos, static_cast<std::uint32_t>(kv.first.size()));
        putU32(p + pos + 4, static_cast<std::uint32_t>(kv.second.size()));
        pos += 8;
        for (char ch : kv.first) {
            p[pos++] = static_cast<std::uint8_t>(ch);
        }
        for (char ch : kv.second) {
            p[pos++] = static_cast<std::uint8_t>(ch);
        }
    }
    putU32(p + dtexoffset::HEADER_CRC, headerChecksum(p, out.size()));
    return out;
}

void encodeTableEntry(const TileTableEntry& e, std::uint8_t* out)
{
    putU32(out + 0, e.tileX);
    putU32(out + 4, e.tileY);
    putU64(out + 8, e.offset);
    putU64(out + 16, e.storedSize);
    putU64(out + 24, e.uncompressedSize);
    putU64(out + 32, e.nodeCount);
    putU32(out + 40, e.crc);
    putU8(out + 44, static_cast<std::uint8_t>(e.compression));
    out[45] = out[46] = out[47] = 0;
}

TileTableEntry decodeTableEntry(const std::uint8_t* in, std::uint8_t& compressionByte)
{
    TileTableEntry e;
    e.tileX = getU32(in + 0);
    e.tileY = getU32(in + 4);
    e.offset = getU64(in + 8);
    e.storedSize = getU64(in + 16);
    e.uncompressedSize = getU64(in + 24);
    e.nodeCount = getU64(in + 32);
    e.crc = getU32(in + 40);
    compressionByte = getU8(in + 44);
    e.compression = compressionByte <= 2 ? static_cast<TileCompression>(compressionByte) : TileCompression::None;
    return e;
}

} // namespace dsm
