#include "render/MapExport.h"

#include "core/Error.h"
#include "core/Strings.h"
#include "io/TemporaryFile.h"

#include <ImfChannelList.h>
#include <ImfDeepFrameBuffer.h>
#include <ImfDeepScanLineOutputFile.h>
#include <ImfDeepImageStateAttribute.h>
#include <ImfDoubleAttribute.h>
#include <ImfFloatAttribute.h>
#include <ImfStandardAttributes.h>
#include <ImfStringAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfOutputFile.h>
#include <ImfPartType.h>
#include <png.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <cerrno>
#include <filesystem>
#include <unistd.h>

namespace dsm {

namespace {

// One pixel's deep samples, channel-major: z, zBack, then one alpha list per channel.
struct PixelSamples
{
    std::vector<float> z, zBack, alpha[3];
};

void pixelSamples(const VisibilityFunction& f, int channels, bool discrete, PixelSamples& out)
{
    out.z.clear();
    out.zBack.clear();
    for (auto& a : out.alpha) {
        a.clear();
    }
    // V is constant before the first node (docs/CORE.md): a first value below 1 (a compressed
    // soft edge) is light already lost there, a point sample at the first node's depth.
    if (!f.empty()) {
        bool blocks = false;
        float a[3] = {0, 0, 0};
        for (int c = 0; c < channels; ++c) {
            a[c] = static_cast<float>(std::clamp(1.0 - double(f.value(0, c)), 0.0, 1.0));
            blocks = blocks || a[c] > 0.0f;
        }
        if (blocks) {
            out.z.push_back(f.depth(0));
            out.zBack.push_back(f.depth(0));
            for (int c = 0; c < channels; ++c) {
                out.alpha[c].push_back(a[c]);
            }
        }
    }
    for (std::size_t i = 0; i + 1 < f.size(); ++i) {
        bool blocks = false, lit = false;
        float a[3] = {0, 0, 0};
        for (int c = 0; c < channels; ++c) {
            const double v0 = f.value(i, c), v1 = f.value(i + 1, c);
            lit = lit || v0 > 0.0;
            if (v0 > 0.0) {
                a[c] = static_cast<float>(std::clamp(1.0 - v1 / v0, 0.0, 1.0));
                blocks = blocks || a[c] > 0.0f;
            }
        }
        if (!lit) {
            break; // nothing reaches further
        }
        if (!blocks) {
            continue;
        }
        // Read as a staircase (discrete), V drops at the next node: a point sample there.
        out.z.push_back(discrete ? f.depth(i + 1) : f.depth(i));
        out.zBack.push_back(f.depth(i + 1));
        for (int c = 0; c < channels; ++c) {
            out.alpha[c].push_back(a[c]);
        }
    }
}

// Pictures and deep EXRs of every pixel: refuse sizes no image tool would open, before
// walking 2^40 pixels of a legal but enormous map.
void checkPictureSize(const DeepShadowMap& map, const char* what)
{
    constexpr std::uint64_t MAX_PIXELS = 1ull << 28; // 16384 x 16384
    const std::uint64_t pixels = static_cast<std::uint64_t>(map.width()) * map.height();
    if (pixels > MAX_PIXELS) {
        DSM_THROW(ValueError, map.path() << " is " << map.width() << " x " << map.height() << " pixels; " << what
                                         << " supports at most 268435456 (16384 x 16384)");
    }
}

} // namespace

DeepExrStats exportDeepExr(const DeepShadowMap& map, const std::string& path)
{
    checkPictureSize(map, "deep EXR export");
    const int w = map.width(), h = map.height(), channels = map.channels();
    DeepExrStats stats;
    const std::string temp = temporaryPathFor(path);
    try {
        Imf::Header header(w, h);
        header.setType(Imf::DEEPSCANLINE);
        header.compression() = Imf::ZIPS_COMPRESSION;
        header.channels().insert("Z", Imf::Channel(Imf::FLOAT));
        header.channels().insert("ZBack", Imf::Channel(Imf::FLOAT));
        const char* alphaNames[3] = {"AR", "AG", "AB"};
        header.channels().insert("A", Imf::Channel(Imf::FLOAT));
        if (channels == 3) {
            for (const char* n : alphaNames) {
                header.channels().insert(n, Imf::Channel(Imf::FLOAT));
            }
        }
        // A map under a far light stores depth from its depth origin (docs/FORMAT.md); Z is
        // written as stored, where float keeps its precision, and the origin goes beside it.
        for (const auto& [key, value] : map.metadata()) {
            if (key == "depth_origin") {
                header.insert("dsmDepthOrigin", Imf::DoubleAttribute(std::strtod(value.c_str(), nullptr)));
            }
        }
        // What a compositor or renderer needs to use it as a shadow. The samples are sorted
        // and never overlap (a point sample ends where the next begins): TIDY, where an absent
        // deepImageState reads as MESSY. The light's matrices as the standard attributes, in
        // OpenEXR's row-vector convention (p' = p M, the transpose of ours): worldToCamera is
        // the map's light space (the light looks down +z, RenderMan's camera space; z is the
        // stored depth, Z), worldToNDC adds the raster transform scaled to [0, 1] (y down).
        header.insert("deepImageState", Imf::DeepImageStateAttribute(Imf::DIS_TIDY));
        auto imath = [](const Matrix4& m) {
            Imath::M44f out;
            for (int r = 0; r < 4; ++r) {
                for (int c = 0; c < 4; ++c) {
                    out[c][r] = static_cast<float>(m.m[r][c]);
                }
            }
            return out;
        };
        const Matrix4 toNdc = Matrix4::scale(Vec3(1.0 / w, 1.0 / h, 1.0)) * map.lightToRaster() * map.worldToLight();
        Imf::addWorldToCamera(header, imath(map.worldToLight()));
        Imf::addWorldToNDC(header, imath(toNdc));
        header.insert("dsmEpsilon", Imf::FloatAttribute(map.header().epsilon));
        header.insert("dsmInterpretation", Imf::StringAttribute(toString(map.header().interpretation)));
        Imf::DeepScanLineOutputFile file(temp.c_str(), header);
        // One scanline at a time: memory stays at one row of samples.
        std::vector<unsigned int> counts(static_cast<std::size_t>(w));
        std::vector<PixelSamples> row(static_cast<std::size_t>(w));
        std::vector<std::vector<float>> mean(static_cast<std::size_t>(w));
        std::vector<float*> zPtr(w), zBackPtr(w), aPtr(w), cPtr[3] = {std::vector<float*>(w), std::vector<float*>(w),
                                                                       std::vector<float*>(w)};
        for (int y = 0; y < h; ++y) {
            for (int x = 0; x < w; ++x) {
                PixelSamples& s = row[x];
                pixelSamples(map.pixelFunction(x, y), channels, map.interpretation() == Interpretation::Discrete, s);
                counts[x] = static_cast<unsigned int>(s.z.size());
                stats.samples += s.z.size();
                stats.pixels += !s.z.empty();
                mean[x].resize(s.z.size());
                for (std::size_t k = 0; k < s.z.size(); ++k) {
                    mean[x][k] = channels == 3 ? (s.alpha[0][k] + s.alpha[1][k] + s.alpha[2][k]) / 3.0f : s.alpha[0][k];
                }
                zPtr[x] = s.z.data();
                zBackPtr[x] = s.zBack.data();
                aPtr[x] = mean[x].data();
                for (int c = 0; c < 3 && channels == 3; ++c) {
                    cPtr[c][x] = s.alpha[c].data();
                }
            }
            // Slices address pixel (x, y) at base + x * xStride + y * yStride: shift the base
            // back by y rows (in integer arithmetic) so that row y lands on our one-row arrays.
            auto base = [&](void* first, std::size_t stride) {
                return reinterpret_cast<char*>(reinterpret_cast<std::uintptr_t>(first) - std::size_t(y) * w * stride);
            };
            Imf::DeepFrameBuffer fb;
            fb.insertSampleCountSlice(Imf::Slice(Imf::UINT, base(counts.data(), sizeof(unsigned int)),
                                                 sizeof(unsigned int), sizeof(unsigned int) * w));
            auto deepSlice = [&](const char* name, std::vector<float*>& ptrs) {
                fb.insert(name, Imf::DeepSlice(Imf::FLOAT, base(ptrs.data(), sizeof(float*)), sizeof(float*),
                                               sizeof(float*) * w, sizeof(float)));
            };
            deepSlice("Z", zPtr);
            deepSlice("ZBack", zBackPtr);
            deepSlice("A", aPtr);
            if (channels == 3) {
                for (int c = 0; c < 3; ++c) {
                    deepSlice(alphaNames[c], cPtr[c]);
                }
            }
            file.setFrameBuffer(fb);
            file.writePixels(1);
        }
    } catch (const dsm::Error&) {
        std::remove(temp.c_str());
        throw;
    } catch (const std::exception& e) {
        std::remove(temp.c_str());
        DSM_THROW(IoError, "cannot write deep EXR '" << path << "': " << e.what());
    }
    renameIntoPlace(temp, path);
    return stats;
}

namespace {

// An 8-bit PNG of linear samples, tagged as such (gAMA 1.0). libpng's simplified writer tags
// 8-bit data sRGB, so colour-managed readers would decode 128 as 0.216 instead of 0.5. Returns
// libpng's message on failure, "" on success.
std::string writeLinearPng8(const std::string& path, int width, int height, int channels,
                            const std::vector<unsigned char>& bytes)
{
    std::FILE* file = std::fopen(path.c_str(), "wb");
    if (!file) {
        return std::strerror(errno);
    }
    static thread_local char message[256];
    message[0] = 0;
    png_structp png = png_create_write_struct(
        PNG_LIBPNG_VER_STRING, nullptr,
        [](png_structp p, png_const_charp m) {
            std::snprintf(message, sizeof message, "%s", m);
            png_longjmp(p, 1);
        },
        [](png_structp, png_const_charp) {}); // warnings: nothing for a user to act on
    png_infop info = png ? png_create_info_struct(png) : nullptr;
    if (!png || !info) {
        png_destroy_write_struct(&png, &info);
        std::fclose(file);
        return "libpng cannot start a PNG";
    }
    if (setjmp(png_jmpbuf(png))) { // a libpng error: nothing with a destructor is live here
        png_destroy_write_struct(&png, &info);
        std::fclose(file);
        return message;
    }
    png_init_io(png, file);
    png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), 8,
                 channels == 3 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_set_gAMA(png, info, 1.0);
    png_write_info(png, info);
    const std::size_t stride = static_cast<std::size_t>(width) * static_cast<std::size_t>(channels);
    for (int y = 0; y < height; ++y) {
        png_write_row(png, bytes.data() + static_cast<std::size_t>(y) * stride);
    }
    png_write_end(png, nullptr);
    png_destroy_write_struct(&png, &info);
    return std::fclose(file) == 0 ? "" : std::strerror(errno);
}

} // namespace

void writeSlice(const DeepShadowMap& map, double depth, const std::string& path, int bits)
{
    checkPictureSize(map, "a slice");
    const std::string ext = lowerExtension(path);
    const bool exr = ext == ".exr";
    if (!exr && ext != ".png") {
        DSM_THROW(ValueError, "cannot write the slice '" << path << "': expected a .png or .exr file name");
    }
    if (!exr && bits != 8 && bits != 16) {
        DSM_THROW(ValueError, "a PNG slice has 8 or 16 bits per channel, not " << bits);
    }
    const int w = map.width(), h = map.height(), channels = map.channels();
    const std::size_t n = std::size_t(w) * h * channels;
    std::vector<float> values(n);
    LookupContext context;
    float v[3];
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            map.pixelVisibility(x, y, depth, v, context);
            for (int c = 0; c < channels; ++c) {
                values[(std::size_t(y) * w + x) * channels + c] = std::clamp(v[c], 0.0f, 1.0f);
            }
        }
    }
    // Written beside the destination and renamed into place: never a half-written file.
    const std::string temp = temporaryPathFor(path);
    try {
        if (exr) {
            // Float V as it is: Y for a grey map, R, G, B for an RGB one.
            Imf::Header header(w, h);
            const char* names[3] = {"R", "G", "B"};
            for (int c = 0; c < channels; ++c) {
                header.channels().insert(channels == 3 ? names[c] : "Y", Imf::Channel(Imf::FLOAT));
            }
            header.insert("dsmSliceDepth", Imf::DoubleAttribute(depth));
            Imf::OutputFile file(temp.c_str(), header);
            Imf::FrameBuffer fb;
            for (int c = 0; c < channels; ++c) {
                fb.insert(channels == 3 ? names[c] : "Y",
                          Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(values.data() + c), sizeof(float) * channels,
                                     sizeof(float) * channels * w));
            }
            file.setFrameBuffer(fb);
            file.writePixels(h);
        } else {
            // V is linear: 8 bits store round(255 V), 16 bits round(65535 V), no gamma.
            png_image png{};
            png.version = PNG_IMAGE_VERSION;
            png.width = static_cast<png_uint_32>(w);
            png.height = static_cast<png_uint_32>(h);
            png.format = (channels == 3 ? PNG_FORMAT_RGB : PNG_FORMAT_GRAY) | (bits == 16 ? PNG_FORMAT_FLAG_LINEAR : 0);
            bool written;
            if (bits == 16) {
                std::vector<png_uint_16> words(n);
                for (std::size_t i = 0; i < n; ++i) {
                    words[i] = static_cast<png_uint_16>(std::lround(values[i] * 65535.0f));
                }
                written = png_image_write_to_file(&png, temp.c_str(), 0, words.data(), 0, nullptr) != 0;
            } else {
                std::vector<unsigned char> bytes(n);
                for (std::size_t i = 0; i < n; ++i) {
                    bytes[i] = static_cast<unsigned char>(std::lround(values[i] * 255.0f));
                }
                const std::string failed = writeLinearPng8(temp, w, h, channels, bytes);
                if (!failed.empty()) {
                    DSM_THROW(IoError, "cannot write PNG '" << path << "': " << failed);
                }
                written = true;
            }
            if (!written) {
                DSM_THROW(IoError, "cannot write PNG '" << path << "': " << png.message);
            }
        }
    } catch (const Error&) {
        std::remove(temp.c_str());
        throw;
    } catch (const std::exception& e) {
        std::remove(temp.c_str());
        DSM_THROW(IoError, "cannot write '" << path << "': " << e.what());
    }
    renameIntoPlace(temp, path);
}

} // namespace dsm
