// dsm slice and dsm export end to end: pictures of V at one depth, and the map as a deep
// OpenEXR that OpenEXR's own reader and checker (and OpenImageIO, if installed) read back.

#include "CliFixtures.h"
#include "CliTestUtil.h"

#include <ImfCheckFile.h>
#include <ImfDeepFrameBuffer.h>
#include <ImfDeepImageStateAttribute.h>
#include <ImfDeepScanLineInputFile.h>
#include <ImfDoubleAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfRgbaFile.h>
#include <ImfStandardAttributes.h>
#include <ImfStringAttribute.h>
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>

using namespace dsm::test;
using nlohmann::json;

namespace {

// A grey deep scanline EXR read back: per pixel, its samples' Z, ZBack and A.
struct DeepExr
{
    int width = 0, height = 0;
    std::vector<unsigned int> counts;
    std::vector<std::vector<float>> z, zBack, alpha;
};

DeepExr readDeepExr(const std::string& path)
{
    Imf::DeepScanLineInputFile file(path.c_str());
    const Imath::Box2i dw = file.header().dataWindow();
    DeepExr d;
    d.width = dw.max.x - dw.min.x + 1;
    d.height = dw.max.y - dw.min.y + 1;
    const int w = d.width, h = d.height;
    d.counts.resize(static_cast<std::size_t>(w) * h);
    Imf::DeepFrameBuffer fb;
    fb.insertSampleCountSlice(
        Imf::Slice(Imf::UINT, reinterpret_cast<char*>(d.counts.data()), sizeof(unsigned), sizeof(unsigned) * w));
    file.setFrameBuffer(fb);
    file.readPixelSampleCounts(0, h - 1);
    d.z.resize(d.counts.size());
    d.zBack.resize(d.counts.size());
    d.alpha.resize(d.counts.size());
    std::vector<float*> zp(d.counts.size()), zbp(d.counts.size()), ap(d.counts.size());
    for (std::size_t i = 0; i < d.counts.size(); ++i) {
        d.z[i].resize(d.counts[i]);
        d.zBack[i].resize(d.counts[i]);
        d.alpha[i].resize(d.counts[i]);
        zp[i] = d.z[i].data();
        zbp[i] = d.zBack[i].data();
        ap[i] = d.alpha[i].data();
    }
    auto slice = [&](std::vector<float*>& pointers) {
        return Imf::DeepSlice(Imf::FLOAT, reinterpret_cast<char*>(pointers.data()), sizeof(float*),
                              sizeof(float*) * w, sizeof(float));
    };
    fb.insert("Z", slice(zp));
    fb.insert("ZBack", slice(zbp));
    fb.insert("A", slice(ap));
    file.setFrameBuffer(fb);
    file.readPixelSampleCounts(0, h - 1); // a new frame buffer forgets them
    file.readPixels(0, h - 1);
    return d;
}

// The slab map exported once, as deep.exr.
std::string exportedSlab()
{
    static std::string exr;
    if (exr.empty()) {
        const std::string path = tmpPath("deep.exr");
        const RunResult r = runDsm("export '" + bakedSlabMap() + "' -o '" + path + "'");
        INFO(r.err);
        REQUIRE(r.code == 0);
        exr = path;
    }
    return exr;
}

} // namespace

TEST_CASE("dsm slice writes V at a depth as an 8-bit PNG, silently", "[apps][slice]")
{
    const std::string png = tmpPath("slice.png");
    const RunResult r = runDsm("slice '" + bakedSlabMap() + "' --depth 8 -o '" + png + "'");
    REQUIRE(r.code == 0);
    CHECK(r.out.empty());
    CHECK(r.err.empty());
    CHECK(readText(png).substr(1, 3) == "PNG");
}

TEST_CASE("dsm slice writes V at a depth as a float EXR", "[apps][slice]")
{
    // Behind the card and the slab (depth 9.5) V is 0.5 exp(-1) everywhere in the window.
    const std::string exr = tmpPath("slice.exr");
    const RunResult r = runDsm("slice '" + bakedSlabMap() + "' --depth 9.5 -o '" + exr + "'");
    INFO(r.err);
    REQUIRE(r.code == 0);
    Imf::RgbaInputFile in(exr.c_str()); // a Y channel reads as grey
    const Imath::Box2i dw = in.dataWindow();
    CHECK(dw.max.x == 15);
    std::vector<Imf::Rgba> pixels(16 * 16);
    in.setFrameBuffer(pixels.data(), 1, 16);
    in.readPixels(dw.min.y, dw.max.y);
    CHECK(float(pixels[8 * 16 + 8].g) == Approx(BEHIND_BOTH).epsilon(1e-3)); // half precision
}

TEST_CASE("dsm slice --bits 16 writes a 16-bit grey PNG", "[apps][slice]")
{
    const std::string path = tmpPath("slice16.png");
    REQUIRE(runDsm("slice '" + bakedSlabMap() + "' --depth 9.5 --bits 16 -o '" + path + "'").code == 0);
    const std::string png = readText(path);
    // IHDR: width, height, then bit depth 16, colour type 0 (grey).
    REQUIRE(png.size() > 26);
    CHECK(int(static_cast<unsigned char>(png[24])) == 16);
    CHECK(int(static_cast<unsigned char>(png[25])) == 0);
}

TEST_CASE("dsm slice refuses --bits other than 8 or 16", "[apps][slice][errors]")
{
    const RunResult r = runDsm("slice '" + bakedSlabMap() + "' --depth 9.5 --bits 12 -o '" + tmpPath("slice12.png") + "'");
    CHECK(r.code == 2);
    CHECK(r.err == "dsm: --bits: 12 not in {8,16} (see dsm slice --help)\n");
}

TEST_CASE("dsm slice refuses an image that is not .png or .exr, writing nothing", "[apps][slice][errors]")
{
    for (const char* depth : {"9.5", "5"}) {
        INFO("--depth " << depth);
        const std::string tif = tmpPath("slice-bad.tif");
        const RunResult r = runDsm("slice '" + bakedSlabMap() + "' --depth " + depth + " -o '" + tif + "'");
        CHECK(r.code == 2);
        CHECK(r.err == "dsm: -o " + tif + ": slices are written as .png or .exr files (see dsm slice --help)\n");
        CHECK(!std::filesystem::exists(tif));
    }
}

TEST_CASE("dsm export says how many deep samples it wrote in how many pixels", "[apps][export]")
{
    const std::string exr = tmpPath("deep-said.exr");
    const RunResult r = runDsm("export '" + bakedSlabMap() + "' -o '" + exr + "'");
    REQUIRE(r.code == 0);
    CHECK(r.err.empty());
    // 202 samples a pixel: the card, 200 volume steps and the ground.
    CHECK(r.out == "exported " + exr + ": 51712 deep samples in 256 pixels\n");
}

TEST_CASE("dsm export --json says what it wrote as one object", "[apps][export][json]")
{
    const std::string exr = tmpPath("slice-deep.exr");
    const RunResult r = runDsm("export '" + bakedSlabMap() + "' -o '" + exr + "' --json");
    REQUIRE(r.code == 0);
    const json e = json::parse(r.out);
    CHECK(e == json{{"output", exr}, {"pixels_with_samples", 256}, {"pixels_without_samples", 0}, {"samples", 51712}});
    CHECK(e["pixels_with_samples"].get<int>() + e["pixels_without_samples"].get<int>() == 256);
}

TEST_CASE("dsm export's samples composite back to the pixel's visibility", "[apps][export]")
{
    const DeepExr deep = readDeepExr(exportedSlab());
    REQUIRE(deep.width == 16);
    // The first sample is the quad (a point sample at depth 5, A = 0.5), then volume samples,
    // then the ground.
    const int p = 8 * deep.width + 8;
    REQUIRE(deep.counts[p] >= 3);
    CHECK(deep.z[p][0] == Approx(5.0));
    CHECK(deep.zBack[p][0] == deep.z[p][0]);
    CHECK(deep.alpha[p][0] == Approx(0.5));
    double transmitted = 1.0;
    for (unsigned k = 0; k < deep.counts[p]; ++k) {
        CHECK(deep.zBack[p][k] >= deep.z[p][k]);
        if (deep.zBack[p][k] <= 9.0f + 1e-4f) {
            transmitted *= 1.0 - deep.alpha[p][k];
        }
    }
    CHECK(transmitted == Approx(BEHIND_BOTH).margin(1e-4)); // the ground at depth 10.5 blocks the rest
}

TEST_CASE("dsm export's deep EXR passes OpenEXR's checker", "[apps][export]")
{
    CHECK_FALSE(Imf::checkOpenEXRFile(exportedSlab().c_str()));
}

TEST_CASE("dsm export's header says the deep image is tidy and continuous", "[apps][export]")
{
    Imf::DeepScanLineInputFile file(exportedSlab().c_str());
    const Imf::Header& header = file.header();
    const auto* state = header.findTypedAttribute<Imf::DeepImageStateAttribute>("deepImageState");
    REQUIRE(state);
    CHECK(state->value() == Imf::DIS_TIDY);
    CHECK(header.findTypedAttribute<Imf::StringAttribute>("dsmInterpretation")->value() == "continuous");
}

TEST_CASE("dsm export's worldToCamera and worldToNDC put a world point where dsm dump --world does", "[apps][export]")
{
    Imf::DeepScanLineInputFile file(exportedSlab().c_str());
    const Imf::Header& header = file.header();
    REQUIRE(Imf::hasWorldToCamera(header));
    REQUIRE(Imf::hasWorldToNDC(header));
    // The light looks down -y from (0, 10, 0) over a 4 x 4 window: world (0.6, -0.5, -0.9)
    // is at depth 10.5 (camera z), and worldToNDC (row vectors, p' = p M) puts it at its
    // raster position over 16 pixels.
    const Imath::V3f world(0.6f, -0.5f, -0.9f);
    Imath::V3f camera;
    Imf::worldToCamera(header).multVecMatrix(world, camera);
    CHECK(camera.z == Approx(10.5).margin(1e-5));
    Imath::V3f ndc;
    Imf::worldToNDC(header).multVecMatrix(world, ndc); // divides by w
    const json point =
        json::parse(runDsm("dump '" + bakedSlabMap() + "' --world 0.6 -0.5 -0.9 --json").out)["point"];
    CHECK(ndc.x * 16 == Approx(point["raster"][0].get<double>()).margin(1e-4));
    CHECK(ndc.y * 16 == Approx(point["raster"][1].get<double>()).margin(1e-4));
}

TEST_CASE("OpenImageIO reads dsm export's deep EXR and flattens it to 1 - V", "[apps][export]")
{
    // An independent reader: its flattening gives A = 1 - V behind everything, which dsm's
    // own slice at an infinite depth gives as V.
    if (std::system("command -v oiiotool > /dev/null 2>&1") != 0) {
        WARN("oiiotool not found (Debian's openimageio-tools): the OpenImageIO check is skipped");
        return;
    }
    const std::string exr = exportedSlab(), map = bakedSlabMap();
    const std::string flat = tmpPath("deep-flat.exr"), behind = tmpPath("deep-behind.exr");
    REQUIRE(std::system(("oiiotool --info -v '" + exr + "' > '" + tmpPath("oiio-info.txt") + "' 2>&1").c_str()) == 0);
    const std::vector<std::string> info = lines(readText(tmpPath("oiio-info.txt")));
    REQUIRE(info.size() > 1);
    // "PATH : ...", the path padded to a column width.
    REQUIRE(info[1].rfind(exr, 0) == 0);
    CHECK(info[1].substr(info[1].find_first_not_of(' ', exr.size())) == ":   16 x   16, 3 channel, deep float openexr");
    REQUIRE(std::system(("oiiotool '" + exr + "' --flatten -o '" + flat + "' > /dev/null 2>&1").c_str()) == 0);
    REQUIRE(runDsm("slice '" + map + "' --depth 1e20 -o '" + behind + "'").code == 0);
    Imf::InputFile flatFile(flat.c_str()), behindFile(behind.c_str());
    std::vector<float> flatAlpha(16 * 16), v(16 * 16);
    Imf::FrameBuffer fa, fv;
    fa.insert("A",
              Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(flatAlpha.data()), sizeof(float), sizeof(float) * 16));
    fv.insert("Y", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(v.data()), sizeof(float), sizeof(float) * 16));
    flatFile.setFrameBuffer(fa);
    flatFile.readPixels(0, 15);
    behindFile.setFrameBuffer(fv);
    behindFile.readPixels(0, 15);
    for (int i = 0; i < 16 * 16; ++i) {
        INFO("pixel " << i);
        CHECK(flatAlpha[i] == Approx(1.0 - v[i]).margin(1e-4));
    }
}

TEST_CASE("dsm export refuses an image that is not .exr", "[apps][export][errors]")
{
    const std::string png = tmpPath("deep.png");
    const RunResult r = runDsm("export '" + bakedSlabMap() + "' -o '" + png + "'");
    CHECK(r.code == 2);
    CHECK(r.err == "dsm: -o " + png + ": deep images are written as .exr files (see dsm export --help)\n");
}

TEST_CASE("dsm export keeps the light lost before a pixel's first node", "[apps][export]")
{
    // V is constant before the first node (docs/CORE.md): a first value of 0.6 is light lost
    // at that depth already, which the deep EXR must show as a sample of A = 0.4, as much as
    // a step from 1 to 0.5 is a sample of A = 0.5; the fully lit pixel has none.
    const std::string exr = tmpPath("first-node.exr");
    const RunResult r = runDsm("export '" + firstNodeMap() + "' -o '" + exr + "'");
    INFO(r.err);
    REQUIRE(r.code == 0);
    CHECK(r.out == "exported " + exr + ": 2 deep samples in 2 pixels\n");
    const DeepExr d = readDeepExr(exr);
    REQUIRE(d.counts == std::vector<unsigned>{1, 1, 0});
    CHECK(d.z[0][0] == 3.0f);
    CHECK(d.zBack[0][0] == 3.0f);
    CHECK(d.alpha[0][0] == Approx(0.4));
    CHECK(d.z[1][0] == 2.0f);
    CHECK(d.alpha[1][0] == Approx(0.5));
}

TEST_CASE("dsm export writes no samples for pixels that are fully lit", "[apps][export]")
{
    // The faint map's 112 fully lit pixels of 256 (TestInfoCommand) have no samples.
    const std::string exr = tmpPath("faint.exr");
    const RunResult r = runDsm("export '" + bakedFaintMap() + "' -o '" + exr + "'");
    REQUIRE(r.code == 0);
    CHECK(r.out == "exported " + exr + ": 144 deep samples in 144 pixels\n");
}

TEST_CASE("dsm export: a map under a far light exports its depth origin beside the stored Z", "[apps][export]")
{
    // The light a million units up: the map measures depth from just before the scene, Z
    // keeps float precision, and Z + dsmDepthOrigin is the light's depth.
    const std::string exr = tmpPath("far-deep.exr");
    REQUIRE(runDsm("export '" + bakedFarSlabMap() + "' -o '" + exr + "'").code == 0);
    Imf::DeepScanLineInputFile file(exr.c_str());
    const auto* origin = file.header().findTypedAttribute<Imf::DoubleAttribute>("dsmDepthOrigin");
    REQUIRE(origin != nullptr);
    const double depthOrigin = origin->value();
    const DeepExr d = readDeepExr(exr);
    const int p = 8 * 16 + 8;
    REQUIRE(d.counts[p] >= 3);
    // The quad at height 5 is 999995 from the light.
    CHECK(depthOrigin + d.z[p][0] == Approx(999995.0).margin(1e-3));
}
