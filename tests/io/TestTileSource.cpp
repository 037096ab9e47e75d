#include "io/TileSource.h"

#include "IoTestUtil.h"
#include "core/Error.h"
#include "io/DeepShadowMap.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>

using namespace dsm;
using namespace dsm::test;
using detail::getU64;
using detail::putF32;
using detail::putU16;
using detail::putU32;
using detail::putU64;

namespace {

// A small hand-built map (3x2 pixels in 2x2 tiles, so tile (1, 0) is a 1x2 boundary tile)
// of about 640 bytes: small enough to truncate at every length and flip every bit.
DtexWriterSettings smallSettings(TileCompression compression)
{
    DtexWriterSettings s = basicSettings(3, 2, 2);
    s.compression = compression;
    return s;
}

RandomMap smallMap(TileCompression compression = TileCompression::None)
{
    RandomMap map;
    map.settings = smallSettings(compression);
    map.pixels.assign(6, VisibilityFunction(1));
    auto& p = map.pixels;
    p[0].appendUniform(1.0f, 1.0f);
    p[0].appendUniform(2.0f, 0.5f);
    p[0].appendUniform(2.0f, 0.25f);
    p[3].appendUniform(0.5f, 0.9f); // pixel (0, 1)
    p[4].appendUniform(3.0f, 0.7f); // pixel (1, 1)
    p[4].appendUniform(4.0f, 0.1f);
    p[2].appendUniform(1.0f, 0.6f); // pixel (2, 0), the boundary tile
    if (compression != TileCompression::None) {
        // Enough regular nodes that compression pays off and the tile is stored compressed.
        for (int k = 0; k < 30; ++k) {
            p[5].appendUniform(5.0f + static_cast<float>(k), 0.5f);
        }
    }
    return map;
}

std::vector<std::uint8_t> smallFileBytes(TileCompression compression = TileCompression::None)
{
    TempFile file("small_source.dtex");
    writeMap(file.path, smallMap(compression));
    return readBytes(file.path);
}

// Opens @a bytes as a map and loads every tile; returns the FormatError's message, or fails
// the test if there is none (or another exception type escapes).
std::string formatErrorOf(const std::vector<std::uint8_t>& bytes, const std::string& name = "hostile.dtex")
{
    TempFile file(name);
    writeBytes(file.path, bytes);
    try {
        DeepShadowMap map(file.path);
        map.validateAllTiles();
    } catch (const FormatError& e) {
        return e.what();
    }
    return "";
}

void requireFormatError(const std::vector<std::uint8_t>& bytes, const std::string& expectedText)
{
    const std::string message = formatErrorOf(bytes);
    INFO("message: " << message);
    REQUIRE_FALSE(message.empty());
    CHECK(message.find("hostile.dtex") != std::string::npos); // names the file
    CHECK(message.find(expectedText) != std::string::npos);
}

std::size_t tileOffset(const std::vector<std::uint8_t>& bytes, std::size_t tile)
{
    return static_cast<std::size_t>(getU64(bytes.data() + entryOffset(bytes, tile) + 8));
}

} // namespace

TEST_CASE("TileSource: the small fixture is valid and as expected", "[io][source]")
{
    const std::vector<std::uint8_t> bytes = smallFileBytes();
    REQUIRE(formatErrorOf(bytes).empty());
    TempFile file("fixture.dtex");
    writeBytes(file.path, bytes);
    const TileSource source(file.path);
    CHECK(source.tileCount() == 2);
    CHECK(source.tilesX() == 2);
    const auto boundary = source.loadTile(1, 0);
    CHECK(boundary->width() == 1); // only the real pixels of a boundary tile are stored
    CHECK(boundary->height() == 2);
    CHECK(boundary->function(0, 0) == smallMap().pixels[2]);
    CHECK_THROWS_AS(source.loadTile(2, 0), ValueError);
    CHECK(bytes.size() < 700);
}

TEST_CASE("TileSource: every truncation of a valid file is a FormatError", "[io][source][fuzz]")
{
    for (TileCompression compression : {TileCompression::None, TileCompression::Zstd}) {
        const std::vector<std::uint8_t> bytes = smallFileBytes(compression);
        for (std::size_t length = 0; length < bytes.size(); ++length) {
            const std::vector<std::uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(length));
            const std::string message = formatErrorOf(cut);
            INFO("length " << length << " of " << bytes.size());
            REQUIRE_FALSE(message.empty());
        }
        // One byte too many is caught too: the header records the exact file size.
        std::vector<std::uint8_t> longer = bytes;
        longer.push_back(0);
        requireFormatError(longer, "says the file has");
    }
}

TEST_CASE("TileSource: every single-bit flip of a valid file is a FormatError", "[io][source][fuzz]")
{
    // Header, table and tiles each carry a CRC-32, which detects every single-bit error, so
    // no flip may pass unnoticed (and none may crash).
    const std::vector<std::uint8_t> bytes = smallFileBytes();
    for (std::size_t bit = 0; bit < bytes.size() * 8; ++bit) {
        std::vector<std::uint8_t> flipped = bytes;
        flipped[bit / 8] = static_cast<std::uint8_t>(flipped[bit / 8] ^ (1u << (bit % 8)));
        INFO("bit " << bit);
        REQUIRE_FALSE(formatErrorOf(flipped).empty());
    }
}

TEST_CASE("TileSource: random multi-byte corruption never crashes", "[io][source][fuzz]")
{
    // Several random bytes at once, in a file with a compressed tile, with and without the
    // checksums repaired (so the structural checks behind them are exercised too). Repaired
    // files may happen to be valid; all that is asked is FormatError or success, never a crash.
    const std::vector<std::uint8_t> bytes = smallFileBytes(TileCompression::Zstd);
    std::mt19937 rng(2024);
    int errors = 0;
    for (int trial = 0; trial < 2000; ++trial) {
        std::vector<std::uint8_t> bad = bytes;
        const int n = 1 + static_cast<int>(rng() % 4);
        for (int k = 0; k < n; ++k) {
            bad[rng() % bad.size()] = static_cast<std::uint8_t>(rng());
        }
        const bool repaired = trial % 2 == 1;
        if (repaired) {
            for (std::size_t t = 0; t < 2; ++t) {
                const std::size_t e = entryOffset(bad, t);
                if (e + 48 <= bad.size()) {
                    const std::uint64_t offset = getU64(bad.data() + e + 8);
                    const std::uint64_t size = getU64(bad.data() + e + 16);
                    if (offset != 0 && offset <= bad.size() && size <= bad.size() - offset) {
                        fixTileCrc(bad, t);
                    }
                }
            }
            fixChecksums(bad);
        }
        TempFile file("random_corrupt.dtex");
        writeBytes(file.path, bad);
        try {
            DeepShadowMap map(file.path);
            map.validateAllTiles();
            for (int y = 0; y < map.height(); ++y) {
                for (int x = 0; x < map.width(); ++x) {
                    const float v = map.pixelVisibility(x, y, 2.5);
                    REQUIRE(v >= 0.0f);
                    REQUIRE(v <= 1.0f);
                }
            }
        } catch (const FormatError&) {
            ++errors;
        }
    }
    CHECK(errors >= 1000); // at least every unrepaired file fails
}

TEST_CASE("TileSource: hostile headers are FormatErrors naming what was expected", "[io][source]")
{
    const std::vector<std::uint8_t> good = smallFileBytes();
    std::vector<std::uint8_t> b = good;
    std::uint8_t* p = b.data();

    SECTION("not a DTEX file")
    {
        std::memcpy(p, "GIF89a..", 8);
        requireFormatError(b, "magic");
    }
    SECTION("text-mode line-ending conversion")
    {
        b.erase(b.begin() + 4); // CR LF -> LF
        requireFormatError(b, "text-mode transfer");
    }
    SECTION("a newer major version")
    {
        putU16(p + dtexoffset::VERSION_MAJOR, 2);
        fixChecksums(b);
        requireFormatError(b, "update the software");
    }
    SECTION("a newer minor version is readable")
    {
        putU16(p + dtexoffset::VERSION_MINOR, 7);
        fixChecksums(b);
        CHECK(formatErrorOf(b).empty());
    }
    SECTION("an unknown required feature")
    {
        putU32(p + dtexoffset::FEATURE_FLAGS, 1u << 9);
        fixChecksums(b);
        requireFormatError(b, "unknown features");
    }
    SECTION("an unknown optional feature is ignored")
    {
        putU32(p + dtexoffset::FEATURE_FLAGS, 1u << 20);
        fixChecksums(b);
        CHECK(formatErrorOf(b).empty());
    }
    SECTION("header checksum")
    {
        p[dtexoffset::EPSILON] ^= 1;
        requireFormatError(b, "header checksum");
    }
    SECTION("huge image")
    {
        putU32(p + dtexoffset::WIDTH, 0x7fffffffu);
        fixChecksums(b);
        requireFormatError(b, "image size");
    }
    SECTION("tile grid inconsistent with the image")
    {
        putU32(p + dtexoffset::TILE_WIDTH, 1);
        fixChecksums(b);
        requireFormatError(b, "tile grid");
    }
    SECTION("huge tile count")
    {
        putU32(p + dtexoffset::TILE_COUNT, 0xffffffffu);
        fixChecksums(b);
        requireFormatError(b, "tile grid");
    }
    SECTION("huge header size")
    {
        putU32(p + dtexoffset::HEADER_SIZE, 0xfffffff0u);
        fixChecksums(b);
        requireFormatError(b, "header size");
    }
    SECTION("header size past the end")
    {
        putU32(p + dtexoffset::HEADER_SIZE, static_cast<std::uint32_t>(b.size() + 10));
        requireFormatError(b, "exceeds the file size");
    }
    SECTION("huge metadata count")
    {
        putU32(p + dtexoffset::METADATA_COUNT, 0xffffffffu);
        fixChecksums(b);
        requireFormatError(b, "metadata entries");
    }
    SECTION("a metadata record larger than the header")
    {
        putU32(p + DTEX_FIXED_HEADER_SIZE + 4, 1u << 19); // the value length of "software"
        fixChecksums(b);
        requireFormatError(b, "metadata entry 0");
    }
    SECTION("channels")
    {
        p[dtexoffset::CHANNELS] = 2;
        fixChecksums(b);
        requireFormatError(b, "channel count 2");
    }
    SECTION("interpretation")
    {
        p[dtexoffset::INTERPRETATION] = 5;
        fixChecksums(b);
        requireFormatError(b, "interpretation 5");
    }
    SECTION("non-finite matrix")
    {
        detail::putF64(p + dtexoffset::LIGHT_TO_RASTER + 8, std::nan(""));
        fixChecksums(b);
        requireFormatError(b, "not finite");
    }
    SECTION("table offset past the end")
    {
        putU64(p + dtexoffset::TABLE_OFFSET, 1ull << 40);
        fixChecksums(b);
        requireFormatError(b, "tile table");
    }
    SECTION("data size")
    {
        putU64(p + dtexoffset::DATA_SIZE, 5);
        fixChecksums(b);
        requireFormatError(b, "the tiles store");
    }
    SECTION("table checksum")
    {
        b[entryOffset(b, 0) + 46] ^= 0x10; // a reserved byte: only the CRC notices
        requireFormatError(b, "tile table checksum");
    }
}

TEST_CASE("TileSource: hostile tile tables are FormatErrors", "[io][source]")
{
    std::vector<std::uint8_t> b = smallFileBytes();
    const std::size_t e0 = entryOffset(b, 0);
    const std::size_t e1 = entryOffset(b, 1);
    std::uint8_t* p = b.data();

    SECTION("a node count far beyond the bytes present")
    {
        putU64(p + e1 + 32, 0xffffffffull);
        fixChecksums(b);
        const std::string message = formatErrorOf(b);
        INFO(message);
        CHECK(message.find("tile (1, 0)") != std::string::npos);
        CHECK(message.find("claims 4294967295 nodes but its 48 bytes hold at most 1") != std::string::npos);
        CHECK(message.find("re-bake") != std::string::npos);
    }
    SECTION("an offset past the end")
    {
        putU64(p + e1 + 8, b.size() + 100);
        fixChecksums(b);
        requireFormatError(b, "outside the data region");
    }
    SECTION("a huge stored size")
    {
        putU64(p + e1 + 16, ~0ull);
        fixChecksums(b);
        requireFormatError(b, "outside the data region");
    }
    SECTION("a tile inside the table")
    {
        putU64(p + e1 + 8, e0);
        fixChecksums(b);
        requireFormatError(b, "outside the data region");
    }
    SECTION("overlapping tiles")
    {
        // Tile 1 claims bytes that start inside tile 0.
        putU64(p + e1 + 8, getU64(p + e0 + 8) + 8);
        fixChecksums(b);
        requireFormatError(b, "overlap");
    }
    SECTION("wrong tile coordinates")
    {
        putU32(p + e1, 0);
        fixChecksums(b);
        requireFormatError(b, "expected (1, 0)");
    }
    SECTION("an unknown compression")
    {
        p[e0 + 44] = 7;
        fixChecksums(b);
        requireFormatError(b, "compression 7");
    }
    SECTION("compressed without the feature flag")
    {
        p[e0 + 44] = 2;
        fixChecksums(b);
        requireFormatError(b, "feature flags");
    }
    SECTION("an empty entry with a size")
    {
        putU64(p + e1 + 8, 0);
        fixChecksums(b);
        requireFormatError(b, "is empty (offset 0) but claims");
    }
    SECTION("an uncompressed size that disagrees with the node count")
    {
        putU64(p + e0 + 24, getU64(p + e0 + 24) + 1);
        fixChecksums(b);
        requireFormatError(b, "uncompressed bytes");
    }
}

TEST_CASE("TileSource: hostile tile contents are FormatErrors", "[io][source]")
{
    std::vector<std::uint8_t> b = smallFileBytes();
    const std::size_t t0 = tileOffset(b, 0);
    // Tile 0 (2x2 pixels): header 16 bytes, 4 offsets, then pixel (0, 0)'s record:
    // count at +48, depths at +52, +56, +60, values at +64, +68, +72.
    std::uint8_t* p = b.data() + t0;
    auto repair = [&]() {
        fixTileCrc(b, 0);
        fixChecksums(b);
    };
    REQUIRE(detail::getU32(p + 48) == 3);

    SECTION("tile checksum")
    {
        p[60] ^= 1;
        requireFormatError(b, "checksum mismatch");
    }
    SECTION("depths not sorted")
    {
        putF32(p + 56, 0.5f);
        repair();
        requireFormatError(b, "non-decreasing");
    }
    SECTION("a NaN depth")
    {
        putF32(p + 52, std::nanf(""));
        repair();
        requireFormatError(b, "has depth nan");
    }
    SECTION("a value above 1")
    {
        putF32(p + 64, 1.5f);
        repair();
        requireFormatError(b, "expected a value in [0, 1]");
    }
    SECTION("a NaN value")
    {
        putF32(p + 68, std::nanf(""));
        repair();
        requireFormatError(b, "expected a value in [0, 1]");
    }
    SECTION("a negative value")
    {
        putF32(p + 72, -0.25f);
        repair();
        requireFormatError(b, "expected a value in [0, 1]");
    }
    SECTION("a pixel count larger than the tile")
    {
        putU32(p + 48, 1000000);
        repair();
        requireFormatError(b, "claims 1000000 nodes");
    }
    SECTION("pixel counts that do not add up")
    {
        putU32(p + 48, 2); // 3 -> 2: the next record would start one node early
        repair();
        requireFormatError(b, "tile (0, 0)");
    }
    SECTION("a pixel offset that points elsewhere")
    {
        putU64(p + 16 + 8, 20);
        repair();
        requireFormatError(b, "expected");
    }
    SECTION("a tile header that disagrees with the table")
    {
        putU64(p, 99);
        repair();
        requireFormatError(b, "the tile header says");
    }
}

TEST_CASE("TileSource: a corrupt compressed stream is a FormatError", "[io][source]")
{
    std::vector<std::uint8_t> b = smallFileBytes(TileCompression::Zstd);
    TempFile file("zstd_fixture.dtex");
    writeBytes(file.path, b);
    std::size_t compressedTile = 99;
    {
        const TileSource source(file.path);
        for (int t = 0; t < source.tileCount(); ++t) {
            if (source.entry(t).compression == TileCompression::Zstd) {
                compressedTile = static_cast<std::size_t>(t);
            }
        }
    }
    REQUIRE(compressedTile != 99);
    const std::size_t at = tileOffset(b, compressedTile);
    b[at + 10] ^= 0x55;
    fixTileCrc(b, compressedTile);
    fixChecksums(b);
    requireFormatError(b, "decompress");
}

TEST_CASE("TileSource: missing files are IoErrors", "[io][source]")
{
    CHECK_THROWS_AS(TileSource(tmpPath("does_not_exist.dtex")), IoError);
    CHECK_THROWS_AS(TileSource(DSM_TEST_TMP_DIR), IoError); // a directory
}
