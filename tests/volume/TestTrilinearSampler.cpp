// The marcher's leaf-direct trilinear lookup must give exactly what OpenVDB's BoxSampler gives:
// the benchmark compares the marcher with a raw BoxSampler march, and the docs promise
// trilinear sampling, so any difference would be a bug, not a rounding choice.

#include "volume/detail/TrilinearSampler.h"

#include <catch2/catch.hpp>

#include <openvdb/tools/Interpolation.h>

#include <random>

TEST_CASE("Trilinear sampler: bit-identical to BoxSampler, inside leaves, across them and on tiles", "[volume]")
{
    openvdb::initialize();
    auto grid = openvdb::FloatGrid::create(0.0f);
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> value(-0.1f, 5.0f);
    {
        auto acc = grid->getAccessor();
        for (int i = -12; i < 20; ++i) {
            for (int j = -12; j < 20; ++j) {
                for (int k = -12; k < 20; ++k) {
                    if ((i + 2 * j + 3 * k) % 5 != 0) {
                        acc.setValue(openvdb::Coord(i, j, k), value(rng));
                    }
                }
            }
        }
        // A tile of constant density next to the voxels (an 8^3 block not stored as a leaf).
        grid->tree().addTile(1, openvdb::Coord(24, 0, 0), 2.5f, true);
    }
    for (auto leaf = grid->tree().beginLeaf(); leaf; ++leaf) {
        leaf->buffer().data();
    }
    auto fast = grid->getConstUnsafeAccessor();
    auto reference = grid->getConstAccessor();
    std::uniform_real_distribution<double> pos(-14.0, 34.0);
    int compared = 0;
    for (int n = 0; n < 200000; ++n) {
        openvdb::Vec3d p(pos(rng), pos(rng) * 0.7, pos(rng) * 0.7);
        if (n % 4 == 0) {
            p[n % 3] = std::floor(p[n % 3]) + (n % 8 == 0 ? 0.0 : 0.999999); // on and near voxel planes
        }
        const float a = dsm::detail::sampleTrilinear(fast, p);
        const float b = openvdb::tools::BoxSampler::sample(reference, p);
        if (a != b) {
            FAIL_CHECK("at " << p << ": " << a << " != " << b);
        }
        ++compared;
    }
    CHECK(compared == 200000);
    CHECK(dsm::detail::floorToInt(-0.5) == -1);
    CHECK(dsm::detail::floorToInt(-1.0) == -1);
    CHECK(dsm::detail::floorToInt(2.999) == 2);
    CHECK(dsm::detail::floorToInt(-0.0) == 0);
}
