#pragma once
/// @file ByteOrder.h
/// @brief Byte-order-independent reads and writes of little-endian fields (internal): the one
/// helper the DTEX format (io/) and the binary geometry readers (surface/) share.

#include <cstdint>
#include <cstring>
#include <vector>

namespace dsm {
namespace detail {

// Shifts rather than memcpy of the whole value, so the code is right on any host byte order.
inline void putU8(std::uint8_t* p, std::uint8_t v) { p[0] = v; }
inline void putU16(std::uint8_t* p, std::uint16_t v)
{
    p[0] = static_cast<std::uint8_t>(v);
    p[1] = static_cast<std::uint8_t>(v >> 8);
}
inline void putU32(std::uint8_t* p, std::uint32_t v)
{
    for (int i = 0; i < 4; ++i) {
        p[i] = static_cast<std::uint8_t>(v >> (8 * i));
    }
}
inline void putU64(std::uint8_t* p, std::uint64_t v)
{
    for (int i = 0; i < 8; ++i) {
        p[i] = static_cast<std::uint8_t>(v >> (8 * i));
    }
}
inline void putF32(std::uint8_t* p, float v)
{
    std::uint32_t bits;
    std::memcpy(&bits, &v, 4);
    putU32(p, bits);
}
inline void putF64(std::uint8_t* p, double v)
{
    std::uint64_t bits;
    std::memcpy(&bits, &v, 8);
    putU64(p, bits);
}

inline std::uint8_t getU8(const std::uint8_t* p) { return p[0]; }
inline std::uint16_t getU16(const std::uint8_t* p)
{
    return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
inline std::uint32_t getU32(const std::uint8_t* p)
{
    return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
           (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
inline std::uint64_t getU64(const std::uint8_t* p)
{
    return static_cast<std::uint64_t>(getU32(p)) | (static_cast<std::uint64_t>(getU32(p + 4)) << 32);
}
inline float getF32(const std::uint8_t* p)
{
    const std::uint32_t bits = getU32(p);
    float v;
    std::memcpy(&v, &bits, 4);
    return v;
}
inline double getF64(const std::uint8_t* p)
{
    const std::uint64_t bits = getU64(p);
    double v;
    std::memcpy(&v, &bits, 8);
    return v;
}

} // namespace detail
} // namespace dsm
