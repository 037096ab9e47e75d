// A DTEX file assembled byte by byte from docs/FORMAT.md, with nothing from io/ but the code
// under test: its own little-endian packing, its own bitwise CRC-32, the offsets as the
// document gives them. The reader must read it; the writer must produce it.

#include "io/DeepShadowMap.h"
#include "io/DtexWriter.h"
#include "io/TileSource.h"

#include <catch2/catch.hpp>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <unistd.h>
#include <vector>

using namespace dsm;

namespace {

using Bytes = std::vector<std::uint8_t>;

std::string tmpFile(const std::string& name)
{
    return std::string(DSM_TEST_TMP_DIR) + "/" + std::to_string(::getpid()) + "_" + name;
}

Bytes readFile(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    return Bytes(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void writeFile(const std::string& path, const Bytes& bytes)
{
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

// CRC-32/ISO-HDLC bit by bit, straight from the definition in FORMAT.md: reflected
// polynomial 0xEDB88320, initial value 0xFFFFFFFF, final XOR 0xFFFFFFFF.
std::uint32_t bitwiseCrc32(const std::uint8_t* data, std::size_t size)
{
    std::uint32_t crc = 0xFFFFFFFFu;
    for (std::size_t i = 0; i < size; ++i) {
        crc ^= data[i];
        for (int bit = 0; bit < 8; ++bit) {
            crc = (crc & 1u) ? (crc >> 1) ^ 0xEDB88320u : crc >> 1;
        }
    }
    return crc ^ 0xFFFFFFFFu;
}

// Little-endian fields, least significant byte first, whatever the host.
void putLE(Bytes& b, std::size_t at, std::uint64_t v, int size)
{
    for (int k = 0; k < size; ++k) {
        b[at + static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(v >> (8 * k));
    }
}
void put16(Bytes& b, std::size_t at, std::uint64_t v) { putLE(b, at, v, 2); }
void put32(Bytes& b, std::size_t at, std::uint64_t v) { putLE(b, at, v, 4); }
void put64(Bytes& b, std::size_t at, std::uint64_t v) { putLE(b, at, v, 8); }
void putF32(Bytes& b, std::size_t at, float f)
{
    std::uint32_t bits;
    std::memcpy(&bits, &f, 4);
    put32(b, at, bits);
}
void putF64(Bytes& b, std::size_t at, double d)
{
    std::uint64_t bits;
    std::memcpy(&bits, &d, 8);
    put64(b, at, bits);
}
std::uint64_t getLE(const Bytes& b, std::size_t at, int size)
{
    std::uint64_t v = 0;
    for (int k = 0; k < size; ++k) {
        v |= static_cast<std::uint64_t>(b[at + static_cast<std::size_t>(k)]) << (8 * k);
    }
    return v;
}

// The hand-chosen content: a 2 x 1 RGB map in one 4 x 4 tile (a boundary tile, so it stores
// only its 2 x 1 real pixels), float32 values, continuous, epsilon 0.125.
// Pixel (0, 0): a step at depth 1.5 from 1 to (0.5, 0.25, 0.75), then a ramp to
// (0.25, 0.125, 0.5) at depth 4. Pixel (1, 0): empty.
const float DEPTHS[3] = {1.5f, 1.5f, 4.0f};
const float VALUES[3][3] = {{1.0f, 1.0f, 1.0f}, {0.5f, 0.25f, 0.75f}, {0.25f, 0.125f, 0.5f}};
// Matrices with a different value in every entry, so a transposed or shifted layout shows.
double worldToLightEntry(int row, int col) { return row == col ? 1.0 : 0.25 * (4 * row + col + 1); }
double lightToRasterEntry(int row, int col) { return row == col ? 2.0 : -0.5 * (4 * row + col + 1); }

// Sizes worked out from FORMAT.md by hand:
//   metadata: one record, key "software" (8 bytes), value "hand" (4): 4 + 4 + 8 + 4 = 20
//   header:   360 + 20 = 380 = tableOffset; table: 1 entry of 48 bytes, to 428 = dataOffset
//   tile:     16 (nodeCount, w, h) + 8 * 2 (pixel offsets) = 32, then pixel 0's record
//             4 + 3 * 4 (depths) + 3 * 3 * 4 (values) = 52 (to 84), pixel 1's record 4 (to 88);
//             the formula 16 + 12 P + N (4 + C b) = 16 + 24 + 3 * 16 = 88 agrees
//   file:     428 + 88 = 516
constexpr std::size_t HEADER_SIZE = 380, TABLE_OFFSET = 380, DATA_OFFSET = 428, TILE_SIZE = 88, FILE_SIZE = 516;

Bytes handTile()
{
    Bytes t(TILE_SIZE, 0);
    put64(t, 0, 3); // nodeCount
    put32(t, 8, 2); // w
    put32(t, 12, 1); // h
    put64(t, 16, 32); // pixelOffset[0] = 16 + 8 P
    put64(t, 24, 84); // pixelOffset[1] = 32 + 52
    put32(t, 32, 3);  // pixel 0: n
    for (std::size_t k = 0; k < 3; ++k) {
        putF32(t, 36 + 4 * k, DEPTHS[k]);
        for (std::size_t c = 0; c < 3; ++c) {
            putF32(t, 48 + 4 * (3 * k + c), VALUES[k][c]); // node-major: index k C + c
        }
    }
    put32(t, 84, 0); // pixel 1: n = 0, empty
    return t;
}

Bytes handFile()
{
    Bytes f(FILE_SIZE, 0);
    const std::uint8_t magic[8] = {0x89, 0x44, 0x53, 0x4D, 0x0D, 0x0A, 0x1A, 0x0A};
    std::memcpy(f.data(), magic, 8);
    put16(f, 8, 1);            // versionMajor
    put16(f, 10, 0);           // versionMinor
    put32(f, 12, 0);           // featureFlags: no compressed tile
    put32(f, 16, HEADER_SIZE); // headerSize
    put32(f, 20, 48);          // tableEntrySize
    put64(f, 24, FILE_SIZE);   // fileSize
    put64(f, 32, TILE_SIZE);   // dataSize: the one tile's storedSize
    put64(f, 40, TABLE_OFFSET);
    put64(f, 48, DATA_OFFSET);
    put32(f, 56, 2); // width
    put32(f, 60, 1); // height
    put32(f, 64, 4); // tileWidth
    put32(f, 68, 4); // tileHeight
    put32(f, 72, 1); // tilesX = ceil(2 / 4)
    put32(f, 76, 1); // tilesY = ceil(1 / 4)
    put32(f, 80, 1); // tileCount
    f[84] = 3;       // channels
    f[85] = 0;       // depthEncoding: f32
    f[86] = 0;       // valueEncoding: f32
    f[87] = 0;       // interpretation: continuous
    putF32(f, 88, 0.125f); // epsilon
    put32(f, 92, 1);       // metadataCount
    for (int row = 0; row < 4; ++row) {
        for (int col = 0; col < 4; ++col) {
            putF64(f, 96 + 8 * static_cast<std::size_t>(4 * row + col), worldToLightEntry(row, col));
            putF64(f, 224 + 8 * static_cast<std::size_t>(4 * row + col), lightToRasterEntry(row, col));
        }
    }
    // Metadata record at 360: keySize, valueSize, key, value.
    put32(f, 360, 8);
    put32(f, 364, 4);
    std::memcpy(f.data() + 368, "software", 8);
    std::memcpy(f.data() + 376, "hand", 4);
    // Tile table entry 0 at tableOffset.
    const Bytes tile = handTile();
    const std::size_t e = TABLE_OFFSET;
    put32(f, e + 0, 0);             // tileX
    put32(f, e + 4, 0);             // tileY
    put64(f, e + 8, DATA_OFFSET);   // offset
    put64(f, e + 16, TILE_SIZE);    // storedSize
    put64(f, e + 24, TILE_SIZE);    // uncompressedSize
    put64(f, e + 32, 3);            // nodeCount
    put32(f, e + 40, bitwiseCrc32(tile.data(), tile.size()));
    f[e + 44] = 0;                  // compression: none; 45-47 reserved, 0
    std::memcpy(f.data() + DATA_OFFSET, tile.data(), tile.size());
    // tableCrc, then headerCrc over [0, 352) and [356, headerSize) (it covers tableCrc).
    put32(f, 356, bitwiseCrc32(f.data() + TABLE_OFFSET, 48));
    Bytes covered(f.begin(), f.begin() + 352);
    covered.insert(covered.end(), f.begin() + 356, f.begin() + HEADER_SIZE);
    put32(f, 352, bitwiseCrc32(covered.data(), covered.size()));
    return f;
}

DtexWriterSettings handSettings()
{
    DtexWriterSettings s;
    s.width = 2;
    s.height = 1;
    s.tileWidth = 4;
    s.tileHeight = 4;
    s.channels = 3;
    s.valueEncoding = ValueEncoding::Float32;
    s.compression = TileCompression::None;
    s.epsilon = 0.125f;
    s.interpretation = Interpretation::Continuous;
    for (int row = 0; row < 4; ++row) {
        for (int col = 0; col < 4; ++col) {
            s.worldToLight.m[static_cast<std::size_t>(row)][static_cast<std::size_t>(col)] = worldToLightEntry(row, col);
            s.lightToRaster.m[static_cast<std::size_t>(row)][static_cast<std::size_t>(col)] = lightToRasterEntry(row, col);
        }
    }
    s.durable = false;
    return s;
}

Bytes writtenFile(const DtexWriterSettings& s, const std::string& name)
{
    const std::string path = tmpFile(name);
    {
        VisibilityFunction p0(3), p1(3);
        for (std::size_t k = 0; k < 3; ++k) {
            p0.append(DEPTHS[k], VALUES[k]);
        }
        DtexWriter writer(path, s);
        writer.writePixel(1, 0, p1); // any order
        writer.writePixel(0, 0, p0);
        writer.finish();
    }
    Bytes bytes = readFile(path);
    std::remove(path.c_str());
    return bytes;
}

} // namespace

TEST_CASE("DTEX bytes: the independent CRC-32 gives the catalogue check value", "[io][format]")
{
    const char* text = "123456789";
    CHECK(bitwiseCrc32(reinterpret_cast<const std::uint8_t*>(text), 9) == 0xCBF43926u);
}

TEST_CASE("DTEX bytes: the reader reads a file assembled by hand from FORMAT.md", "[io][format]")
{
    const std::string path = tmpFile("hand.dtex");
    writeFile(path, handFile());
    struct Remove
    {
        std::string p;
        ~Remove() { std::remove(p.c_str()); }
    } remove{path};

    const TileSource source(path);
    const DtexHeader& h = source.header();
    CHECK(h.versionMajor == 1);
    CHECK(h.headerSize == HEADER_SIZE);
    CHECK(h.fileSize == FILE_SIZE);
    CHECK(h.width == 2);
    CHECK(h.height == 1);
    CHECK(h.tileWidth == 4);
    CHECK(h.channels == 3);
    CHECK(h.valueEncoding == ValueEncoding::Float32);
    CHECK(h.interpretation == Interpretation::Continuous);
    CHECK(h.epsilon == 0.125f);
    REQUIRE(h.metadata.size() == 1);
    CHECK(h.metadata[0].first == "software");
    CHECK(h.metadata[0].second == "hand");
    for (int row = 0; row < 4; ++row) {
        for (int col = 0; col < 4; ++col) {
            INFO("m[" << row << "][" << col << "]");
            CHECK(h.worldToLight.m[static_cast<std::size_t>(row)][static_cast<std::size_t>(col)] ==
                  worldToLightEntry(row, col));
            CHECK(h.lightToRaster.m[static_cast<std::size_t>(row)][static_cast<std::size_t>(col)] ==
                  lightToRasterEntry(row, col));
        }
    }
    REQUIRE(source.tileCount() == 1);
    CHECK(source.entry(0).offset == DATA_OFFSET);
    CHECK(source.entry(0).nodeCount == 3);

    const auto tile = source.loadTile(0, 0);
    REQUIRE(tile->width() == 2);
    REQUIRE(tile->height() == 1);
    const VisibilityFunction p0 = tile->function(0, 0);
    REQUIRE(p0.channels() == 3);
    REQUIRE(p0.size() == 3);
    for (std::size_t k = 0; k < 3; ++k) {
        CHECK(p0.depth(k) == DEPTHS[k]);
        for (int c = 0; c < 3; ++c) {
            CHECK(p0.value(k, c) == VALUES[k][c]);
        }
    }
    CHECK(tile->function(1, 0).empty());

    // Through the renderer-facing API: the hand-chosen values at hand-chosen depths.
    const DeepShadowMap map(path);
    LookupContext ctx;
    float v[3];
    map.pixelVisibility(0, 0, 1.0, v, ctx); // before the step: the first node, 1
    CHECK((v[0] == 1.0f && v[1] == 1.0f && v[2] == 1.0f));
    map.pixelVisibility(0, 0, 1.5, v, ctx); // on the step: the value after it
    CHECK((v[0] == 0.5f && v[1] == 0.25f && v[2] == 0.75f));
    map.pixelVisibility(0, 0, 2.75, v, ctx); // halfway along the ramp from 1.5 to 4
    CHECK(v[0] == Approx(0.375));
    CHECK(v[1] == Approx(0.1875));
    CHECK(v[2] == Approx(0.625));
    map.pixelVisibility(1, 0, 2.75, v, ctx); // the empty pixel
    CHECK((v[0] == 1.0f && v[1] == 1.0f && v[2] == 1.0f));
}

TEST_CASE("DTEX bytes: the writer produces the hand-assembled bytes", "[io][format]")
{
    const Bytes hand = handFile();

    SECTION("with the same metadata, the whole file is identical")
    {
        DtexWriterSettings s = handSettings();
        s.metadata = {{"software", "hand"}};
        const Bytes written = writtenFile(s, "writer_same.dtex");
        REQUIRE(written.size() == hand.size());
        for (std::size_t i = 0; i < hand.size(); ++i) {
            INFO("byte " << i);
            REQUIRE(static_cast<int>(written[i]) == static_cast<int>(hand[i]));
        }
    }

    SECTION("with the writer's own metadata, every specified field matches")
    {
        const Bytes w = writtenFile(handSettings(), "writer_own.dtex");
        REQUIRE(w.size() >= 360);
        // The metadata (the software record) may differ in length: headerSize and everything
        // placed after the header move by the same amount, shift.
        const std::size_t headerSize = static_cast<std::size_t>(getLE(w, 16, 4));
        REQUIRE(headerSize >= 360);
        const std::uint64_t shift = headerSize - HEADER_SIZE; // may wrap: only ever added back
        // Fixed fields that do not depend on the header's length, byte for byte.
        struct Field
        {
            const char* name;
            std::size_t offset, size;
        };
        const Field same[] = {{"magic", 0, 8},       {"versionMajor", 8, 2},  {"versionMinor", 10, 2},
                              {"featureFlags", 12, 4}, {"tableEntrySize", 20, 4}, {"dataSize", 32, 8},
                              {"width..tileCount", 56, 28}, {"channels..interpretation", 84, 4},
                              {"epsilon", 88, 4},     {"worldToLight", 96, 128}, {"lightToRaster", 224, 128}};
        for (const Field& f : same) {
            INFO(f.name << " at " << f.offset);
            CHECK(Bytes(w.begin() + static_cast<long>(f.offset), w.begin() + static_cast<long>(f.offset + f.size)) ==
                  Bytes(hand.begin() + static_cast<long>(f.offset), hand.begin() + static_cast<long>(f.offset + f.size)));
        }
        // Our writer's layout (FORMAT.md): table right after the header, data right after the table.
        CHECK(getLE(w, 24, 8) == w.size());                // fileSize
        CHECK(getLE(w, 24, 8) == FILE_SIZE + shift);
        CHECK(getLE(w, 40, 8) == TABLE_OFFSET + shift);    // tableOffset = headerSize
        CHECK(getLE(w, 48, 8) == DATA_OFFSET + shift);     // dataOffset
        CHECK(getLE(w, 92, 4) >= 1);                       // metadataCount: software at least
        // The metadata records fill the header exactly.
        std::size_t at = 360;
        for (std::uint64_t r = 0; r < getLE(w, 92, 4); ++r) {
            REQUIRE(at + 8 <= headerSize);
            at += 8 + static_cast<std::size_t>(getLE(w, at, 4) + getLE(w, at + 4, 4));
        }
        CHECK(at == headerSize);
        // The table entry: the same as the hand-made one but for the moved tile offset.
        const std::size_t e = TABLE_OFFSET + static_cast<std::size_t>(shift);
        REQUIRE(e + 48 <= w.size());
        CHECK(getLE(w, e + 8, 8) == DATA_OFFSET + shift);
        Bytes entry(w.begin() + static_cast<long>(e), w.begin() + static_cast<long>(e + 48));
        Bytes handEntry(hand.begin() + TABLE_OFFSET, hand.begin() + TABLE_OFFSET + 48);
        put64(entry, 8, 0);
        put64(handEntry, 8, 0);
        CHECK(entry == handEntry); // tile position, sizes, node count, tile CRC, compression, reserved
        // The tile's bytes, exactly.
        const std::size_t d = DATA_OFFSET + static_cast<std::size_t>(shift);
        REQUIRE(d + TILE_SIZE == w.size());
        CHECK(Bytes(w.begin() + static_cast<long>(d), w.end()) == handTile());
        // Both checksums, recomputed here.
        CHECK(getLE(w, 356, 4) == bitwiseCrc32(w.data() + e, 48));
        Bytes covered(w.begin(), w.begin() + 352);
        covered.insert(covered.end(), w.begin() + 356, w.begin() + static_cast<long>(headerSize));
        CHECK(getLE(w, 352, 4) == bitwiseCrc32(covered.data(), covered.size()));
    }
}
