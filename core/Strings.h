#pragma once
/// @file Strings.h
/// @brief Small text helpers every layer's messages and file-type checks share.

#include <cstdint>
#include <string>

namespace dsm {

/// @a text in ASCII lower case (file extensions, filter names: never locale-dependent).
std::string lowerCase(std::string text);

/// The extension of @a path with its dot, lower case: ".ply" for "Bunny.PLY", "" for none.
std::string lowerExtension(const std::string& path);

/// A byte count for people: "512 bytes", "1.5 KiB", "18.1 MiB", "2.05 GiB", "1.2 TiB"
/// (three significant digits, binary units).
std::string formatBytes(std::uint64_t bytes);

} // namespace dsm
