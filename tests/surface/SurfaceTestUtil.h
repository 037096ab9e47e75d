#pragma once
// Shared by the surface tests.

#include <catch2/catch.hpp>

#include <cstdio>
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

} // namespace dsm::test
