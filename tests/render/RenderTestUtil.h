#pragma once
// Shared by the render tests: scenes from JSON text, and PNG files read back byte by byte.

#include "scene/SceneFile.h"

#include "../io/IoTestUtil.h"

#include <png.h>

#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

namespace dsm::test {

/// A file in the tests' tmp folder, by name only: the cases of one executable never run at
/// the same time (RESOURCE_LOCK), so each run overwrites the last one's files.
inline std::string scratchPath(const std::string& name) { return std::string(DSM_TEST_TMP_DIR) + "/" + name; }

/// A scene from JSON text, named @a name in messages, relative paths under the tests' tmp folder.
inline Scene sceneFromText(const std::string& text, const std::string& name = "render-test.json")
{
    return parseScene(text, name, DSM_TEST_TMP_DIR);
}

/// A PNG as stored: its header's size, bit depth and colour type, and the samples row by row
/// (16-bit samples in the file's big-endian order put together), read with libpng's low-level
/// reader and no transformations, so nothing the writer's simplified API does is undone.
struct RawPng
{
    int width = 0, height = 0, bitDepth = 0, colorType = 0, channels = 0;
    std::vector<std::uint16_t> samples;
    std::uint16_t at(int x, int y, int c = 0) const
    {
        return samples[(static_cast<std::size_t>(y) * width + x) * channels + c];
    }
};

// libpng reports errors by longjmp: only C structures live between setjmp and the jump.
inline bool readPngStructs(FILE* file, png_structp png, png_infop info)
{
    if (setjmp(png_jmpbuf(png))) {
        return false;
    }
    png_init_io(png, file);
    png_read_png(png, info, PNG_TRANSFORM_IDENTITY, nullptr);
    return true;
}

inline RawPng readRawPng(const std::string& path)
{
    FILE* file = std::fopen(path.c_str(), "rb");
    if (!file) {
        throw std::runtime_error("cannot open " + path);
    }
    png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    png_infop info = png_create_info_struct(png);
    if (!readPngStructs(file, png, info)) {
        png_destroy_read_struct(&png, &info, nullptr);
        std::fclose(file);
        throw std::runtime_error("libpng cannot read " + path);
    }
    RawPng out;
    out.width = static_cast<int>(png_get_image_width(png, info));
    out.height = static_cast<int>(png_get_image_height(png, info));
    out.bitDepth = png_get_bit_depth(png, info);
    out.colorType = png_get_color_type(png, info);
    out.channels = png_get_channels(png, info);
    png_bytepp rows = png_get_rows(png, info);
    for (int y = 0; y < out.height; ++y) {
        for (int k = 0; k < out.width * out.channels; ++k) {
            out.samples.push_back(out.bitDepth == 16
                                      ? static_cast<std::uint16_t>((rows[y][2 * k] << 8) | rows[y][2 * k + 1])
                                      : rows[y][k]);
        }
    }
    png_destroy_read_struct(&png, &info, nullptr);
    std::fclose(file);
    return out;
}

} // namespace dsm::test
