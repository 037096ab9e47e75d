#include "io/DtexWriter.h"

#include "IoTestUtil.h"
#include "core/Error.h"
#include "io/DeepShadowMap.h"
#include "io/TileSource.h"

#include <catch2/catch.hpp>

#include <sys/stat.h>

#include <algorithm>
#include <dirent.h>
#include <numeric>
#include <thread>

using namespace dsm;
using namespace dsm::test;

namespace {

void requireSameMap(const std::string& path, const RandomMap& map)
{
    DeepShadowMap read(path);
    REQUIRE(read.width() == map.settings.width);
    REQUIRE(read.height() == map.settings.height);
    REQUIRE(read.channels() == map.settings.channels);
    for (int y = 0; y < map.settings.height; ++y) {
        for (int x = 0; x < map.settings.width; ++x) {
            const VisibilityFunction got = read.pixelFunction(x, y);
            if (got != map.at(x, y)) {
                FAIL("pixel (" << x << ", " << y << ") differs:\nwritten " << map.at(x, y) << "\nread " << got);
            }
        }
    }
}

bool fileExists(const std::string& path)
{
    struct stat st;
    return ::stat(path.c_str(), &st) == 0;
}

// Files in the test directory whose name starts with @a prefix (temporary files).
int countFilesStartingWith(const std::string& prefix)
{
    const std::string dir = DSM_TEST_TMP_DIR;
    const std::string name = prefix.substr(dir.size() + 1);
    int count = 0;
    if (DIR* d = ::opendir(dir.c_str())) {
        while (dirent* e = ::readdir(d)) {
            if (std::string(e->d_name).rfind(name, 0) == 0) {
                ++count;
            }
        }
        ::closedir(d);
    }
    return count;
}

} // namespace

TEST_CASE("DtexWriter: random maps round-trip exactly", "[io][writer]")
{
    // A lossless format: what is written is read back bit for bit (eps = 0), whatever the
    // size, tiling, channels, encoding and compression. Float16 maps are generated with
    // values already on the half grid, so they too must come back exactly.
    struct Case
    {
        const char* name;
        int width, height, tileW, tileH, channels;
        ValueEncoding encoding;
        TileCompression compression;
        double emptyChance;
    };
    const Case cases[] = {
        {"1x1", 1, 1, 4, 4, 1, ValueEncoding::Float32, TileCompression::None, 0.0},
        {"1x1 empty", 1, 1, 4, 4, 1, ValueEncoding::Float32, TileCompression::None, 1.0},
        {"not divisible", 13, 7, 4, 3, 1, ValueEncoding::Float32, TileCompression::None, 0.2},
        {"tile bigger than image", 10, 6, 64, 64, 1, ValueEncoding::Float32, TileCompression::None, 0.2},
        {"1x1 tiles", 5, 4, 1, 1, 1, ValueEncoding::Float32, TileCompression::None, 0.5},
        {"mostly empty pixels", 17, 9, 4, 4, 1, ValueEncoding::Float32, TileCompression::None, 0.9},
        {"rgb", 9, 5, 4, 4, 3, ValueEncoding::Float32, TileCompression::None, 0.2},
        {"float16", 11, 6, 4, 4, 1, ValueEncoding::Float16, TileCompression::None, 0.2},
        {"float16 rgb zstd", 11, 6, 4, 4, 3, ValueEncoding::Float16, TileCompression::Zstd, 0.2},
        {"zlib", 12, 12, 8, 4, 1, ValueEncoding::Float32, TileCompression::Zlib, 0.2},
        {"zstd rgb", 12, 12, 5, 5, 3, ValueEncoding::Float32, TileCompression::Zstd, 0.2},
    };
    std::uint32_t seed = 100;
    for (const Case& c : cases) {
        SECTION(c.name)
        {
            DtexWriterSettings s = basicSettings(c.width, c.height);
            s.tileWidth = c.tileW;
            s.tileHeight = c.tileH;
            s.channels = c.channels;
            s.valueEncoding = c.encoding;
            s.compression = c.compression;
            s.epsilon = 0.01f;
            s.interpretation = Interpretation::Discrete;
            s.worldToLight = Matrix4::rotate(30.0, Vec3(0, 1, 0)) * Matrix4::translate(Vec3(1, 2, 3));
            s.lightToRaster = Matrix4::scale(Vec3(c.width * 0.5, -c.height * 0.5, 1.0));
            s.metadata = {{"bake.samples", "16"}, {"bake.scene", "unit test"}};
            const RandomMap map = randomMap(seed++, s, 12, c.emptyChance);
            TempFile file(std::string("roundtrip_") + c.name + ".dtex");
            writeMap(file.path, map);
            requireSameMap(file.path, map);

            const TileSource source(file.path);
            const DtexHeader& h = source.header();
            CHECK(h.epsilon == 0.01f);
            CHECK(h.interpretation == Interpretation::Discrete);
            CHECK(h.valueEncoding == c.encoding);
            CHECK(h.worldToLight == s.worldToLight);
            CHECK(h.lightToRaster == s.lightToRaster);
            CHECK(h.metadataValue("bake.samples") == "16");
            CHECK(h.metadataValue("bake.scene") == "unit test");
            CHECK(h.metadataValue("software").rfind("dsm ", 0) == 0);
            CHECK(h.fileSize == readBytes(file.path).size());
        }
    }
}

TEST_CASE("DtexWriter: empty tiles store no bytes and unwritten pixels are empty", "[io][writer]")
{
    // 8x8 in 4x4 tiles: tile (1, 0) gets only empty functions, tile (0, 1) is never written.
    DtexWriterSettings s = basicSettings(8, 8);
    TempFile file("empty_tiles.dtex");
    std::mt19937 rng(3);
    RandomMap expected;
    expected.settings = s;
    expected.pixels.assign(64, VisibilityFunction(1));
    {
        DtexWriter writer(file.path, s);
        for (int y = 0; y < 8; ++y) {
            for (int x = 0; x < 8; ++x) {
                if (x < 4 && y >= 4) {
                    continue; // tile (0, 1) never written
                }
                VisibilityFunction f = (x >= 4 && y < 4) ? VisibilityFunction(1) : randomFunction(rng, 1, 5, 0.0);
                expected.pixels[static_cast<std::size_t>(y * 8 + x)] = f;
                writer.writePixel(x, y, f);
            }
        }
        writer.finish();
        CHECK(writer.stats().emptyTiles == 2);
        CHECK(writer.stats().tilesStored == 2);
    }
    const TileSource source(file.path);
    CHECK_FALSE(source.isEmpty(0));
    CHECK(source.isEmpty(1));
    CHECK(source.isEmpty(2));
    CHECK_FALSE(source.isEmpty(3));
    CHECK(source.entry(1).storedSize == 0);
    requireSameMap(file.path, expected);
    DeepShadowMap map(file.path);
    CHECK(map.pixelVisibility(1, 6, 1e9) == 1.0f); // never written: fully lit
    CHECK(map.depthRange(5, 1).empty());
}

TEST_CASE("DtexWriter: the file is byte-identical whatever order and thread the pixels came from", "[io][writer]")
{
    // Tiles are placed in row-major tile order, so arrival order cannot change the bytes.
    DtexWriterSettings s = basicSettings(23, 17, 5);
    s.compression = TileCompression::Zstd;
    const RandomMap map = randomMap(42, s, 10);
    TempFile reference("order_ref.dtex");
    writeMap(reference.path, map);
    const std::vector<std::uint8_t> expected = readBytes(reference.path);

    std::vector<int> order(static_cast<std::size_t>(s.width * s.height));
    std::iota(order.begin(), order.end(), 0);
    SECTION("reverse order")
    {
        std::reverse(order.begin(), order.end());
    }
    SECTION("shuffled")
    {
        std::shuffle(order.begin(), order.end(), std::mt19937(5));
    }
    TempFile file("order_other.dtex");
    {
        DtexWriter writer(file.path, s);
        for (int p : order) {
            writer.writePixel(p % s.width, p / s.width, map.pixels[static_cast<std::size_t>(p)]);
        }
        writer.finish();
    }
    CHECK(readBytes(file.path) == expected);

    TempFile buckets("order_buckets.dtex");
    {
        // 4 threads, each taking every fourth 3x3 bucket, as a parallel bake would.
        DtexWriter writer(buckets.path, s);
        std::vector<std::thread> threads;
        for (int t = 0; t < 4; ++t) {
            threads.emplace_back([&, t]() {
                int bucket = 0;
                for (int by = 0; by < s.height; by += 3) {
                    for (int bx = 0; bx < s.width; bx += 3, ++bucket) {
                        if (bucket % 4 != t) {
                            continue;
                        }
                        const int w = std::min(3, s.width - bx);
                        const int h = std::min(3, s.height - by);
                        std::vector<VisibilityFunction> fs;
                        for (int y = by; y < by + h; ++y) {
                            for (int x = bx; x < bx + w; ++x) {
                                fs.push_back(map.at(x, y));
                            }
                        }
                        writer.writeBucket(bx, by, w, h, fs);
                    }
                }
            });
        }
        for (std::thread& th : threads) {
            th.join();
        }
        writer.finish();
    }
    CHECK(readBytes(buckets.path) == expected);
}

TEST_CASE("DtexWriter: whole-tile buckets are encoded in place, byte-identical to pixel writes", "[io][writer]")
{
    // The bake's path: buckets that are exactly tiles (partial ones at the right and bottom
    // edges too), from two threads, grey functions among RGB ones.
    DtexWriterSettings s = basicSettings(23, 17, 5);
    s.channels = 3;
    s.compression = TileCompression::Zstd;
    RandomMap map = randomMap(7, s, 12);
    for (std::size_t p = 0; p < map.pixels.size(); p += 3) {
        VisibilityFunction grey(1);
        for (std::size_t i = 0; i < map.pixels[p].size(); ++i) {
            grey.appendUniform(map.pixels[p].depth(i), map.pixels[p].value(i, 0));
        }
        map.pixels[p] = grey;
    }
    TempFile reference("tiles_ref.dtex");
    {
        DtexWriter writer(reference.path, s);
        for (int y = 0; y < s.height; ++y) {
            for (int x = 0; x < s.width; ++x) {
                writer.writePixel(x, y, map.at(x, y));
            }
        }
        writer.finish();
    }
    TempFile tiles("tiles_buckets.dtex");
    {
        DtexWriter writer(tiles.path, s);
        std::vector<std::thread> threads;
        for (int t = 0; t < 2; ++t) {
            threads.emplace_back([&, t]() {
                std::vector<VisibilityFunction> fs; // reused bucket after bucket, as the bake does
                int bucket = 0;
                for (int by = 0; by < s.height; by += 5) {
                    for (int bx = 0; bx < s.width; bx += 5, ++bucket) {
                        if (bucket % 2 != t) {
                            continue;
                        }
                        const int w = std::min(5, s.width - bx), h = std::min(5, s.height - by);
                        fs.resize(static_cast<std::size_t>(w * h), VisibilityFunction(1));
                        for (int y = by; y < by + h; ++y) {
                            for (int x = bx; x < bx + w; ++x) {
                                fs[static_cast<std::size_t>((y - by) * w + (x - bx))] = map.at(x, y);
                            }
                        }
                        writer.writeBucket(bx, by, w, h, fs);
                    }
                }
            });
        }
        for (std::thread& th : threads) {
            th.join();
        }
        writer.finish();
    }
    CHECK(readBytes(tiles.path) == readBytes(reference.path));

    // A tile already started pixel by pixel, or already written, is not written again.
    TempFile twice("tiles_twice.dtex");
    DtexWriter writer(twice.path, s);
    const std::vector<VisibilityFunction> tile(25, VisibilityFunction(3));
    writer.writePixel(2, 2, VisibilityFunction(3));
    CHECK_THROWS_WITH(writer.writeBucket(0, 0, 5, 5, tile), Catch::Contains("written twice"));
    writer.writeBucket(5, 0, 5, 5, tile);
    CHECK_THROWS_WITH(writer.writeBucket(5, 0, 5, 5, tile), Catch::Contains("written twice"));
}

TEST_CASE("DtexWriter: memory holds only tiles still being filled when pixels come in row order", "[io][writer]")
{
    DtexWriterSettings s = basicSettings(40, 40, 8);
    const RandomMap map = randomMap(1, s, 3);
    TempFile file("memory.dtex");
    DtexWriter writer(file.path, s);
    for (int y = 0; y < s.height; ++y) {
        for (int x = 0; x < s.width; ++x) {
            writer.writePixel(x, y, map.at(x, y));
        }
    }
    writer.finish();
    // One row of 5 tiles fills at a time; the tile completed last waits for nothing.
    CHECK(writer.stats().peakBufferedTiles <= 5);
}

TEST_CASE("DtexWriter: nothing appears under the final name until finish()", "[io][writer]")
{
    DtexWriterSettings s = basicSettings(6, 6, 4);
    const RandomMap map = randomMap(9, s, 4);
    TempFile file("atomic.dtex");
    SECTION("an abandoned writer leaves no file and no temporary")
    {
        {
            DtexWriter writer(file.path, s);
            writer.writePixel(0, 0, map.at(0, 0));
            CHECK_FALSE(fileExists(file.path));
            CHECK(countFilesStartingWith(file.path + ".partial-") == 1);
        }
        CHECK_FALSE(fileExists(file.path));
        CHECK(countFilesStartingWith(file.path + ".partial-") == 0);
    }
    SECTION("an existing map stays intact until the new one is complete")
    {
        writeMap(file.path, map);
        const std::vector<std::uint8_t> before = readBytes(file.path);
        {
            DtexWriter writer(file.path, s);
            for (int x = 0; x < 6; ++x) {
                writer.writePixel(x, 0, VisibilityFunction(1));
            }
            CHECK(readBytes(file.path) == before);
        }
        CHECK(readBytes(file.path) == before);
        CHECK(countFilesStartingWith(file.path + ".partial-") == 0);
    }
    SECTION("a missing directory is an IoError")
    {
        CHECK_THROWS_AS(DtexWriter(tmpPath("no/such/dir/x.dtex"), s), IoError);
    }
}

TEST_CASE("DtexWriter: invalid input is a ValueError", "[io][writer]")
{
    DtexWriterSettings s = basicSettings(4, 4, 2);
    TempFile file("invalid.dtex");
    DtexWriter writer(file.path, s);
    VisibilityFunction good(1);
    good.appendUniform(1.0f, 0.5f);
    CHECK_THROWS_AS(writer.writePixel(4, 0, good), ValueError);
    CHECK_THROWS_AS(writer.writePixel(-1, 0, good), ValueError);
    VisibilityFunction rgb(3);
    rgb.appendUniform(1.0f, 0.5f);
    CHECK_THROWS_AS(writer.writePixel(0, 0, rgb), ValueError); // 3 channels into a grey map
    VisibilityFunction unsorted(1);
    unsorted.appendUniform(2.0f, 1.0f);
    unsorted.appendUniform(1.0f, 0.5f);
    CHECK_THROWS_AS(writer.writePixel(0, 0, unsorted), ValueError);
    VisibilityFunction nanValue(1);
    nanValue.appendUniform(1.0f, std::nanf(""));
    CHECK_THROWS_AS(writer.writePixel(0, 0, nanValue), ValueError);
    VisibilityFunction above(1);
    above.appendUniform(1.0f, 1.5f);
    CHECK_THROWS_AS(writer.writePixel(0, 0, above), ValueError);
    VisibilityFunction infDepth(1);
    infDepth.appendUniform(INFINITY, 0.5f);
    CHECK_THROWS_AS(writer.writePixel(0, 0, infDepth), ValueError);
    writer.writePixel(0, 0, good);
    CHECK_THROWS_AS(writer.writePixel(0, 0, good), ValueError); // twice, tile still filling
    writer.writePixel(1, 0, good);
    writer.writePixel(0, 1, good);
    writer.writePixel(1, 1, good); // tile (0, 0) complete and written
    CHECK_THROWS_AS(writer.writePixel(1, 1, good), ValueError);
    CHECK_THROWS_AS(writer.writeBucket(2, 2, 2, 2, {good}), ValueError);
    writer.finish();
    CHECK_THROWS_AS(writer.finish(), ValueError);
    CHECK_THROWS_AS(writer.writePixel(3, 3, good), ValueError);

    DtexWriterSettings bad = s;
    bad.width = 0;
    CHECK_THROWS_AS(DtexWriter(file.path, bad), ValueError);
    bad = s;
    bad.channels = 2;
    CHECK_THROWS_AS(DtexWriter(file.path, bad), ValueError);
    bad = s;
    bad.tileWidth = 5000;
    CHECK_THROWS_AS(DtexWriter(file.path, bad), ValueError);
    bad = s;
    bad.epsilon = -1.0f;
    CHECK_THROWS_AS(DtexWriter(file.path, bad), ValueError);
    bad = s;
    bad.worldToLight.m[0][0] = NAN;
    CHECK_THROWS_AS(DtexWriter(file.path, bad), ValueError);
    bad = s;
    bad.metadata = {{"", "empty key"}};
    CHECK_THROWS_AS(DtexWriter(file.path, bad), ValueError);
}

TEST_CASE("DtexWriter: a grey function in an RGB map is replicated; float16 quantises", "[io][writer]")
{
    DtexWriterSettings s = basicSettings(2, 1, 2);
    s.channels = 3;
    s.valueEncoding = ValueEncoding::Float16;
    TempFile file("grey_in_rgb.dtex");
    VisibilityFunction grey(1);
    grey.appendUniform(1.0f, 1.0f);
    grey.appendUniform(2.0f, 0.3f); // not a half: stored as the nearest half
    {
        DtexWriter writer(file.path, s);
        writer.writePixel(0, 0, grey);
        writer.writePixel(1, 0, VisibilityFunction(3));
        writer.finish();
    }
    DeepShadowMap map(file.path);
    const VisibilityFunction f = map.pixelFunction(0, 0);
    REQUIRE(f.channels() == 3);
    REQUIRE(f.size() == 2);
    CHECK(f.depth(1) == 2.0f); // depths stay float32
    for (int c = 0; c < 3; ++c) {
        CHECK(f.value(1, c) == quantizeToHalf(0.3f));
    }
    CHECK(quantizeToHalf(0.3f) != 0.3f);
}

TEST_CASE("DtexWriter: compression shrinks compressible tiles", "[io][writer]")
{
    DtexWriterSettings s = basicSettings(32, 32, 16);
    VisibilityFunction f(1);
    for (int k = 0; k < 20; ++k) {
        f.appendUniform(static_cast<float>(k), 1.0f - 0.04f * static_cast<float>(k));
    }
    std::uint64_t sizes[3] = {0, 0, 0};
    const TileCompression kinds[3] = {TileCompression::None, TileCompression::Zlib, TileCompression::Zstd};
    for (int k = 0; k < 3; ++k) {
        s.compression = kinds[k];
        TempFile file("compress.dtex");
        DtexWriter writer(file.path, s);
        for (int y = 0; y < 32; ++y) {
            for (int x = 0; x < 32; ++x) {
                writer.writePixel(x, y, f);
            }
        }
        writer.finish();
        sizes[k] = readBytes(file.path).size();
        DeepShadowMap map(file.path);
        CHECK(map.pixelFunction(31, 31) == f);
    }
    CHECK(sizes[1] < sizes[0] / 4);
    CHECK(sizes[2] < sizes[0] / 4);
}

TEST_CASE("DtexWriter: a map whose tiles lie past 4 GiB reads back exactly", "[io][writer][large]")
{
    // A test-only hole of 4.5 GiB before the tiles puts every tile offset above 2^32, so any
    // 32-bit truncation of an offset or size would read the wrong bytes. The hole is sparse:
    // nothing close to 4 GiB is written to disk.
    DtexWriterSettings s = basicSettings(9, 7, 4);
    s.compression = TileCompression::Zlib;
    s.sparseGapBytes = (9ull << 29);
    const RandomMap map = randomMap(77, s, 6, 0.3);
    TempFile file("large.dtex");
    writeMap(file.path, map);
    struct stat st;
    REQUIRE(::stat(file.path.c_str(), &st) == 0);
    CHECK(static_cast<std::uint64_t>(st.st_size) > (1ull << 32));
    CHECK(static_cast<std::uint64_t>(st.st_blocks) * 512u < (64ull << 20)); // really sparse
    const TileSource source(file.path);
    bool anyStored = false;
    for (int t = 0; t < source.tileCount(); ++t) {
        if (!source.isEmpty(t)) {
            CHECK(source.entry(t).offset > (1ull << 32));
            anyStored = true;
        }
    }
    CHECK(anyStored);
    requireSameMap(file.path, map);
}

TEST_CASE("DtexWriter: a region's writer stores only its pixels, streams, and copies stored tiles exactly",
          "[io][writer][region]")
{
    DtexWriterSettings s = basicSettings(23, 17, 5);
    s.compression = TileCompression::Zstd;
    const RandomMap map = randomMap(7, s, 10, 0.0);
    TempFile whole("region_whole.dtex");
    writeMap(whole.path, map);

    // A region that cuts tiles: only its pixels are written, in row order, one at a time.
    s.region = {7, 6, 19, 13};
    TempFile part("region_part.dtex");
    {
        DtexWriter writer(part.path, s);
        for (int y = s.region.y0; y < s.region.y1; ++y) {
            for (int x = s.region.x0; x < s.region.x1; ++x) {
                writer.writePixel(x, y, map.at(x, y));
            }
        }
        CHECK_THROWS_WITH(writer.writePixel(6, 6, map.at(6, 6)), Catch::Contains("outside the region [7, 19) x [6, 13)"));
        // Tiles wholly outside were stored at once and tiles complete with their region's
        // pixels: at most one row of tiles (5 a row) was ever held.
        CHECK(writer.stats().peakBufferedTiles <= 5);
        writer.finish();
    }
    const DeepShadowMap read(part.path), reference(whole.path);
    for (int y = 0; y < s.height; ++y) {
        for (int x = 0; x < s.width; ++x) {
            INFO("pixel " << x << " " << y);
            CHECK(read.pixelFunction(x, y) == (s.region.contains(x, y) ? reference.pixelFunction(x, y)
                                                                        : VisibilityFunction(1)));
        }
    }
    CHECK_THROWS_WITH(DtexWriter(tmpPath("region_bad.dtex"), [&] {
                          DtexWriterSettings bad = s;
                          bad.region = {0, 0, 24, 3};
                          return bad;
                      }()),
                      Catch::Contains("is not inside the 23x17 image"));

    // Every tile copied as stored from the whole map gives the whole map's bytes.
    s.region = {};
    const TileSource source(whole.path);
    TempFile copy("region_copy.dtex");
    {
        DtexWriter writer(copy.path, s);
        for (int i = source.tileCount() - 1; i >= 0; --i) { // any order
            std::vector<std::uint8_t> stored;
            source.loadTile(i, stored);
            writer.writeStoredTile(i, source.entry(i), stored);
        }
        std::vector<std::uint8_t> first;
        source.loadTile(0, first);
        CHECK_THROWS_WITH(writer.writeStoredTile(0, source.entry(0), first),
                          Catch::Contains("written twice"));
        writer.finish();
    }
    CHECK(readBytes(copy.path) == readBytes(whole.path));
    DtexWriter writer(tmpPath("region_wrong.dtex"), s);
    std::vector<std::uint8_t> bytes;
    source.loadTile(1, bytes);
    REQUIRE(!bytes.empty());
    bytes[0] ^= 1;
    CHECK_THROWS_WITH(writer.writeStoredTile(1, source.entry(1), bytes), Catch::Contains("do not match their table entry"));
}
