#include "io/Crc32.h"

#include <zlib.h>

namespace dsm {

std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t crc)
{
    // crc32_z takes a z_size_t, so tiles beyond 4 GiB (never written, but not assumed) work.
    return static_cast<std::uint32_t>(
        ::crc32_z(crc, static_cast<const Bytef*>(data), static_cast<z_size_t>(size)));
}

} // namespace dsm
