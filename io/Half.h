#pragma once
/// @file Half.h
/// @brief IEEE 754 binary16 ("half") conversion for float16 node values.

#include <cstdint>

namespace dsm {

/// @brief The half nearest to @a value (round to nearest, ties to even). Overflow gives
/// infinity, NaN stays NaN; subnormal halves are produced and read exactly.
std::uint16_t floatToHalf(float value);

/// The float equal to half @a bits (every half is exactly representable as a float).
float halfToFloat(std::uint16_t bits);

/// The value a float16 map stores for @a value: halfToFloat(floatToHalf(value)).
inline float quantizeToHalf(float value) { return halfToFloat(floatToHalf(value)); }

/// The most quantizeToHalf moves a value in [0, 1]: half the spacing of halves in [0.5, 1),
/// 2^-12 (about 2.4e-4). A float16 map's compression keeps this much of its tolerance back.
constexpr float HALF_ROUNDING_IN_UNIT_INTERVAL = 1.0f / 4096.0f;

} // namespace dsm
