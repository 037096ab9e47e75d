#pragma once
/// @file InputFile.h
/// @brief Checks on a file before a loader reads it: a directory, a device, a pipe or an
/// endless stream must give one clear message, not a hang, a huge read or a parser's riddle.

#include <cstdint>
#include <limits>
#include <string>

namespace dsm {

/// @brief Checks that @a path names a regular file (symlinks followed) that can be opened for
/// reading, of at most @a maxBytes bytes; for loaders whose library opens the file itself
/// (assimp, OpenVDB, tinyxml2).
/// @return the file's size in bytes
/// @throw IoError "cannot open <what> '<path>': <reason>" (no such file, a directory, not a
///        regular file, permission denied, too large)
std::uint64_t checkInputFile(const std::string& path, const char* what,
                             std::uint64_t maxBytes = std::numeric_limits<std::uint64_t>::max());

/// @brief Reads a whole text or binary file of at most @a maxBytes bytes. Regular files and
/// pipes are taken (`dsm bake <(make-scene)`); a directory or a device is refused before it
/// is opened, and a pipe is refused as soon as it has delivered more than @a maxBytes.
/// @throw IoError as checkInputFile(), or when reading fails
std::string readInputFile(const std::string& path, const char* what, std::uint64_t maxBytes);

} // namespace dsm
