#pragma once
/// @file Example.h
/// @brief The built-in example: a procedural smoke plume, a ground, a ball and (when Debian's
/// embree-tools is installed) Embree's furBall_A hair, with a light and a camera.

#include <string>

namespace dsm {

/// Where embree-tools installs the furball hair.
inline const char* FURBALL_PATH = "/usr/share/doc/embree3/models/furBall_A.xml";

/// @brief Writes `smoke.vdb` and `scene.json` into @a folder (created if needed).
/// @param withHair include the furball if it is installed
/// @param resolution the map resolution written into the scene
/// @return the scene file's path
/// @throw IoError if the folder or a file cannot be written
std::string writeExample(const std::string& folder, bool withHair = true, int resolution = 512);

} // namespace dsm
