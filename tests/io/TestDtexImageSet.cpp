#include "io/DtexImageSet.h"

#include "core/Error.h"
#include "io/DeepShadowMap.h"
#include "io/TileSource.h"

#include "IoTestUtil.h"

#include <catch2/catch.hpp>

#include <cstring>
#include <filesystem>

using namespace dsm;
using namespace dsm::test;

namespace {

struct ThreeMaps
{
    TempFile a{"set_a.dtex"}, b{"set_b.dtex"}, c{"set_c.dtex"};
    RandomMap ma, mb, mc;
    ThreeMaps()
    {
        DtexWriterSettings s = basicSettings(9, 7, 4);
        ma = randomMap(21, s);
        s.channels = 3;
        s.compression = TileCompression::Zstd;
        mb = randomMap(22, s);
        s = basicSettings(5, 3, 2);
        s.valueEncoding = ValueEncoding::Float16;
        mc = randomMap(23, s);
        writeMap(a.path, ma);
        writeMap(b.path, mb);
        writeMap(c.path, mc);
    }
};

// The image set of two files, assembled here byte by byte from docs/FORMAT.md.
std::vector<std::uint8_t> assembled(const std::vector<std::pair<std::string, std::vector<std::uint8_t>>>& images,
                                    std::uint32_t flags)
{
    const std::size_t header = 64 + 96 * images.size();
    std::vector<std::uint8_t> out(header, 0);
    const std::uint8_t magic[8] = {0x89, 'D', 'S', 'M', 0x0D, 0x0A, 0x1A, 0x0A};
    std::memcpy(out.data(), magic, 8);
    detail::putU16(out.data() + 8, 1);
    detail::putU16(out.data() + 10, 1);
    detail::putU32(out.data() + 12, flags);
    detail::putU32(out.data() + 16, static_cast<std::uint32_t>(header));
    detail::putU32(out.data() + 20, 96);
    detail::putU32(out.data() + 32, static_cast<std::uint32_t>(images.size()));
    for (std::size_t k = 0; k < images.size(); ++k) {
        while (out.size() % 8 != 0) {
            out.push_back(0);
        }
        std::uint8_t* e = out.data() + 64 + 96 * k;
        detail::putU64(e, out.size());
        detail::putU64(e + 8, images[k].second.size());
        std::memcpy(e + 16, images[k].first.data(), images[k].first.size());
        out.insert(out.end(), images[k].second.begin(), images[k].second.end());
    }
    detail::putU64(out.data() + 24, out.size());
    std::vector<std::uint8_t> head(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(header));
    detail::putU32(out.data() + 36, crc32(head.data(), head.size())); // the CRC field is 0 in head
    return out;
}

void requirePixelsEqual(const DeepShadowMap& map, const RandomMap& expected)
{
    REQUIRE(map.width() == expected.settings.width);
    REQUIRE(map.height() == expected.settings.height);
    for (int y = 0; y < map.height(); ++y) {
        for (int x = 0; x < map.width(); ++x) {
            VisibilityFunction want = expected.at(x, y);
            if (map.channels() == 3 && want.channels() == 1) {
                continue; // not generated here
            }
            REQUIRE(map.pixelFunction(x, y) == want);
        }
    }
}

} // namespace

TEST_CASE("Image sets: the writer's bytes are the format's, and every image reads back by name and index",
          "[io][imageset]")
{
    const ThreeMaps m;
    TempFile set("set.dtex");
    writeDtexImageSet(set.path, {{"+x", m.a.path}, {"rgb", m.b.path}, {"half", m.c.path}}, false);
    const std::uint32_t flags = DTEX_FEATURE_IMAGE_TABLE | DTEX_FEATURE_ZSTD_TILES; // b's tiles are zstd
    CHECK(readBytes(set.path) ==
          assembled({{"+x", readBytes(m.a.path)}, {"rgb", readBytes(m.b.path)}, {"half", readBytes(m.c.path)}}, flags));

    const std::vector<DtexImageEntry> images = readDtexImages(set.path);
    REQUIRE(images.size() == 3);
    CHECK(images[0].name == "+x");
    CHECK(images[0].offset == 64 + 3 * 96);
    CHECK(images[1].offset % 8 == 0);
    CHECK(images[2].size == readBytes(m.c.path).size());
    for (const auto& [selector, expected] :
         {std::pair{"+x", &m.ma}, std::pair{"0", &m.ma}, std::pair{"rgb", &m.mb}, std::pair{"2", &m.mc}}) {
        DeepShadowMapOptions options;
        options.image = selector;
        const DeepShadowMap map(set.path, options);
        requirePixelsEqual(map, *expected);
        map.validateAllTiles();
    }
    DeepShadowMapOptions missing;
    missing.image = "-z";
    CHECK_THROWS_WITH(DeepShadowMap(set.path, missing),
                      Catch::Contains("has no image '-z'; it has 3 images: 0 '+x', 1 'rgb', 2 'half'"));
    // A single-image file is one image, index 0, and costs nothing more.
    CHECK(readDtexImages(m.a.path).size() == 1);
    missing.image = "1";
    CHECK_THROWS_AS(DeepShadowMap(m.a.path, missing), ValueError);
    // Opened as one image, a set says what it is.
    CHECK_THROWS_WITH(TileSource(set.path), Catch::Contains("an image set"));
    // Bad sets are refused before anything is written.
    TempFile out("set_bad.dtex");
    CHECK_THROWS_AS(writeDtexImageSet(out.path, {}), ValueError);
    CHECK_THROWS_WITH(writeDtexImageSet(out.path, {{"a", m.a.path}, {"a", m.b.path}}), Catch::Contains("twice"));
    CHECK_THROWS_AS(writeDtexImageSet(out.path, {{"", m.a.path}}), ValueError);
    CHECK_THROWS_AS(writeDtexImageSet(out.path, {{std::string(64, 'n'), m.a.path}}), ValueError);
    CHECK_THROWS_WITH(writeDtexImageSet(out.path, {{"set", set.path}}), Catch::Contains("itself an image set"));
    CHECK_THROWS_AS(writeDtexImageSet(out.path, {{"x", m.a.path + ".missing"}}), IoError);
    CHECK(!std::filesystem::exists(out.path));
}

TEST_CASE("Image sets: every truncation and every bit flip of the table is refused with a FormatError",
          "[io][imageset]")
{
    const ThreeMaps m;
    TempFile set("set_hostile.dtex"), bad("set_hostile_copy.dtex");
    writeDtexImageSet(set.path, {{"a", m.a.path}, {"b", m.b.path}}, false);
    const std::vector<std::uint8_t> bytes = readBytes(set.path);
    const std::size_t table = 64 + 2 * 96;
    auto opens = [&](const std::vector<std::uint8_t>& b) {
        writeBytes(bad.path, b);
        for (const char* image : {"a", "b"}) {
            DeepShadowMapOptions options;
            options.image = image;
            DeepShadowMap map(bad.path, options);
            map.validateAllTiles();
        }
    };
    REQUIRE_NOTHROW(opens(bytes));
    // Every length up to the table's end and beyond it by steps: truncated.
    for (std::size_t n = 0; n < bytes.size(); n += n < table + 64 ? 1 : 97) {
        INFO("truncated to " << n << " bytes");
        REQUIRE_THROWS_AS(opens(std::vector<std::uint8_t>(bytes.begin(), bytes.begin() + std::ptrdiff_t(n))),
                          FormatError);
    }
    // Every bit of the table: the checksum catches it (or the magic, version or flags first).
    for (std::size_t bit = 0; bit < 8 * table; ++bit) {
        std::vector<std::uint8_t> flipped = bytes;
        flipped[bit / 8] ^= static_cast<std::uint8_t>(1u << (bit % 8));
        INFO("bit " << bit);
        REQUIRE_THROWS_AS(opens(flipped), FormatError);
    }
    // Fields that pass the checksum (recomputed) but break a rule get their own message.
    auto refused = [&](std::size_t at, std::uint64_t value, int bytesWide, const std::string& expected) {
        std::vector<std::uint8_t> b = bytes;
        if (bytesWide == 8) {
            detail::putU64(b.data() + at, value);
        } else if (bytesWide == 4) {
            detail::putU32(b.data() + at, static_cast<std::uint32_t>(value));
        } else {
            b[at] = static_cast<std::uint8_t>(value);
        }
        std::vector<std::uint8_t> head(b.begin(), b.begin() + std::ptrdiff_t(table));
        detail::putU32(head.data() + 36, 0);
        detail::putU32(b.data() + 36, crc32(head.data(), head.size()));
        writeBytes(bad.path, b);
        INFO("field at " << at << " = " << value);
        CHECK_THROWS_WITH(readDtexImages(bad.path), Catch::Contains(expected));
    };
    refused(32, 0, 4, "0 images");
    refused(32, 1u << 20, 4, "1048576 images");
    refused(20, 95, 4, "image entries of 95 bytes");
    refused(16, table + 8, 4, "the image table is");
    refused(64 + 96 + 0, 64, 8, "not after the previous image");            // b overlaps the table
    refused(64 + 96 + 8, bytes.size(), 8, "inside the file");               // b runs past the end
    refused(64 + 0 + 8, 100, 8, "at least 360 long");                       // a too short
    refused(64 + 96 + 16, 'a', 1, "the name 'a' is used twice");             // b renamed a
    refused(64 + 16, 0, 1, "its name is empty");
    {
        std::vector<std::uint8_t> b = bytes;
        std::memset(b.data() + 64 + 16, 'n', 64); // no terminating NUL
        writeBytes(bad.path, b);
        CHECK_THROWS_AS(readDtexImages(bad.path), FormatError);
    }
    refused(12, DTEX_FEATURE_IMAGE_TABLE | (1u << 9), 4, "required feature bits 0x200 are unknown");
    refused(8, 2, 1, "DTEX version 2.1 is not supported");
}
