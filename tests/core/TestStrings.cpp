#include "core/Strings.h"

#include <catch2/catch.hpp>

#include <cstring>
#include <random>

using namespace dsm;

TEST_CASE("lowerCase folds ASCII letters only", "[strings]")
{
    CHECK(lowerCase("Gaussian BOX tent") == "gaussian box tent");
    CHECK(lowerCase("\xC3\x89t\xC3\xA9") == "\xC3\x89t\xC3\xA9"); // UTF-8 bytes pass through
    CHECK(lowerCase("") == "");
}

TEST_CASE("lowerExtension is the last extension with its dot, lower case", "[strings]")
{
    CHECK(lowerExtension("Bunny.PLY") == ".ply");
    CHECK(lowerExtension("dir.v2/Hair.Tar.GZ") == ".gz");
    CHECK(lowerExtension("dir.v2/README") == "");
    CHECK(lowerExtension(".hidden") == "");
}

TEST_CASE("hasExtension is a suffix in any case, the dot included", "[strings]")
{
    CHECK(hasExtension("Bunny.PLY", ".ply"));
    CHECK(hasExtension("fur.XML.gz", ".gz"));
    CHECK(hasExtension("fur.XML.gz", ".xml.gz"));
    CHECK_FALSE(hasExtension("fur.xml.gz", ".xml"));
    CHECK_FALSE(hasExtension("bunnyply", ".ply")); // the dot is part of the extension
    CHECK_FALSE(hasExtension("ply", ".ply"));
    CHECK(hasExtension("dir/.ply", ".ply")); // where lowerExtension() sees a hidden file
}

TEST_CASE("formatBytes uses binary units with three significant digits", "[strings]")
{
    CHECK(formatBytes(0) == "0 bytes");
    CHECK(formatBytes(1023) == "1023 bytes");
    CHECK(formatBytes(1024) == "1 KiB");
    CHECK(formatBytes(1536) == "1.5 KiB");
    CHECK(formatBytes(18979840) == "18.1 MiB"); // 18.1 x 2^20
    CHECK(formatBytes(3ull << 30) == "3 GiB");
    CHECK(formatBytes(5ull << 40) == "5 TiB");
}

TEST_CASE("shortestDecimal reads back as the same float, in as few digits as that takes", "[strings]")
{
    CHECK(shortestDecimal(0.01f) == 0.01); // not 0.009999999776482582
    CHECK(shortestDecimal(0.002f) == 0.002);
    CHECK(shortestDecimal(1.0f) == 1.0);
    CHECK(shortestDecimal(0.1f + 0.2f) == 0.3);
    std::mt19937 rng(3);
    for (int i = 0; i < 10000; ++i) {
        std::uint32_t bits = rng() & 0x7f7fffffu; // finite, positive
        float x;
        std::memcpy(&x, &bits, 4);
        CHECK(static_cast<float>(shortestDecimal(x)) == x);
    }
}

TEST_CASE("formatted is printf into a string of any length", "[strings]")
{
    CHECK(formatted("%d x %d, %.3g", 3, 4, 0.12345) == "3 x 4, 0.123");
    CHECK(formatted("%s", std::string(5000, 'a').c_str()) == std::string(5000, 'a'));
    CHECK(formatted("none").empty() == false);
}
