#pragma once
/// @file TrilinearSampler.h
/// @brief Trilinear density lookup, bit-identical to openvdb::tools::BoxSampler::sample but
/// reading the 8 voxels straight from the leaf buffer when they share a leaf (7 times in 10
/// for a 2x2x2 stencil in an 8^3 leaf). Private to volume/ (includes OpenVDB).

#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>


namespace dsm {
namespace detail {

/// @brief BoxSampler::sample(acc, p) for a float tree, faster.
/// Hot path: no checks. Requires every leaf buffer of the tree to be loaded and allocated
/// (VolumeScene touches them all on load), so that reading never allocates.
/// floor(x) as an integer, for |x| < 2^31. Baseline x86-64 has no SSE4.1 round
/// instruction, so std::floor is a library call; this is a truncation and a compare.
inline openvdb::Int32 floorToInt(double x)
{
    const auto i = static_cast<openvdb::Int32>(x); // rounds toward zero
    return i - static_cast<openvdb::Int32>(x < static_cast<double>(i));
}

template <typename AccessorT>
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
inline float sampleTrilinear(AccessorT& acc, const openvdb::Vec3d& p)
{
    using LeafT = openvdb::FloatTree::LeafNodeType;
    const openvdb::Coord ijk(floorToInt(p[0]), floorToInt(p[1]), floorToInt(p[2]));
    const openvdb::Vec3d uvw(p[0] - ijk[0], p[1] - ijk[1], p[2] - ijk[2]);
    float data[2][2][2];
    constexpr openvdb::Int32 last = static_cast<openvdb::Int32>(LeafT::DIM) - 1;
    const LeafT* leaf = ((ijk[0] & last) != last && (ijk[1] & last) != last && (ijk[2] & last) != last)
                            ? acc.probeConstLeaf(ijk)
                            : nullptr;
    if (leaf) {
        const float* v = leaf->buffer().data() + LeafT::coordToOffset(ijk);
        constexpr int dx = 1 << (2 * LeafT::LOG2DIM), dy = 1 << LeafT::LOG2DIM;
        data[0][0][0] = v[0];
        data[0][0][1] = v[1];
        data[0][1][0] = v[dy];
        data[0][1][1] = v[dy + 1];
        data[1][0][0] = v[dx];
        data[1][0][1] = v[dx + 1];
        data[1][1][0] = v[dx + dy];
        data[1][1][1] = v[dx + dy + 1];
    } else {
        // The stencil straddles leaves (or has none): probe each corner's leaf, reusing the
        // previous corner's leaf when it is the same. Corners in no leaf read the tile or
        // background value, as getValue does.
        const LeafT* cached = nullptr;
        openvdb::Coord cachedOrigin(openvdb::Coord::max());
        for (int n = 0; n < 8; ++n) {
            const openvdb::Coord c(ijk[0] + ((n >> 2) & 1), ijk[1] + ((n >> 1) & 1), ijk[2] + (n & 1));
            const openvdb::Coord origin(c[0] & ~last, c[1] & ~last, c[2] & ~last);
            if (origin != cachedOrigin) {
                cached = acc.probeConstLeaf(c);
                cachedOrigin = origin;
            }
            data[(n >> 2) & 1][(n >> 1) & 1][n & 1] =
                cached ? cached->buffer().data()[LeafT::coordToOffset(c)] : acc.getValue(c);
        }
    }
    return openvdb::tools::BoxSampler::trilinearInterpolation(data, uvw);
}

} // namespace detail
} // namespace dsm
