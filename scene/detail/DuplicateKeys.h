#pragma once
/// @file DuplicateKeys.h
/// @brief JSON allows an object to repeat a key and nlohmann keeps the last; a scene file that
/// says "resolution" twice is a mistake to name, not a choice to make silently (internal).

#include <string>

namespace dsm {
namespace detail {

/// @brief Refuses @a text (valid JSON) if an object in it repeats a key, naming the key's JSON
/// path and both lines: "scene.json: map.resolution is given twice, at lines 3 and 5".
/// @throw SceneError
void refuseDuplicateKeys(const std::string& text, const std::string& path);

} // namespace detail
} // namespace dsm
