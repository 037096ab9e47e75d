#pragma once
/// @file DepthKey.h
/// @brief An order-preserving integer key for float depths, for sorting and merging them.

#include <cstdint>
#include <cstring>

namespace dsm {

/// An unsigned integer ordered as the float depth @a z is (negative depths too), with -0
/// taken as +0 so that depths equal as floats have equal keys. @a z must not be NaN.
inline std::uint32_t orderedDepthBits(float z)
{
    std::uint32_t u;
    std::memcpy(&u, &z, sizeof u);
    if (u == 0x80000000u) {
        u = 0;
    }
    return (u & 0x80000000u) ? ~u : (u | 0x80000000u);
}

} // namespace dsm
