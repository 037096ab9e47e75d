#include "io/Crc32.h"

#include <catch2/catch.hpp>

#include <cstring>

using namespace dsm;

TEST_CASE("Crc32: the standard check value", "[io][crc]")
{
    // CRC-32/ISO-HDLC of "123456789" is 0xCBF43926 (the catalogue's check value).
    const char* text = "123456789";
    CHECK(crc32(text, std::strlen(text)) == 0xCBF43926u);
    CHECK(crc32(text, 0) == 0u);
    // Continuing from a prefix's CRC equals the CRC of the whole.
    CHECK(crc32(text + 4, 5, crc32(text, 4)) == 0xCBF43926u);
}
