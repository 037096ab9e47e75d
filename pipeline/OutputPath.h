#pragma once
/// @file OutputPath.h
/// @brief An output checked before any work, so that a long bake or render never fails at
/// its end for a name, a folder or a disk it could have been told about at its start.

#include <filesystem>
#include <initializer_list>
#include <string>

namespace dsm {

/// @brief Checks that @a path can be written: its extension is one of @a extensions (".dtex";
/// any case), its folder exists, it is not a folder, and a file can be created beside it (as
/// the output's temporary will be: a read-only folder or file system fails here).
/// @param what the kind of file, for the message ("maps", "slices")
/// @param option how the caller names the path in messages ("-o" on the command line)
/// @throw ArgumentError for another extension ("-o out.txt: maps are written as .dtex files");
///        IoError for the rest
void checkOutputPath(const std::string& path, std::initializer_list<const char*> extensions, const char* what,
                     const char* option = "-o");

/// The folder @a path is written into ("." for a bare name).
std::filesystem::path outputFolder(const std::string& path);

} // namespace dsm
