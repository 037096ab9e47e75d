#pragma once
/// @file Example.h
/// @brief The built-in example: a procedural smoke plume, a ground, a ball and (when Debian's
/// embree-tools is installed) Embree's furBall_A hair, with a light and a camera.

#include "core/TransmittanceFunction.h"

#include <string>

namespace dsm {

/// Where embree-tools installs the furball hair.
inline const char* FURBALL_PATH = "/usr/share/doc/embree3/models/furBall_A.xml";

/// @brief Writes `smoke.vdb` and `scene.json` into @a folder (created if needed).
/// @param withHair include the furball if it is installed
/// @param resolution the map resolution written into the scene
/// @return the scene file's path
/// @param overwrite replace a `scene.json` or `smoke.vdb` that differs from the example's (an
///        edited copy); without it such a file is refused and nothing is written
/// @throw IoError if the folder or a file cannot be written, or a file differs and
///        @a overwrite is false
std::string writeExample(const std::string& folder, bool withHair = true, int resolution = 512,
                         bool overwrite = true);

/// The demo's pixel, before and after compression.
struct DemoPixel
{
    VisibilityFunction visibility, compressed;
};

/// @brief One pixel of @a samples x @a samples sample rays: a semi-transparent card covering
/// the left half of the pixel at z = 2, a smoke slab between z = 3 and z = 5 whose density rises
/// across the pixel (marched at @a step), and an opaque wall at z = 8 covering the top row of
/// samples; merged, then compressed within @a epsilon (`dsm demo`).
DemoPixel demoPixel(int samples, float epsilon, float step);

} // namespace dsm
