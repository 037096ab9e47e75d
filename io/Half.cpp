#include "io/Half.h"

#include <cstring>

namespace dsm {

std::uint16_t floatToHalf(float value)
{
    std::uint32_t f;
    std::memcpy(&f, &value, 4);
    const std::uint32_t sign = (f >> 16) & 0x8000u;
    const std::uint32_t absBits = f & 0x7fffffffu;

    if (absBits >= 0x7f800000u) { // infinity or NaN: keep NaN a (quiet) NaN
        const std::uint32_t nan = absBits > 0x7f800000u ? (0x0200u | ((absBits >> 13) & 0x3ffu)) : 0u;
        return static_cast<std::uint16_t>(sign | 0x7c00u | nan);
    }
    if (absBits >= 0x477ff000u) { // rounds to a magnitude >= 65520: overflow to infinity
        return static_cast<std::uint16_t>(sign | 0x7c00u);
    }
    if (absBits < 0x38800000u) { // below the smallest normal half (2^-14): subnormal or zero
        if (absBits < 0x33000000u) { // below half the smallest subnormal (2^-25): zero
            return static_cast<std::uint16_t>(sign);
        }
        // Shift the 24-bit significand (implicit 1 restored) into the 10-bit subnormal field.
        const std::uint32_t exponent = absBits >> 23;
        const std::uint32_t mantissa = (absBits & 0x7fffffu) | 0x800000u;
        const std::uint32_t shift = 126u - exponent; // 14 .. 24
        std::uint32_t half = mantissa >> shift;
        const std::uint32_t remainder = mantissa & ((1u << shift) - 1u);
        const std::uint32_t halfway = 1u << (shift - 1u);
        if (remainder > halfway || (remainder == halfway && (half & 1u))) {
            ++half; // may carry into the smallest normal, which is still the right encoding
        }
        return static_cast<std::uint16_t>(sign | half);
    }
    // Normal: rebias the exponent (127 -> 15) and round the mantissa from 23 to 10 bits.
    std::uint32_t half = (absBits - 0x38000000u) >> 13;
    const std::uint32_t remainder = absBits & 0x1fffu;
    if (remainder > 0x1000u || (remainder == 0x1000u && (half & 1u))) {
        ++half; // a carry into the exponent is the correct next binade
    }
    return static_cast<std::uint16_t>(sign | half);
}

float halfToFloat(std::uint16_t bits)
{
    const std::uint32_t sign = static_cast<std::uint32_t>(bits & 0x8000u) << 16;
    const std::uint32_t exponent = (bits >> 10) & 0x1fu;
    std::uint32_t mantissa = bits & 0x3ffu;
    std::uint32_t f;
    if (exponent == 0) {
        if (mantissa == 0) {
            f = sign;
        } else { // subnormal: normalise
            std::uint32_t e = 113; // 127 - 15 + 1
            while ((mantissa & 0x400u) == 0) {
                mantissa <<= 1;
                --e;
            }
            f = sign | (e << 23) | ((mantissa & 0x3ffu) << 13);
        }
    } else if (exponent == 0x1f) {
        f = sign | 0x7f800000u | (mantissa << 13);
    } else {
        f = sign | ((exponent + 112u) << 23) | (mantissa << 13);
    }
    float value;
    std::memcpy(&value, &f, 4);
    return value;
}

} // namespace dsm
