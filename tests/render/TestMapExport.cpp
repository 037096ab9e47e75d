#include "render/MapExport.h"

#include "bake/Bake.h"
#include "core/Error.h"
#include "io/DeepShadowMap.h"
#include "io/DtexWriter.h"

#include <ImfChannelList.h>
#include <ImfDeepFrameBuffer.h>
#include <ImfDeepImageStateAttribute.h>
#include <ImfDeepScanLineInputFile.h>
#include <ImfDoubleAttribute.h>
#include <ImfFloatAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfStandardAttributes.h>
#include <catch2/catch.hpp>

#include "RenderTestUtil.h"

#include <cmath>
#include <algorithm>
#include <filesystem>
#include <map>
#include <random>

using namespace dsm;
using namespace dsm::test;

namespace {

// ---------------------------------------------------------------------------------------
// Maps whose V is known.

// Two slabs of extinction 0.6 under a directional light 10 units above them looking down -y
// (depth 10 - y) over a 4 x 3 window, 16 x 12 pixels of 0.25 units. The light's up is +z, so
// the top rows (z > 0) look through slab A, heights 1 to 3 (depths 7 to 9), and the bottom
// rows through slab B, heights 1 to 2 (depths 8 to 9). Beer-Lambert: inside a slab entered at
// depth z0, V(z) = exp(-0.6 (z - z0)). Stratum-centre samples never fall on z = 0, where the
// slabs meet; epsilon 0 and a 0.01 step keep the stored V within 1e-5 of the exponential
// (exact at the samples, linear between them: step^2 sigma^2 / 8 = 4.5e-6).
const char* const TWO_SLABS = R"({
  "light": {"type": "directional", "from": [0, 10, 0], "to": [0, 0, 0], "up": [0, 0, 1],
            "size": [4, 3], "near": 0, "far": 20},
  "map": {"resolution": [16, 12], "samples": 2, "jitter": false, "filter": {"type": "box", "width": 1},
          "epsilon": 0, "volume_step": 0.01, "tile_size": 8},
  "objects": [
    {"type": "box_volume", "min": [-3, 1, 0], "max": [3, 3, 3], "density": 0.6},
    {"type": "box_volume", "min": [-3, 1, -3], "max": [3, 2, 0], "density": 0.6}
  ]
})";

constexpr double SIGMA = 0.6;

// V at depth z in row j of the two-slab map.
double twoSlabV(int row, double z)
{
    const double z0 = row < 6 ? 7.0 : 8.0, z1 = 9.0;
    return std::exp(-SIGMA * (std::clamp(z, z0, z1) - z0));
}

const std::string& twoSlabMap()
{
    static const std::string path = [] {
        const Scene scene = sceneFromText(TWO_SLABS, "two-slabs.json");
        BakeSettings settings = scene.settings;
        settings.threads = 2;
        const std::string p = scratchPath("two-slabs.dtex");
        bake(scene.bakeScene(), settings, p);
        return p;
    }();
    return path;
}

// A map written node by node: each pixel's function as given, row-major.
void writeNodes(const std::string& path, int width, int height, int channels, Interpretation interpretation,
                const std::vector<VisibilityFunction>& pixels, const Matrix4& worldToLight = Matrix4(),
                const Matrix4& lightToRaster = Matrix4(), float epsilon = 0.0f)
{
    DtexWriterSettings s = basicSettings(width, height, 4);
    s.channels = channels;
    s.interpretation = interpretation;
    s.worldToLight = worldToLight;
    s.lightToRaster = lightToRaster;
    s.epsilon = epsilon;
    DtexWriter writer(path, s);
    for (int y = 0; y < height; ++y) {
        for (int x = 0; x < width; ++x) {
            writer.writePixel(x, y, pixels[static_cast<std::size_t>(y) * width + x]);
        }
    }
    writer.finish();
}

VisibilityFunction grey(std::initializer_list<std::pair<float, float>> nodes)
{
    VisibilityFunction f(1);
    for (const auto& [z, v] : nodes) {
        f.append(z, &v);
    }
    return f;
}

VisibilityFunction constant(float v) { return grey({{1.0f, v}}); }

// ---------------------------------------------------------------------------------------
// Files read back with OpenEXR.

struct FlatExr
{
    int width = 0, height = 0;
    std::vector<std::string> channels;
    std::vector<std::vector<float>> planes; // one per channel, row-major
    double sliceDepth = std::nan("");
};

FlatExr readFlatExr(const std::string& path)
{
    Imf::InputFile file(path.c_str());
    const Imath::Box2i dw = file.header().dataWindow();
    FlatExr out;
    out.width = dw.max.x - dw.min.x + 1;
    out.height = dw.max.y - dw.min.y + 1;
    for (auto it = file.header().channels().begin(); it != file.header().channels().end(); ++it) {
        out.channels.push_back(it.name());
    }
    out.planes.assign(out.channels.size(), std::vector<float>(std::size_t(out.width) * out.height));
    Imf::FrameBuffer fb;
    for (std::size_t c = 0; c < out.channels.size(); ++c) {
        fb.insert(out.channels[c], Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(out.planes[c].data()), sizeof(float),
                                              sizeof(float) * out.width));
    }
    file.setFrameBuffer(fb);
    file.readPixels(dw.min.y, dw.max.y);
    if (const auto* depth = file.header().findTypedAttribute<Imf::DoubleAttribute>("dsmSliceDepth")) {
        out.sliceDepth = depth->value();
    }
    return out;
}

// A deep scanline EXR's samples: per pixel and named channel, the sample values.
struct DeepExr
{
    int width = 0, height = 0;
    Imf::Header header;
    std::vector<unsigned int> counts;
    std::map<std::string, std::vector<std::vector<float>>> channels; // name -> pixel -> samples

    const std::vector<float>& at(const std::string& name, int x, int y) const
    {
        return channels.at(name)[static_cast<std::size_t>(y) * width + x];
    }
};

DeepExr readDeepExr(const std::string& path)
{
    Imf::DeepScanLineInputFile file(path.c_str());
    DeepExr d;
    d.header = file.header();
    const Imath::Box2i dw = d.header.dataWindow();
    REQUIRE(dw.min.x == 0);
    REQUIRE(dw.min.y == 0);
    d.width = dw.max.x + 1;
    d.height = dw.max.y + 1;
    const int w = d.width, h = d.height;
    const std::size_t n = std::size_t(w) * h;
    d.counts.resize(n);
    Imf::DeepFrameBuffer fb;
    fb.insertSampleCountSlice(
        Imf::Slice(Imf::UINT, reinterpret_cast<char*>(d.counts.data()), sizeof(unsigned), sizeof(unsigned) * w));
    file.setFrameBuffer(fb);
    file.readPixelSampleCounts(0, h - 1);
    std::map<std::string, std::vector<float*>> pointers;
    for (auto it = d.header.channels().begin(); it != d.header.channels().end(); ++it) {
        auto& samples = d.channels[it.name()];
        samples.resize(n);
        auto& ptrs = pointers[it.name()];
        ptrs.resize(n);
        for (std::size_t i = 0; i < n; ++i) {
            samples[i].resize(d.counts[i]);
            ptrs[i] = samples[i].data();
        }
        fb.insert(it.name(), Imf::DeepSlice(Imf::FLOAT, reinterpret_cast<char*>(ptrs.data()), sizeof(float*),
                                            sizeof(float*) * w, sizeof(float)));
    }
    file.setFrameBuffer(fb);
    file.readPixelSampleCounts(0, h - 1); // a new frame buffer forgets them
    file.readPixels(0, h - 1);
    return d;
}

// One expected deep sample.
struct Sample
{
    float z, zBack, alpha;
};

void checkSamples(const DeepExr& d, int x, int y, const std::vector<Sample>& expected)
{
    INFO("pixel (" << x << ", " << y << ")");
    REQUIRE(d.counts[static_cast<std::size_t>(y) * d.width + x] == expected.size());
    for (std::size_t k = 0; k < expected.size(); ++k) {
        INFO("sample " << k);
        CHECK(d.at("Z", x, y)[k] == expected[k].z);
        CHECK(d.at("ZBack", x, y)[k] == expected[k].zBack);
        CHECK(d.at("A", x, y)[k] == Approx(expected[k].alpha).margin(1e-6));
    }
}

// The slow obvious reference for V at a node depth: the value of the last node at or before
// it (at a node depth both interpretations give the node's value; a step's later node wins).
double storedV(const VisibilityFunction& f, double z, int c = 0)
{
    double v = f.empty() ? 1.0 : f.value(0, c);
    for (std::size_t k = 0; k < f.size(); ++k) {
        if (f.depth(k) <= z) {
            v = f.value(k, c);
        }
    }
    return v;
}

} // namespace

// =======================================================================================
// writeSlice

TEST_CASE("writeSlice: an EXR slice of two slabs holds exp(-sigma (z - z0)) per pixel", "[render][export]")
{
    const DeepShadowMap map(twoSlabMap());
    REQUIRE(map.width() == 16);
    REQUIRE(map.height() == 12);
    // The conventions the expectation relies on: depth 10 - y from the light, and the top
    // rows at z > 0 (the light's up is +z).
    REQUIRE(map.worldToRaster(Vec3(0.1, 1.5, 1.0)).depth == Approx(8.5));
    REQUIRE(map.worldToRaster(Vec3(0.1, 1.5, 1.0)).y < 6.0);
    REQUIRE(map.worldToRaster(Vec3(0.1, 1.5, -1.0)).y >= 6.0);
    for (double depth : {6.0, 7.5, 8.5, 9.5}) {
        INFO("depth " << depth);
        const std::string path = scratchPath("slab-slice.exr");
        writeSlice(map, depth, path);
        const FlatExr exr = readFlatExr(path);
        REQUIRE(exr.width == 16);
        REQUIRE(exr.height == 12);
        REQUIRE(exr.channels == std::vector<std::string>{"Y"}); // a grey map: one channel
        CHECK(exr.sliceDepth == depth);
        for (int y = 0; y < 12; ++y) {
            for (int x = 0; x < 16; ++x) {
                INFO("pixel (" << x << ", " << y << ")");
                CHECK(exr.planes[0][std::size_t(y) * 16 + x] == Approx(twoSlabV(y, depth)).margin(1e-5));
            }
        }
    }
}

TEST_CASE("writeSlice: an 8-bit PNG slice stores round(255 V), linear", "[render][export]")
{
    // The two slabs at depth 8.5: exp(-0.9) = 0.40657 in the top rows, exp(-0.3) = 0.74082
    // below; 255 V = 103.68 and 188.91, far from a rounding boundary for V's 1e-5.
    const DeepShadowMap map(twoSlabMap());
    const std::string path = scratchPath("slab-slice.png");
    writeSlice(map, 8.5, path);
    const RawPng png = readRawPng(path);
    REQUIRE(png.width == 16);
    REQUIRE(png.height == 12);
    CHECK(png.bitDepth == 8);
    CHECK(png.colorType == PNG_COLOR_TYPE_GRAY);
    for (int y = 0; y < 12; ++y) {
        for (int x = 0; x < 16; ++x) {
            INFO("pixel (" << x << ", " << y << ")");
            CHECK(png.at(x, y) == (y < 6 ? 104 : 189));
        }
    }
}

TEST_CASE("writeSlice: PNG rounding at 8 and 16 bits, and RGB maps, from hand-written nodes", "[render][export]")
{
    // Constant functions (one node: V is constant before the first node and after the last),
    // so V at any depth is the node's value exactly. round() is half away from zero:
    // 0.5 gives 127.5 -> 128 and 32767.5 -> 32768.
    const std::string path = scratchPath("rounding.dtex");
    writeNodes(path, 6, 1, 1, Interpretation::Continuous,
               {constant(1.0f), constant(0.5f), constant(0.25f), constant(0.0f), constant(0.002f), constant(0.998f)});
    const DeepShadowMap map(path);
    writeSlice(map, 3.0, scratchPath("rounding8.png"));
    writeSlice(map, 3.0, scratchPath("rounding16.png"), 16);
    const RawPng p8 = readRawPng(scratchPath("rounding8.png")), p16 = readRawPng(scratchPath("rounding16.png"));
    REQUIRE(p8.bitDepth == 8);
    REQUIRE(p16.bitDepth == 16);
    // 255 V:   255, 127.5, 63.75, 0, 0.51, 254.49
    const std::uint16_t expected8[6] = {255, 128, 64, 0, 1, 254};
    // 65535 V: 65535, 32767.5, 16383.75, 0, 131.07, 65403.93
    const std::uint16_t expected16[6] = {65535, 32768, 16384, 0, 131, 65404};
    for (int x = 0; x < 6; ++x) {
        INFO("pixel " << x);
        CHECK(p8.at(x, 0) == expected8[x]);
        CHECK(p16.at(x, 0) == expected16[x]);
    }

    // RGB: R, G, B in the EXR, and an RGB PNG.
    VisibilityFunction rgb(3);
    const float v[3] = {0.2f, 0.5f, 1.0f};
    rgb.append(1.0f, v);
    VisibilityFunction rgb2(3);
    const float w[3] = {0.0f, 0.75f, 0.125f};
    rgb2.append(1.0f, w);
    writeNodes(scratchPath("rgb.dtex"), 2, 1, 3, Interpretation::Continuous, {rgb, rgb2});
    const DeepShadowMap rgbMap(scratchPath("rgb.dtex"));
    writeSlice(rgbMap, 2.0, scratchPath("rgb.exr"));
    const FlatExr exr = readFlatExr(scratchPath("rgb.exr"));
    std::vector<std::string> names = exr.channels;
    std::sort(names.begin(), names.end());
    REQUIRE(names == std::vector<std::string>{"B", "G", "R"});
    auto plane = [&](const std::string& name) {
        return exr.planes[std::find(exr.channels.begin(), exr.channels.end(), name) - exr.channels.begin()];
    };
    CHECK(plane("R") == std::vector<float>{0.2f, 0.0f});
    CHECK(plane("G") == std::vector<float>{0.5f, 0.75f});
    CHECK(plane("B") == std::vector<float>{1.0f, 0.125f});
    writeSlice(rgbMap, 2.0, scratchPath("rgb.png"));
    const RawPng prgb = readRawPng(scratchPath("rgb.png"));
    REQUIRE(prgb.colorType == PNG_COLOR_TYPE_RGB);
    // 255 V: 51, 127.5, 255 and 0, 191.25, 31.875
    CHECK(std::vector<std::uint16_t>(prgb.samples) == std::vector<std::uint16_t>{51, 128, 255, 0, 191, 32});
}

TEST_CASE("writeSlice: a PNG slice's colour chunks say its samples are linear", "[render][export]")
{
    // MapExport.h: a PNG slice is linear, round(255 V) or round(65535 V), no gamma. A reader
    // that honours the file's colour chunks (libpng's simplified reader asked for linear
    // 16-bit grey here, as colour-managed viewers and image libraries do) must then get V
    // back, within half a step of the file's bit depth. Both are tagged gAMA 1.0 (libpng's
    // simplified writer tagged 8-bit data sRGB: such a reader decoded 128 as 0.216, not 0.5).
    const std::string path = scratchPath("chunks.dtex");
    writeNodes(path, 3, 1, 1, Interpretation::Continuous, {constant(0.25f), constant(0.5f), constant(0.75f)});
    const DeepShadowMap map(path);
    for (int bits : {16, 8}) {
        INFO(bits << "-bit slice");
        const std::string png = scratchPath("chunks" + std::to_string(bits) + ".png");
        writeSlice(map, 2.0, png, bits);
        png_image image{};
        image.version = PNG_IMAGE_VERSION;
        REQUIRE(png_image_begin_read_from_file(&image, png.c_str()) != 0);
        image.format = PNG_FORMAT_LINEAR_Y;
        std::vector<png_uint_16> linear(3);
        REQUIRE(png_image_finish_read(&image, nullptr, linear.data(), 0, nullptr) != 0);
        const double halfStep = 0.5 / ((1 << bits) - 1);
        const double expected[3] = {0.25, 0.5, 0.75};
        for (int x = 0; x < 3; ++x) {
            INFO("pixel " << x);
            CHECK(linear[x] / 65535.0 == Approx(expected[x]).margin(halfStep + 1.0 / 65535));
        }
    }
}

TEST_CASE("writeSlice: refuses other extensions and bit depths with the whole message, writing nothing",
          "[render][export]")
{
    const std::string path = scratchPath("refused.dtex");
    writeNodes(path, 2, 2, 1, Interpretation::Continuous,
               {constant(1.0f), constant(0.5f), constant(0.5f), constant(1.0f)});
    const DeepShadowMap map(path);
    const std::string tif = scratchPath("slice.tif");
    CHECK_THROWS_MATCHES(writeSlice(map, 1.0, tif), ValueError,
                         Catch::Message("cannot write the slice '" + tif + "': expected a .png or .exr file name"));
    CHECK(!std::filesystem::exists(tif));
    const std::string none = scratchPath("slice");
    CHECK_THROWS_MATCHES(writeSlice(map, 1.0, none), ValueError,
                         Catch::Message("cannot write the slice '" + none + "': expected a .png or .exr file name"));
    const std::string png = scratchPath("slice12.png");
    CHECK_THROWS_MATCHES(writeSlice(map, 1.0, png, 12), ValueError,
                         Catch::Message("a PNG slice has 8 or 16 bits per channel, not 12"));
    CHECK(!std::filesystem::exists(png));
    // The extension is read in any case (lowerExtension): .PNG is a PNG.
    writeSlice(map, 1.0, scratchPath("upper.PNG"));
    CHECK(readRawPng(scratchPath("upper.PNG")).at(1, 0) == 128);
}

TEST_CASE("writeSlice and exportDeepExr: refuse maps over 16384 x 16384 pixels before reading them",
          "[render][export]")
{
    // 16385 x 16385 pixels, all empty, in 1024-pixel tiles: a small file, a huge picture.
    DtexWriterSettings s = basicSettings(16385, 16385, 1024);
    const std::string path = scratchPath("huge.dtex");
    DtexWriter(path, s).finish();
    const DeepShadowMap map(path);
    const std::string message = path + " is 16385 x 16385 pixels; ";
    CHECK_THROWS_MATCHES(writeSlice(map, 1.0, scratchPath("huge.png")), ValueError,
                         Catch::Message(message + "a slice supports at most 268435456 (16384 x 16384)"));
    CHECK_THROWS_MATCHES(exportDeepExr(map, scratchPath("huge.exr")), ValueError,
                         Catch::Message(message + "deep EXR export supports at most 268435456 (16384 x 16384)"));
    CHECK(!std::filesystem::exists(scratchPath("huge.png")));
    CHECK(!std::filesystem::exists(scratchPath("huge.exr")));
}

// =======================================================================================
// exportDeepExr

TEST_CASE("exportDeepExr: hand-written nodes become the deep samples the header comment describes",
          "[render][export]")
{
    // Each pixel's samples, worked out from MapExport.h: a segment is a volume sample
    // (Z = z_i, ZBack = z_i+1, A = 1 - V_i+1 / V_i), a step a point sample (Z = ZBack), a
    // first value below 1 a point sample at the first node; segments that block nothing are
    // left out, and everything after V reaches 0.
    const std::vector<VisibilityFunction> pixels = {
        grey({}),                                // (0, 0) empty: no samples
        grey({{5, 1}, {5, 0.6f}}),               // (1, 0) a step at 5
        grey({{2, 1}, {4, 0.5f}}),               // (2, 0) a segment from 2 to 4
        grey({{3, 0.8f}, {6, 0.4f}}),            // (3, 0) 0.2 lost before 3, then a segment
        grey({{1, 1}, {2, 1}, {2, 0.5f}, {7, 0.5f}, {8, 0}, {9, 0}}), // (0, 1) flat parts, then V = 0
        grey({{4, 1}}),                          // (1, 1) blocks nothing
        grey({}), grey({}),                      // (2, 1), (3, 1)
    };
    // A light at (1, 2, 3) looking down +z, raster x = 2 x_light + 2, y = -2 y_light + 1.
    const Matrix4 worldToLight = Matrix4::translate(Vec3(-1, -2, -3));
    const Matrix4 lightToRaster = Matrix4::translate(Vec3(2, 1, 0)) * Matrix4::scale(Vec3(2, -2, 1));
    const std::string map = scratchPath("nodes.dtex"), exr = scratchPath("nodes.exr");
    writeNodes(map, 4, 2, 1, Interpretation::Continuous, pixels, worldToLight, lightToRaster, 0.0125f);
    const DeepExrStats stats = exportDeepExr(DeepShadowMap(map), exr);
    CHECK(stats.samples == 6);
    CHECK(stats.pixels == 4);

    const DeepExr d = readDeepExr(exr);
    REQUIRE(d.width == 4);
    REQUIRE(d.height == 2);
    CHECK(d.channels.size() == 3); // Z, ZBack, A: a grey map
    checkSamples(d, 0, 0, {});
    checkSamples(d, 1, 0, {{5, 5, 0.4f}});
    checkSamples(d, 2, 0, {{2, 4, 0.5f}});
    checkSamples(d, 3, 0, {{3, 3, 0.2f}, {3, 6, 0.5f}});
    checkSamples(d, 0, 1, {{2, 2, 0.5f}, {7, 8, 1.0f}});
    checkSamples(d, 1, 1, {});
    checkSamples(d, 2, 1, {});

    // The header: TIDY samples; the light's matrices in OpenEXR's row-vector convention,
    // checked on a world point: (1.5, 2.5, 7) is (0.5, 0.5, 4) in light space, raster
    // (3, 0), NDC (3 / 4, 0 / 2) with the depth kept as z.
    const auto* state = d.header.findTypedAttribute<Imf::DeepImageStateAttribute>("deepImageState");
    REQUIRE(state);
    CHECK(state->value() == Imf::DIS_TIDY);
    REQUIRE(Imf::hasWorldToCamera(d.header));
    REQUIRE(Imf::hasWorldToNDC(d.header));
    const Imath::V3f p(1.5f, 2.5f, 7.0f);
    const Imath::V3f cam = p * Imf::worldToCamera(d.header), ndc = p * Imf::worldToNDC(d.header);
    CHECK(cam.x == Approx(0.5));
    CHECK(cam.y == Approx(0.5));
    CHECK(cam.z == Approx(4.0));
    CHECK(ndc.x == Approx(0.75));
    CHECK(ndc.y == Approx(0.0).margin(1e-6));
    CHECK(ndc.z == Approx(4.0));
    const auto* eps = d.header.findTypedAttribute<Imf::FloatAttribute>("dsmEpsilon");
    REQUIRE(eps);
    CHECK(eps->value() == 0.0125f);
}

TEST_CASE("exportDeepExr: a discrete map's drops are point samples where they happen", "[render][export]")
{
    // Discrete: V is a staircase, so the drop from V_i to V_i+1 happens at z_i+1.
    writeNodes(scratchPath("discrete.dtex"), 2, 1, 1, Interpretation::Discrete,
               {grey({{1, 0.9f}, {3, 0.6f}, {4, 0.3f}}), grey({{2, 1}, {2, 0.5f}})});
    exportDeepExr(DeepShadowMap(scratchPath("discrete.dtex")), scratchPath("discrete.exr"));
    const DeepExr d = readDeepExr(scratchPath("discrete.exr"));
    checkSamples(d, 0, 0, {{1, 1, 0.1f}, {3, 3, float(1 - 0.6 / 0.9)}, {4, 4, 0.5f}});
    checkSamples(d, 1, 0, {{2, 2, 0.5f}});
}

TEST_CASE("exportDeepExr: an RGB map writes AR, AG, AB and their mean as A", "[render][export]")
{
    // RGB: one segment from 2 to 4 taking V from 1 to (0.5, 0.8, 1): AR 0.5, AG 0.2, AB 0,
    // and A their mean, 0.7 / 3.
    VisibilityFunction rgb(3);
    const float v0[3] = {1, 1, 1}, v1[3] = {0.5f, 0.8f, 1.0f};
    rgb.append(2.0f, v0);
    rgb.append(4.0f, v1);
    writeNodes(scratchPath("rgb-deep.dtex"), 1, 1, 3, Interpretation::Continuous, {rgb});
    exportDeepExr(DeepShadowMap(scratchPath("rgb-deep.dtex")), scratchPath("rgb-deep.exr"));
    const DeepExr r = readDeepExr(scratchPath("rgb-deep.exr"));
    CHECK(r.channels.size() == 6);
    checkSamples(r, 0, 0, {{2, 4, 0.7f / 3.0f}});
    CHECK(r.at("AR", 0, 0) == std::vector<float>{0.5f});
    CHECK(r.at("AG", 0, 0)[0] == Approx(0.2).margin(1e-6));
    CHECK(r.at("AB", 0, 0) == std::vector<float>{0.0f});
}

TEST_CASE("exportDeepExr: compositing the samples front to back gives 1 - V at every node depth",
          "[render][export]")
{
    // OpenEXR's deep compositing ("Interpreting OpenEXR Deep Pixels"): samples sorted front to
    // back combine as A_acc = A_acc + (1 - A_acc) A_k, so what passes is prod (1 - A_k) over the
    // samples ending at or before z. That must be V at every node depth of every pixel, read
    // from the stored nodes by a linear scan (storedV), on random maps of both interpretations.
    for (Interpretation interpretation : {Interpretation::Continuous, Interpretation::Discrete}) {
        INFO("interpretation " << int(interpretation));
        RandomMap random = randomMap(11 + int(interpretation), basicSettings(16, 16, 8), 8, 0.2);
        random.settings.interpretation = interpretation;
        const std::string map = scratchPath("random-deep.dtex"), exr = scratchPath("random-deep.exr");
        writeMap(map, random);
        exportDeepExr(DeepShadowMap(map), exr);
        const DeepExr d = readDeepExr(exr);
        std::uint64_t samples = 0;
        for (int y = 0; y < 16; ++y) {
            for (int x = 0; x < 16; ++x) {
                INFO("pixel (" << x << ", " << y << ")");
                const VisibilityFunction& f = random.at(x, y);
                const std::vector<float>&z = d.at("Z", x, y), &zBack = d.at("ZBack", x, y), &a = d.at("A", x, y);
                samples += z.size();
                // TIDY: each sample in order, none overlapping the next.
                for (std::size_t k = 0; k < z.size(); ++k) {
                    CHECK(z[k] <= zBack[k]);
                    CHECK((k + 1 == z.size() || zBack[k] <= z[k + 1]));
                    CHECK((a[k] > 0.0f && a[k] <= 1.0f));
                }
                for (std::size_t n = 0; n < f.size(); ++n) {
                    const double depth = f.depth(n);
                    double passes = 1.0;
                    for (std::size_t k = 0; k < z.size() && zBack[k] <= depth; ++k) {
                        passes *= 1.0 - a[k];
                    }
                    CHECK(1.0 - passes == Approx(1.0 - storedV(f, depth)).margin(1e-5));
                }
            }
        }
        CHECK(samples > 16 * 16); // most pixels have several
    }
}
