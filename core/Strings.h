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

/// Whether @a path ends in @a extension (given with its dot, lower case), in any case: "Fur.XML.GZ"
/// has ".gz" and ".xml.gz". Unlike lowerExtension(), a name that is nothing but the extension
/// (".ply") has it too, as the geometry readers' file-type checks have always counted it.
bool hasExtension(const std::string& path, const std::string& extension);

/// A byte count for people: "512 bytes", "1.5 KiB", "18.1 MiB", "2.05 GiB", "1.2 TiB"
/// (three significant digits, binary units).
std::string formatBytes(std::uint64_t bytes);

/// printf's @a format and arguments as a string, of any length.
std::string formatted(const char* format, ...) __attribute__((format(printf, 1, 2)));

/// The shortest decimal (6 to 9 significant digits) that reads back as the same float, as a
/// double: 0.01 for 0.01f, not 0.009999999776482582.
double shortestDecimal(float value);

} // namespace dsm
