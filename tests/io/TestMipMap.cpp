#include "io/MipMap.h"

#include "core/Error.h"
#include "io/DeepShadowMap.h"
#include "io/DtexImageSet.h"

#include "IoTestUtil.h"
#include "tests/core/Reference.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>

using namespace dsm;
using namespace dsm::test;

namespace {

// A map whose raster is the world's x and y (identity matrices) and depth its z.
RandomMap identityMap(std::uint32_t seed, int width, int height, int channels, Interpretation interpretation)
{
    DtexWriterSettings s = basicSettings(width, height, 4);
    s.channels = channels;
    s.interpretation = interpretation;
    s.epsilon = 0.01f;
    return randomMap(seed, s, 8, 0.1);
}

} // namespace

TEST_CASE("writeMipMap: every level's pixel is within epsilon of the exact average of the map's pixels it covers",
          "[io][mipmap][property]")
{
    for (Interpretation interpretation : {Interpretation::Continuous, Interpretation::Discrete}) {
        for (const int channels : {1, 3}) {
            const RandomMap base = identityMap(31 + channels, 11, 6, channels, interpretation); // odd: edge blocks
            TempFile in("mip_in.dtex"), out("mip_out.dtex");
            writeMap(in.path, base);
            MipMapOptions options;
            options.durable = false;
            options.epsilon = 0.01f;
            const MipMapSummary summary = writeMipMap(in.path, out.path, options);
            INFO(toString(interpretation) << ", " << channels << " channels");
            REQUIRE(summary.sizes.size() == 5); // 11 x 6, 6 x 3, 3 x 2, 2 x 1, 1 x 1
            CHECK(summary.sizes[1] == std::make_pair(6, 3));
            CHECK(summary.sizes[4] == std::make_pair(1, 1));
            CHECK(summary.maxError <= 0.01 + 1e-6);
            const std::vector<DtexImageEntry> images = readDtexImages(out.path);
            REQUIRE(images.size() == 5);
            CHECK(images[3].name == "level 3");
            CHECK(readBytes(in.path).size() == images[0].size); // level 0 is the map, byte for byte

            const DeepShadowMap map(out.path);
            REQUIRE(map.mipLevels() == 4);
            double worst = 0.0;
            for (int level = 1; level <= 4; ++level) {
                const DeepShadowMap& l = map.mipLevel(level);
                const int block = 1 << level;
                CHECK(l.width() == summary.sizes[std::size_t(level)].first);
                CHECK(l.interpretation() == interpretation);
                for (int j = 0; j < l.height(); ++j) {
                    for (int i = 0; i < l.width(); ++i) {
                        std::vector<const TransmittanceFunction*> children;
                        for (int y = j * block; y < std::min(6, (j + 1) * block); ++y) {
                            for (int x = i * block; x < std::min(11, (i + 1) * block); ++x) {
                                children.push_back(&base.at(x, y));
                            }
                        }
                        const VisibilityFunction f = l.pixelFunction(i, j);
                        for (const double z : test::probeDepths(children)) {
                            for (int c = 0; c < channels; ++c) {
                                double exact = 0.0; // the plain average of what readers see
                                for (const TransmittanceFunction* child : children) {
                                    exact += test::referenceValue(*child, z, c, interpretation);
                                }
                                exact /= double(children.size());
                                worst = std::max(worst, std::abs(test::referenceValue(f, z, c, interpretation) - exact));
                            }
                        }
                    }
                }
            }
            CHECK(worst <= 0.01 + 1e-5);
            CHECK(worst > 0.001); // the tolerance was used
        }
    }
}

TEST_CASE("Mip-mapped lookups: a footprint of a level's pixel is the map's box filter over it, within 2 epsilon; "
          "a footprint within one pixel is the lookup as before",
          "[io][mipmap]")
{
    const RandomMap base = identityMap(41, 16, 16, 1, Interpretation::Continuous);
    TempFile in("mip_lookup_in.dtex"), out("mip_lookup_out.dtex");
    writeMap(in.path, base);
    MipMapOptions mipOptions;
    mipOptions.durable = false;
    writeMipMap(in.path, out.path, mipOptions);
    const DeepShadowMap plain(in.path), mip(out.path);
    REQUIRE(mip.mipLevels() == 4);
    LookupOptions box;
    box.filter = PixelFilter(FilterType::Box, 1.0);
    double worst = 0.0;
    for (int level = 1; level <= 3; ++level) {
        const int block = 1 << level;
        LookupOptions footprint = box;
        footprint.footprint = 0.5 * block; // the box's radius in level pixels, in world units
        LookupOptions wide = box;
        wide.filter = PixelFilter(FilterType::Box, double(block));
        for (int j = 0; j < 16 / block; ++j) {
            for (int i = 0; i < 16 / block; ++i) {
                for (const double z : {0.0, 2.5, 5.0, 7.5, 10.0, 15.0, 30.0}) {
                    const Vec3 centre(block * (i + 0.5), block * (j + 0.5), z);
                    worst = std::max(worst, double(std::abs(mip.visibility(centre, footprint) -
                                                            plain.visibility(centre, wide))));
                }
            }
        }
    }
    CHECK(worst <= 2 * 0.01 + 1e-5);
    CHECK(worst > 0.0); // the levels were read, not the base
    // Half a level: the blend of the two levels around it, in proportion.
    LookupOptions between = box;
    between.footprint = 0.5 * std::pow(2.0, 1.5);
    LookupOptions one = box, two = box;
    one.footprint = 1.0;
    two.footprint = 2.0;
    const Vec3 p(6.3, 9.1, 4.0);
    CHECK(mip.visibility(p, between) ==
          Approx(0.5 * (mip.visibility(p, one) + mip.visibility(p, two))).margin(1e-6));
    // Within one pixel (or no footprint): exactly the map's own lookup.
    for (const double r : {0.0, 0.2, 0.5}) {
        LookupOptions small = box;
        small.footprint = r;
        for (const double z : {1.0, 4.0, 9.0}) {
            CHECK(mip.visibility(Vec3(3.7, 11.2, z), small) == plain.visibility(Vec3(3.7, 11.2, z), box));
        }
    }
    // A map without levels ignores footprints.
    LookupOptions wideFootprint = box;
    wideFootprint.footprint = 4.0;
    CHECK(plain.visibility(p, wideFootprint) == plain.visibility(p, box));
    // Levels are of single maps.
    CHECK_THROWS_AS(writeMipMap(out.path, in.path + ".again"), ValueError);
}
