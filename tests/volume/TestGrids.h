#pragma once
// Grids generated in code for the volume tests, written to .vdb files so that every test
// goes through the public loading path. Only TestGrids.cpp (and TestTrilinearSampler.cpp, which
// checks an internal) include OpenVDB.

#include "core/Math.h"

#include <functional>
#include <string>
#include <vector>

namespace dsm::test {

enum class Storage { Float, Half, Double, Vec3 };

/// One grid to write: voxels lo..hi (inclusive, index space) get density(index position);
/// voxels of density exactly 0 stay inactive.
struct GridSpec
{
    std::string name = "density";
    double voxelSize = 1.0;
    Vec3 origin{0, 0, 0};          ///< world position of index (0, 0, 0)
    double rotateZDegrees = 0.0;   ///< the file's transform: scale, then this rotation, then origin
    int lo[3] = {0, 0, 0};
    int hi[3] = {9, 9, 9};
    std::function<float(const Vec3& index)> density = [](const Vec3&) { return 1.0f; };
    Storage storage = Storage::Float;
    float background = 0.0f;
};

/// Writes the grids into one file under DSM_TEST_TMP_DIR; returns its path.
std::string writeGrids(const std::string& fileName, const std::vector<GridSpec>& grids);

/// Writes a level-set sphere (OpenVDB createLevelSetSphere) named @a name; returns the path.
std::string writeLevelSetSphere(const std::string& fileName, const std::string& name, float radius,
                                const Vec3& center, float voxelSize);

/// A path under DSM_TEST_TMP_DIR.
std::string gridTmpPath(const std::string& fileName);

} // namespace dsm::test
