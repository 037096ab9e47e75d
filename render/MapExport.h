#pragma once
/// @file MapExport.h
/// @brief Deep shadow maps out to other formats: deep scanline OpenEXR, and PNG depth slices.

#include "io/DeepShadowMap.h"

#include <cstdint>
#include <string>

namespace dsm {

struct DeepExrStats
{
    std::uint64_t samples = 0;
    std::uint64_t pixels = 0;
};

/// @brief Writes @a map as a deep scanline OpenEXR (Nuke reads scanline deep, not tiled deep).
///
/// Each pixel's function becomes deep samples front to back: a segment between two depths is
/// a volume sample (Z = z_i, ZBack = z_i+1, A = 1 - V_i+1 / V_i), a step is a point sample
/// (Z = ZBack, A = 1 - V_after / V_before); in a map read discretely (a staircase) every drop
/// is a point sample at the node where it happens. Segments that block nothing are left out, and so is
/// everything behind the point where V reaches 0. Compositing the samples over one another
/// gives back 1 - V at every node depth. RGB maps write AR, AG, AB and their mean as A.
/// Written to a temporary name and renamed into place.
/// @throw IoError if writing fails; ValueError for maps over 16384 x 16384 pixels
DeepExrStats exportDeepExr(const DeepShadowMap& map, const std::string& path);

/// @brief Writes V at @a depth for every pixel, grey or RGB as the map is: a .png of @a bits
/// (8 or 16) per channel, linear (round(255 V) or round(65535 V)), or a float .exr (Y, or R,
/// G, B; the depth in its dsmSliceDepth attribute). Written to a temporary name and renamed
/// into place.
/// @throw ValueError for another extension or bit depth; IoError if writing fails
void writeSlice(const DeepShadowMap& map, double depth, const std::string& path, int bits = 8);

} // namespace dsm
