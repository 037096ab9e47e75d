#include "StudySlab.h"

#include "../volume/TestGrids.h"

namespace dsm::test {

std::string writeStudySlab()
{
    GridSpec spec;
    spec.voxelSize = STUDY_SLAB_VOXEL;
    spec.lo[0] = spec.lo[2] = -30;
    spec.hi[0] = spec.hi[2] = 30;
    spec.lo[1] = -1;
    spec.hi[1] = 41;
    spec.density = [](const Vec3& index) {
        const double y = index.y * STUDY_SLAB_VOXEL;
        // The voxels just outside [0, 1] hold a negligible density so that they are active:
        // the march's spans then start and end where sigma is (almost) 0 and every step
        // falls on the lattice.
        const double sigma = y > 0.0 && y < 1.0 ? 4.0 * (y - y * y * y) : 0.0;
        return static_cast<float>(std::max(sigma, 1e-9));
    };
    return writeGrids("study_slab.vdb", {spec});
}

} // namespace dsm::test
