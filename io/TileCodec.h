#pragma once
/// @file TileCodec.h
/// @brief Lossless compression of tile bytes with zlib or zstd (internal to io).

#include "io/DtexFormat.h"

#include <cstdint>
#include <vector>

namespace dsm {
namespace detail {

/// True if this build can read and write @a compression.
bool compressionSupported(TileCompression compression);

/// The level @a level 0 stands for: zlib 6, zstd 1 (io/TileCodec.cpp says why); 0 for none.
int defaultCompressionLevel(TileCompression compression);

/// @brief Compresses @a size bytes; @a level 0 means the library default.
/// @throw IoError if the library fails (out of memory)
std::vector<std::uint8_t> compressBytes(TileCompression compression, int level, const std::uint8_t* data,
                                        std::size_t size);

/// @brief Decompresses into exactly @a expectedSize bytes at @a out.
/// @return false if the stream is corrupt or does not produce exactly expectedSize bytes
bool decompressBytes(TileCompression compression, const std::uint8_t* data, std::size_t size, std::uint8_t* out,
                     std::size_t expectedSize);

} // namespace detail
} // namespace dsm
