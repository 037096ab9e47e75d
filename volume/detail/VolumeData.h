#pragma once
/// @file VolumeData.h
/// @brief Internals of volume/: the loaded volumes, shared read-only by the scene and its
/// marchers. Private to volume/ (includes OpenVDB): never include it from another module.

#include "core/Math.h"
#include "core/VolumeSource.h"
#include "volume/VdbVolumes.h"

#include <openvdb/openvdb.h>
#include <openvdb/math/Ray.h>
#include <openvdb/tools/RayIntersector.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

namespace dsm {
namespace detail {

using IndexRay = openvdb::math::Ray<double>;
using GridIntersector = openvdb::tools::VolumeRayIntersector<
    openvdb::FloatGrid, openvdb::FloatTree::RootNodeType::ChildNodeType::LEVEL, IndexRay>;

/// One volume of a scene, immutable once built.
struct VolumeData
{
    enum class Kind { Box, Grid };

    Kind kind = Kind::Box;
    std::string label;          ///< for messages: "smoke.vdb:density" or "box 2"
    float sigma[MAX_CHANNELS];  ///< extinction per world unit per unit density, per channel
    bool rgb = false;           ///< sigma differs between channels
    Matrix4 localToWorld;       ///< grid index space (or box local space) to world
    Matrix4 worldToLocal;
    /// Box: its corners. Grid: the index-space region where trilinear density can be non-zero
    /// (the active voxel bbox grown by one voxel), used for bounds and unskipped marching.
    Vec3 localMin, localMax;
    bool hasDensity = true;     ///< false for a grid with no active voxels

    // Grids only.
    openvdb::FloatGrid::ConstPtr grid;            ///< identity transform: index space
    std::shared_ptr<GridIntersector> intersector; ///< the master (owns the dilated mask)
    std::string description;                       ///< for VolumeScene::describe()
};

using VolumeList = std::vector<std::shared_ptr<const VolumeData>>;

/// The world-space box around a volume's local box [localMin, localMax] (its 8 corners mapped).
inline void worldBox(const VolumeData& v, Vec3& lo, Vec3& hi)
{
    lo = Vec3(INFINITY, INFINITY, INFINITY);
    hi = -lo;
    for (int corner = 0; corner < 8; ++corner) {
        const Vec3 q((corner & 1) ? v.localMax.x : v.localMin.x, (corner & 2) ? v.localMax.y : v.localMin.y,
                     (corner & 4) ? v.localMax.z : v.localMin.z);
        const Vec3 w = v.localToWorld.transformPoint(q);
        lo = Vec3(std::min(lo.x, w.x), std::min(lo.y, w.y), std::min(lo.z, w.z));
        hi = Vec3(std::max(hi.x, w.x), std::max(hi.y, w.y), std::max(hi.z, w.z));
    }
}

/// A grid's smallest voxel side in world units (index axes mapped by its transform).
inline double smallestVoxelSide(const VolumeData& v)
{
    double s = INFINITY;
    for (int a = 0; a < 3; ++a) {
        const Vec3 e(a == 0 ? 1.0 : 0.0, a == 1 ? 1.0 : 0.0, a == 2 ? 1.0 : 0.0);
        s = std::min(s, length(v.localToWorld.transformVector(e)));
    }
    return s;
}

/// The marcher of VolumeScene::makeMarcher (SceneMarcher.cpp): volume i sampled every
/// steps[i] world units (each finite and > 0; one per volume).
std::unique_ptr<VolumeMarcher> makeSceneMarcher(const VolumeList& volumes, int channels,
                                                const std::vector<double>& steps, const VolumeMarchOptions& options);

/// The per-volume steps of VolumeScene::chooseSteps (StepChoice.cpp).
std::vector<VolumeStepChoice> chooseVolumeSteps(const VolumeList& volumes, int channels, double budget,
                                                const LightDesc& light);

} // namespace detail
} // namespace dsm
