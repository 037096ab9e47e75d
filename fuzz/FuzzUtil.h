#pragma once
// The parsers under fuzzing read files: write each input to a per-process scratch file.

#include <cstdint>
#include <cstdio>
#include <string>
#include <unistd.h>

namespace dsm::fuzz {

/// Writes @a data to /tmp/dsm-fuzz-<name>-<pid><extension>; returns its path, or "" on failure.
inline std::string writeScratchFile(const char* name, const char* extension, const std::uint8_t* data,
                                    std::size_t size)
{
    const std::string path = std::string("/tmp/dsm-fuzz-") + name + "-" + std::to_string(::getpid()) + extension;
    FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) {
        return "";
    }
    const bool ok = std::fwrite(data, 1, size, f) == size;
    return std::fclose(f) == 0 && ok ? path : "";
}

} // namespace dsm::fuzz
