#pragma once
// Helpers shared by the io tests: random maps, temporary paths, byte-level file surgery.

#include "core/ByteOrder.h"
#include "core/TransmittanceFunction.h"
#include "io/Crc32.h"
#include "io/DtexFormat.h"
#include "io/DtexWriter.h"
#include "io/Half.h"

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <unistd.h>
#include <vector>

namespace dsm {
namespace test {

inline std::string tmpPath(const std::string& name)
{
    return std::string(DSM_TEST_TMP_DIR) + "/" + std::to_string(::getpid()) + "_" + name;
}

/// Removes a file when the test ends, however it ends.
struct TempFile
{
    std::string path;
    explicit TempFile(const std::string& name) : path(tmpPath(name)) { std::remove(path.c_str()); }
    ~TempFile() { std::remove(path.c_str()); }
};

/// A random valid visibility function: sorted depths with some steps (repeated depths),
/// values non-increasing in [0, 1]; sometimes empty.
inline VisibilityFunction randomFunction(std::mt19937& rng, int channels, int maxNodes, double emptyChance = 0.2,
                                         bool half = false)
{
    std::uniform_real_distribution<float> u01(0.0f, 1.0f);
    VisibilityFunction f(channels);
    if (u01(rng) < emptyChance) {
        return f;
    }
    const int n = std::uniform_int_distribution<int>(1, maxNodes)(rng);
    float z = u01(rng) * 10.0f;
    float v[3] = {1.0f, 1.0f, 1.0f};
    for (int k = 0; k < n; ++k) {
        if (k > 0 && u01(rng) > 0.3f) {
            z += u01(rng) * 2.0f; // else a step: same depth again
        }
        float out[3] = {1.0f, 1.0f, 1.0f};
        for (int c = 0; c < channels; ++c) {
            v[c] *= 0.7f + 0.3f * u01(rng);
            out[c] = half ? quantizeToHalf(v[c]) : v[c];
        }
        f.append(z, out);
    }
    return f;
}

struct RandomMap
{
    DtexWriterSettings settings;
    std::vector<VisibilityFunction> pixels; // row-major, width * height

    const VisibilityFunction& at(int x, int y) const
    {
        return pixels[static_cast<std::size_t>(y) * static_cast<std::size_t>(settings.width) + static_cast<std::size_t>(x)];
    }
};

inline RandomMap randomMap(std::uint32_t seed, const DtexWriterSettings& settings, int maxNodes = 8,
                           double emptyChance = 0.2)
{
    std::mt19937 rng(seed);
    RandomMap map;
    map.settings = settings;
    const bool half = settings.valueEncoding == ValueEncoding::Float16;
    for (int i = 0; i < settings.width * settings.height; ++i) {
        map.pixels.push_back(randomFunction(rng, settings.channels, maxNodes, emptyChance, half));
    }
    return map;
}

inline DtexWriterSettings basicSettings(int width, int height, int tile = 4)
{
    DtexWriterSettings s;
    s.width = width;
    s.height = height;
    s.tileWidth = tile;
    s.tileHeight = tile;
    s.durable = false;
    return s;
}

/// Writes @a map pixel by pixel in row-major order.
inline void writeMap(const std::string& path, const RandomMap& map)
{
    DtexWriter writer(path, map.settings);
    for (int y = 0; y < map.settings.height; ++y) {
        for (int x = 0; x < map.settings.width; ++x) {
            writer.writePixel(x, y, map.at(x, y));
        }
    }
    writer.finish();
}

inline std::vector<std::uint8_t> readBytes(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

inline void writeBytes(const std::string& path, const std::vector<std::uint8_t>& bytes)
{
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

/// Offset of tile table entry @a i in a file's bytes.
inline std::size_t entryOffset(const std::vector<std::uint8_t>& bytes, std::size_t i)
{
    return static_cast<std::size_t>(detail::getU64(bytes.data() + dtexoffset::TABLE_OFFSET)) +
           i * detail::getU32(bytes.data() + dtexoffset::TABLE_ENTRY_SIZE);
}

/// Recomputes tile @a i's checksum in the table (after editing its bytes).
inline void fixTileCrc(std::vector<std::uint8_t>& bytes, std::size_t i)
{
    const std::size_t e = entryOffset(bytes, i);
    const std::uint64_t offset = detail::getU64(bytes.data() + e + 8);
    const std::uint64_t size = detail::getU64(bytes.data() + e + 16);
    detail::putU32(bytes.data() + e + 40, crc32(bytes.data() + offset, static_cast<std::size_t>(size)));
}

/// Recomputes the table and header checksums, so a crafted file passes them and reaches
/// the check under test.
inline void fixChecksums(std::vector<std::uint8_t>& bytes)
{
    std::uint8_t* p = bytes.data();
    const std::uint32_t headerSize = detail::getU32(p + dtexoffset::HEADER_SIZE);
    const std::uint64_t tableOffset = detail::getU64(p + dtexoffset::TABLE_OFFSET);
    const std::uint64_t tableBytes =
        static_cast<std::uint64_t>(detail::getU32(p + dtexoffset::TILE_COUNT)) * detail::getU32(p + dtexoffset::TABLE_ENTRY_SIZE);
    if (tableOffset + tableBytes <= bytes.size()) {
        detail::putU32(p + dtexoffset::TABLE_CRC, crc32(p + tableOffset, static_cast<std::size_t>(tableBytes)));
    }
    if (headerSize <= bytes.size()) {
        detail::putU32(p + dtexoffset::HEADER_CRC, headerChecksum(p, headerSize));
    }
}

} // namespace test
} // namespace dsm
