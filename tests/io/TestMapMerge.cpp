#include "io/MapMerge.h"

#include "core/Error.h"
#include "io/DeepShadowMap.h"

#include "IoTestUtil.h"
#include "tests/core/Reference.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>

using namespace dsm;
using namespace dsm::test;

namespace {

// Every node depth of the pixel's inputs, the midpoints between them, and points beyond.
std::vector<double> probesOf(const std::vector<const RandomMap*>& maps, int x, int y)
{
    std::vector<const TransmittanceFunction*> functions;
    for (const RandomMap* m : maps) {
        functions.push_back(&m->at(x, y));
    }
    return test::probeDepths(functions);
}

// The product of what readers of each input see at z, channel c: from the functions written,
// by linear scan (Reference.h), not through the merge's code.
double exactProduct(const std::vector<const RandomMap*>& maps, int x, int y, double z, int c,
                    Interpretation interpretation)
{
    double v = 1.0;
    for (const RandomMap* m : maps) {
        v *= test::referenceValue(m->at(x, y), z, c, interpretation);
    }
    return v;
}

DtexWriterSettings settingsFor(int channels, Interpretation interpretation, ValueEncoding encoding, float epsilon)
{
    DtexWriterSettings s = basicSettings(13, 9, 4);
    s.channels = channels;
    s.interpretation = interpretation;
    s.valueEncoding = encoding;
    s.epsilon = epsilon;
    s.worldToLight.m[0][3] = 2.5; // a light of its own
    s.lightToRaster.m[0][0] = 4.0;
    s.metadata.emplace_back("filter", "gaussian 2");
    return s;
}

} // namespace

TEST_CASE("mergeMaps: every pixel is the product of its inputs within epsilon, in both interpretations, "
          "grey with RGB and float16",
          "[io][merge][property]")
{
    for (Interpretation interpretation : {Interpretation::Continuous, Interpretation::Discrete}) {
        for (const bool rgb : {false, true}) {
            for (const bool half : {false, true}) {
                const ValueEncoding encoding = half ? ValueEncoding::Float16 : ValueEncoding::Float32;
                const RandomMap a = randomMap(11, settingsFor(1, interpretation, encoding, 0.01f), 10);
                const RandomMap b = randomMap(12, settingsFor(rgb ? 3 : 1, interpretation, encoding, 0.02f), 10);
                const RandomMap c = randomMap(13, settingsFor(1, interpretation, encoding, 0.0f), 6);
                TempFile fa("merge_a.dtex"), fb("merge_b.dtex"), fc("merge_c.dtex"), out("merged.dtex"),
                    out1("merged1.dtex");
                writeMap(fa.path, a);
                writeMap(fb.path, b);
                writeMap(fc.path, c);
                MapMergeOptions options;
                options.durable = false;
                options.epsilon = 0.01f;
                options.threads = 3;
                const MapMergeSummary s = mergeMaps({fa.path, fb.path, fc.path}, out.path, options);
                options.threads = 1;
                mergeMaps({fa.path, fb.path, fc.path}, out1.path, options);
                INFO(toString(interpretation) << (rgb ? ", rgb" : ", grey") << (half ? ", float16" : ", float32"));
                CHECK(readBytes(out.path) == readBytes(out1.path)); // any thread count, the same file
                CHECK(s.channels == (rgb ? 3 : 1));
                CHECK(s.valueEncoding == encoding);
                CHECK(s.errorBound == Approx(0.01 + 0.01 + 0.02 + 0.0));
                CHECK(s.maxError <= 0.01 + 1e-6);

                const DeepShadowMap merged(out.path);
                CHECK(merged.epsilon() == Approx(s.errorBound));
                CHECK(merged.interpretation() == interpretation);
                CHECK(merged.channels() == s.channels);
                CHECK(merged.metadata().size() >= 4);
                CHECK(merged.worldToLight().m[0][3] == 2.5);
                CHECK(merged.header().metadataValue("filter") == "gaussian 2");
                const std::string record = merged.header().metadataValue("merge");
                CHECK(record.find("merge_a.dtex x ") != std::string::npos);
                CHECK(record.find("merge_c.dtex; compressed within 0.01, within 0.04") != std::string::npos);
                CHECK(merged.header().metadataValue("merge_input_2").find("merge_b.dtex: epsilon 0.02") !=
                      std::string::npos);
                double worst = 0.0;
                for (int y = 0; y < 9; ++y) {
                    for (int x = 0; x < 13; ++x) {
                        const VisibilityFunction f = merged.pixelFunction(x, y);
                        for (const double z : probesOf({&a, &b, &c}, x, y)) {
                            for (int ch = 0; ch < s.channels; ++ch) {
                                const double got = test::referenceValue(f, z, ch, interpretation);
                                worst = std::max(worst,
                                                 std::abs(got - exactProduct({&a, &b, &c}, x, y, z, ch, interpretation)));
                            }
                        }
                    }
                }
                CHECK(worst <= 0.01 + 1e-6);
                CHECK(worst <= s.maxError + 1e-6); // what it measured is what there is
                CHECK(worst > 0.002);              // and epsilon was used, not wasted
            }
        }
    }
}

TEST_CASE("mergeMaps: lossless, the product is exact at every node and the inputs' steps survive", "[io][merge]")
{
    DtexWriterSettings s = settingsFor(1, Interpretation::Continuous, ValueEncoding::Float32, 0.0f);
    s.width = s.height = 1;
    RandomMap a{s, {}}, b{s, {}};
    VisibilityFunction fa(1), fb(1);
    fa.appendUniform(1.0f, 1.0f);
    fa.appendUniform(1.0f, 0.5f); // a step to 0.5 at 1
    fb.appendUniform(0.0f, 1.0f);
    fb.appendUniform(2.0f, 0.0f); // a ramp to 0 at 2
    a.pixels = {fa};
    b.pixels = {fb};
    TempFile pa("exact_a.dtex"), pb("exact_b.dtex"), out("exact.dtex");
    writeMap(pa.path, a);
    writeMap(pb.path, b);
    MapMergeOptions options;
    options.durable = false;
    const MapMergeSummary summary = mergeMaps({pa.path, pb.path}, out.path, options);
    CHECK(summary.epsilon == 0.0f); // the inputs' largest
    const DeepShadowMap merged(out.path);
    CHECK(merged.pixelVisibility(0, 0, 0.5) == Approx(0.75).margin(1e-6));
    CHECK(merged.pixelVisibility(0, 0, 1.0) == Approx(0.25).margin(1e-6)); // 0.5 x 0.5, after the step
    CHECK(merged.pixelVisibility(0, 0, 1.5) == Approx(0.125).margin(1e-5));
    CHECK(merged.pixelVisibility(0, 0, 3.0) == 0.0f);
}

TEST_CASE("mergeMaps: maps of another resolution, light or interpretation are refused, naming what differs, "
          "and nothing is written",
          "[io][merge]")
{
    const DtexWriterSettings base = settingsFor(1, Interpretation::Continuous, ValueEncoding::Float32, 0.01f);
    TempFile pa("refuse_a.dtex"), pb("refuse_b.dtex"), out("refused.dtex");
    writeMap(pa.path, randomMap(1, base));
    auto refused = [&](const DtexWriterSettings& other, const std::string& expected) {
        writeMap(pb.path, randomMap(2, other));
        try {
            mergeMaps({pa.path, pb.path}, out.path);
            FAIL("merged maps that differ: " << expected);
        } catch (const ValueError& e) {
            INFO(e.what());
            CHECK(std::string(e.what()).find("refuse_b.dtex") != std::string::npos);
            CHECK(std::string(e.what()).find(expected) != std::string::npos);
        }
        CHECK(!std::filesystem::exists(out.path));
    };
    DtexWriterSettings other = base;
    other.width = 12;
    refused(other, "12 x 9 pixels");
    other = base;
    other.worldToLight.m[1][3] = 1e-3;
    refused(other, "world-to-light matrix row 1");
    other = base;
    other.lightToRaster.m[2][2] = 1.5;
    refused(other, "light-to-raster matrix row 2");
    other = base;
    other.interpretation = Interpretation::Discrete;
    refused(other, "discrete");
    // The same light up to rounding merges.
    other = base;
    other.worldToLight.m[0][3] = 2.5 * (1.0 + 1e-12);
    writeMap(pb.path, randomMap(2, other));
    CHECK_NOTHROW(mergeMaps({pa.path, pb.path}, out.path));
    CHECK_THROWS_WITH(mergeMaps({pa.path}, out.path), Catch::Contains("at least two maps"));
    // A bad input file is the reader's message; a tolerance float16 cannot hold is refused.
    CHECK_THROWS_AS(mergeMaps({pa.path, pa.path + ".missing"}, out.path), IoError);
    other = base;
    other.valueEncoding = ValueEncoding::Float16;
    TempFile pc("refuse_c.dtex"), pd("refuse_d.dtex");
    writeMap(pc.path, randomMap(3, other));
    writeMap(pd.path, randomMap(4, other));
    MapMergeOptions tight;
    tight.epsilon = 1e-4f;
    CHECK_THROWS_WITH(mergeMaps({pc.path, pd.path}, out.path + "2", tight), Catch::Contains("float16"));
    CHECK(!std::filesystem::exists(out.path + "2"));
}

TEST_CASE("mergeMaps: rounding noise that rises is levelled, a pixel that rises more is a corrupt map",
          "[io][merge]")
{
    // Readers accept values that rise with depth (FORMAT.md); the compressor and the merged
    // map's promise need visibility that does not.
    DtexWriterSettings s = settingsFor(1, Interpretation::Continuous, ValueEncoding::Float32, 0.01f);
    s.width = 2;
    s.height = 1;
    auto rising = [&](float rise) {
        RandomMap m{s, {}};
        VisibilityFunction f(1);
        f.appendUniform(1.0f, 0.5f);
        f.appendUniform(2.0f, 0.5f + rise);
        m.pixels = {VisibilityFunction(1), f};
        return m;
    };
    TempFile pa("rise_a.dtex"), pb("rise_b.dtex"), out("rise.dtex");
    writeMap(pa.path, rising(5e-5f));
    writeMap(pb.path, rising(0.0f));
    MapMergeOptions options;
    options.durable = false;
    const MapMergeSummary merged = mergeMaps({pa.path, pb.path}, out.path, options);
    CHECK(merged.maxError <= 0.01 + 1e-6);
    CHECK(DeepShadowMap(out.path).pixelVisibility(1, 0, 3.0) == Approx(0.25).margin(1e-4));
    writeMap(pa.path, rising(0.1f));
    CHECK_THROWS_WITH(mergeMaps({pb.path, pa.path}, out.path + "2", options),
                      Catch::Contains("rise_a.dtex: pixel (1, 0) rises from 0.5 to 0.6 at depth 2") &&
                          Catch::Contains("corrupt"));
    CHECK(!std::filesystem::exists(out.path + "2"));
}
