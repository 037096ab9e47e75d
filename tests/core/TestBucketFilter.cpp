#include "core/BucketFilter.h"
#include "core/Error.h"
#include "core/VisibilityMerge.h"

#include "Reference.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <random>

using namespace dsm;

namespace {

struct Region
{
    int x0, y0, width, height, spp;
    std::vector<TransmittanceFunction> functions;
    std::vector<double> offsets;
    std::vector<std::uint16_t> counts; // adaptive: samples used per pixel; empty: all

    SampleRegion view() const
    {
        return {x0, y0, width, height, spp, functions.data(), offsets.data(), counts.empty() ? nullptr : counts.data()};
    }
    int used(int px, int py) const
    {
        return counts.empty() ? spp : counts[static_cast<std::size_t>(py - y0) * width + (px - x0)];
    }
    std::size_t index(int px, int py, int s) const
    {
        return (static_cast<std::size_t>(py - y0) * width + (px - x0)) * spp + s;
    }
};

// Pixel (i, j)'s footprint the obvious way, one pixel at a time: every sample of every pixel
// within the margin, at its float weight where it is inside the radius with a positive weight.
void footprintOf(const Region& r, const PixelFilter& filter, int i, int j, std::vector<const TransmittanceFunction*>& f,
                 std::vector<float>& w)
{
    f.clear();
    w.clear();
    const int m = BucketFilter::margin(filter);
    for (int py = j - m; py <= j + m; ++py) {
        for (int px = i - m; px <= i + m; ++px) {
            // A pixel of n samples: each stands for 1/n of it, against spp for a full one.
            const double area = r.counts.empty() ? 1.0 : double(r.spp) / double(r.used(px, py));
            for (int s = 0; s < r.used(px, py); ++s) {
                const std::size_t g = r.index(px, py, s);
                const double dx = (i + 0.5) - (px + r.offsets[2 * g]), dy = (j + 0.5) - (py + r.offsets[2 * g + 1]);
                if (std::abs(dx) > filter.radius() || std::abs(dy) > filter.radius()) {
                    continue;
                }
                const double weight = filter.weight1d(dx) * filter.weight1d(dy) * area;
                if (weight > 0.0) {
                    f.push_back(&r.functions[g]);
                    w.push_back(static_cast<float>(weight));
                }
            }
        }
    }
    if (f.empty()) { // the documented fallback: the pixel's own samples, equally
        for (int s = 0; s < r.used(i, j); ++s) {
            f.push_back(&r.functions[r.index(i, j, s)]);
            w.push_back(1.0f);
        }
    }
}

void requireIdentical(const VisibilityFunction& got, const VisibilityFunction& expected)
{
    REQUIRE(got.channels() == expected.channels());
    REQUIRE(got.size() == expected.size());
    if (got.size() == 0) {
        return; // memcmp of empty vectors' null data() is undefined (UBSan)
    }
    // Bit for bit: the sweep sums every pixel's samples in the order the pixel merge does.
    REQUIRE(std::memcmp(got.depths().data(), expected.depths().data(), got.size() * sizeof(float)) == 0);
    REQUIRE(std::memcmp(got.valueData().data(), expected.valueData().data(),
                        got.valueData().size() * sizeof(float)) == 0);
}

PixelFilter randomFilter(std::mt19937& rng)
{
    static const double widths[] = {1.0, 1.5, 2.0, 2.5, 3.0, 4.0};
    static const FilterType types[] = {FilterType::Box, FilterType::Triangle, FilterType::Gaussian};
    return PixelFilter(types[rng() % 3], widths[rng() % 6]);
}

Region randomRegion(std::mt19937& rng, int margin, bool colour)
{
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    Region r;
    r.x0 = static_cast<int>(rng() % 7) - 3;
    r.y0 = static_cast<int>(rng() % 7) - 3;
    r.width = 2 * margin + 1 + static_cast<int>(rng() % 6);
    r.height = 2 * margin + 1 + static_cast<int>(rng() % 6);
    const int n = 1 + static_cast<int>(rng() % 3);
    r.spp = n * n;
    const std::size_t count = static_cast<std::size_t>(r.width) * r.height * r.spp;
    for (std::size_t g = 0; g < count; ++g) {
        // Depths on a grid (ties between samples), shifted to straddle 0, with -0 for +0.
        const TransmittanceFunction f = test::randomFunction(rng, colour && g % 3 == 0 ? 3 : 1, 8);
        TransmittanceFunction shifted(f.channels());
        for (std::size_t i = 0; i < f.size(); ++i) {
            const float z = f.depth(i) - 4.0f;
            shifted.append(z == 0.0f && (g % 2) ? -0.0f : z, f.values(i));
        }
        r.functions.push_back(shifted);
        const int s = static_cast<int>(g % static_cast<std::size_t>(r.spp));
        // Stratified jitter, sometimes exactly on a stratum's edge or a pixel's middle, where
        // the box filter's half-open interval and the radius decide.
        for (int axis = 0; axis < 2; ++axis) {
            const int stratum = axis == 0 ? s % n : s / n;
            const double pick = unit(rng);
            const double within = pick < 0.1 ? 0.0 : pick < 0.15 ? 0.5 : unit(rng);
            r.offsets.push_back((stratum + within) / n);
        }
    }
    return r;
}

} // namespace

TEST_CASE("Bucket filter: every pixel is bit for bit the merge of its own footprint", "[core][visibility][property]")
{
    std::mt19937 rng(2026);
    BucketFilter bucket; // reused: nothing may carry over from one region to the next
    std::vector<const TransmittanceFunction*> f;
    std::vector<float> w;
    for (int trial = 0; trial < 400; ++trial) {
        const PixelFilter filter = randomFilter(rng);
        const int m = BucketFilter::margin(filter);
        const Region r = randomRegion(rng, m, trial % 3 == 0);
        // The whole inside of the region, or a band of its rows.
        const int x0 = r.x0 + m, x1 = r.x0 + r.width - m;
        int y0 = r.y0 + m, y1 = r.y0 + r.height - m;
        if (trial % 4 == 1 && y1 - y0 > 1) {
            y0 += static_cast<int>(rng() % static_cast<unsigned>(y1 - y0 - 1));
            y1 = y0 + 1;
        }
        bucket.filter(r.view(), filter, x0, y0, x1, y1);
        for (int j = y0; j < y1; ++j) {
            for (int i = x0; i < x1; ++i) {
                CAPTURE(trial, filter.toString(), r.spp, i, j);
                footprintOf(r, filter, i, j, f, w);
                const VisibilityFunction expected = mergeVisibility(f, w);
                requireIdentical(bucket.pixel(i, j).toFunction(), expected);
            }
        }
    }
}

TEST_CASE("Bucket filter: a slab seen by every sample gives the slab, whatever the filter", "[core][visibility]")
{
    // Every sample crosses a surface of opacity 0.4 at z = 2 and a linear fall to 0.3 by z = 5:
    // any normalised average is the same function.
    TransmittanceFunction slab(1);
    slab.appendUniform(2.0f, 1.0f);
    slab.appendUniform(2.0f, 0.6f);
    slab.appendUniform(5.0f, 0.3f);
    Region r{0, 0, 6, 6, 4, {}, {}, {}};
    for (int g = 0; g < 6 * 6 * 4; ++g) {
        r.functions.push_back(slab);
        r.offsets.push_back(0.25 + 0.5 * (g % 2));
        r.offsets.push_back(0.25 + 0.5 * ((g / 2) % 2));
    }
    BucketFilter bucket;
    bucket.filter(r.view(), PixelFilter(FilterType::Gaussian, 3.0), 2, 2, 4, 4);
    for (int j = 2; j < 4; ++j) {
        for (int i = 2; i < 4; ++i) {
            const VisibilityFunction v = bucket.pixel(i, j).toFunction();
            CHECK(v.evaluate(1.9) == 1.0f);
            CHECK(v.evaluate(2.0) == Approx(0.6));
            CHECK(v.evaluate(3.5) == Approx(0.45));
            CHECK(v.evaluate(9.0) == Approx(0.3));
        }
    }
    // Two depths per sample, for the samples of pixels 1 to 4 on each axis: those of pixels
    // 0 and 5 are 1.75 pixels from every centre, beyond the radius, and make no events.
    CHECK(bucket.events() == 2 * 4 * 4 * 4);
}

TEST_CASE("Bucket filter: a pixel no sample reaches with weight averages its own samples", "[core][visibility]")
{
    // A width-1 Gaussian is 0 at its radius: samples on their pixel's corner get weight 0
    // from every pixel, so each pixel falls back to its own sample.
    Region r{0, 0, 3, 1, 1, {}, {}, {}};
    for (int g = 0; g < 3; ++g) {
        TransmittanceFunction f(1);
        f.appendUniform(1.0f + static_cast<float>(g), 1.0f);
        f.appendUniform(1.0f + static_cast<float>(g), 0.1f * static_cast<float>(g + 1));
        r.functions.push_back(f);
        r.offsets.push_back(0.0);
        r.offsets.push_back(0.0);
    }
    BucketFilter bucket;
    bucket.filter(r.view(), PixelFilter(FilterType::Gaussian, 1.0), 0, 0, 3, 1);
    for (int i = 0; i < 3; ++i) {
        requireIdentical(bucket.pixel(i, 0).toFunction(), r.functions[static_cast<std::size_t>(i)]);
    }
}

TEST_CASE("Bucket filter: a region without the filter's margin is refused", "[core][visibility][errors]")
{
    Region r{0, 0, 4, 4, 1, std::vector<TransmittanceFunction>(16, TransmittanceFunction(1)),
             std::vector<double>(32, 0.5), {}};
    BucketFilter bucket;
    CHECK_NOTHROW(bucket.filter(r.view(), PixelFilter(FilterType::Gaussian, 2.0), 1, 1, 3, 3));
    CHECK_THROWS_AS(bucket.filter(r.view(), PixelFilter(FilterType::Gaussian, 2.0), 0, 1, 3, 3), ValueError);
    CHECK_THROWS_WITH(bucket.filter(r.view(), PixelFilter(FilterType::Gaussian, 4.0), 1, 1, 3, 3),
                      Catch::Contains("not covered"));
}

TEST_CASE("Bucket filter: adaptive pixels of fewer samples weigh each by its share of the pixel",
          "[core][visibility][property][adaptive]")
{
    // Pixels with n of their spp slots used (the rest hold functions that must be ignored):
    // every pixel is bit for bit the merge of the samples its footprint reaches, each
    // weighted by filter x spp / n.
    std::mt19937 rng(77);
    BucketFilter bucket;
    std::vector<const TransmittanceFunction*> f;
    std::vector<float> w;
    int partial = 0;
    for (int trial = 0; trial < 300; ++trial) {
        const PixelFilter filter = randomFilter(rng);
        const int m = BucketFilter::margin(filter);
        Region r = randomRegion(rng, m, trial % 3 == 0);
        r.counts.resize(static_cast<std::size_t>(r.width) * r.height);
        for (std::uint16_t& c : r.counts) {
            c = static_cast<std::uint16_t>(rng() % 2 ? r.spp : 1 + rng() % static_cast<unsigned>(r.spp));
            partial += c < r.spp;
        }
        const int x0 = r.x0 + m, x1 = r.x0 + r.width - m, y0 = r.y0 + m, y1 = r.y0 + r.height - m;
        bucket.filter(r.view(), filter, x0, y0, x1, y1);
        for (int j = y0; j < y1; ++j) {
            for (int i = x0; i < x1; ++i) {
                CAPTURE(trial, filter.toString(), r.spp, i, j);
                footprintOf(r, filter, i, j, f, w);
                requireIdentical(bucket.pixel(i, j).toFunction(), mergeVisibility(f, w));
            }
        }
    }
    CHECK(partial > 1000);
}
