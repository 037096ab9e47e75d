#pragma once
// Shared by the surface tests.

#include "core/Error.h"

#include <catch2/catch.hpp>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <unistd.h>
#include <vector>

namespace dsm::test {

/// Whether evaluating @a f throws @a E (or a subclass) with a message containing @a part; a
/// message without it fails the check and says why.
template <typename E, typename F>
bool throwsWith(F&& f, const std::string& part)
{
    try {
        f();
    } catch (const E& e) {
        if (std::string(e.what()).find(part) != std::string::npos) {
            return true;
        }
        FAIL_CHECK("message '" << e.what() << "' lacks '" << part << "'");
        return false;
    }
    return false;
}

/// A path in the test directory, unique to this process.
inline std::string tmpPath(const std::string& name)
{
    return std::string(DSM_TEST_TMP_DIR) + "/" + std::to_string(::getpid()) + "_" + name;
}

/// Files removed when the test ends, however it ends.
struct TempFiles
{
    std::vector<std::string> paths;
    std::string add(const std::string& name)
    {
        paths.push_back(tmpPath(name));
        std::remove(paths.back().c_str());
        return paths.back();
    }
    ~TempFiles()
    {
        for (const std::string& p : paths) {
            std::remove(p.c_str());
        }
    }
};

/// Writes @a bytes to @a path (a test failure if it cannot).
inline void writeFile(const std::string& path, const std::string& bytes)
{
    std::ofstream out(path, std::ios::binary);
    out.write(bytes.data(), std::streamsize(bytes.size()));
    REQUIRE(out.good());
}

/// Little-endian byte writer.
struct Bytes
{
    std::string s;
    Bytes& u32(std::uint32_t v)
    {
        for (int i = 0; i < 4; ++i) {
            s.push_back(char((v >> (8 * i)) & 0xFF));
        }
        return *this;
    }
    Bytes& u16(std::uint16_t v)
    {
        s.push_back(char(v & 0xFF));
        s.push_back(char(v >> 8));
        return *this;
    }
    Bytes& f32(float f)
    {
        std::uint32_t bits;
        std::memcpy(&bits, &f, 4);
        return u32(bits);
    }
    Bytes& raw(const std::string& r)
    {
        s += r;
        return *this;
    }
};

/// Throws SceneError or IoError naming @a path: the "one clean error" contract for bad files.
template <typename F>
bool failsCleanly(F&& f, const std::string& path)
{
    try {
        f();
    } catch (const SceneError& e) {
        return std::string(e.what()).find(path) != std::string::npos;
    } catch (const IoError& e) {
        return std::string(e.what()).find(path) != std::string::npos;
    }
    return false;
}

} // namespace dsm::test
