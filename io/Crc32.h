#pragma once
/// @file Crc32.h
/// @brief CRC-32 (ISO-HDLC, polynomial 0xEDB88320, as zlib and PNG) of tile and header bytes.

#include <cstddef>
#include <cstdint>

namespace dsm {

/// The CRC-32 of @a size bytes at @a data, continuing from @a crc (0 to start).
/// crc32("123456789") == 0xCBF43926.
std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t crc = 0);

} // namespace dsm
