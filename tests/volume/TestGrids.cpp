#include "TestGrids.h"

#include <openvdb/openvdb.h>
#include <openvdb/io/File.h>
#include <openvdb/tools/LevelSetSphere.h>

namespace dsm::test {

namespace {

template <typename GridT>
typename GridT::Ptr makeGrid(const GridSpec& spec)
{
    using ValueT = typename GridT::ValueType;
    auto grid = GridT::create(ValueT(spec.background));
    auto acc = grid->getAccessor();
    for (int i = spec.lo[0]; i <= spec.hi[0]; ++i) {
        for (int j = spec.lo[1]; j <= spec.hi[1]; ++j) {
            for (int k = spec.lo[2]; k <= spec.hi[2]; ++k) {
                const float d = spec.density(Vec3(i, j, k));
                if (d == 0.0f) {
                    continue; // left inactive, as a sparse fog volume would be
                }
                acc.setValue(openvdb::Coord(i, j, k), ValueT(d));
            }
        }
    }
    auto xform = openvdb::math::Transform::createLinearTransform(spec.voxelSize);
    if (spec.rotateZDegrees != 0.0) {
        xform->postRotate(spec.rotateZDegrees * 3.14159265358979323846 / 180.0, openvdb::math::Z_AXIS);
    }
    xform->postTranslate(openvdb::Vec3d(spec.origin.x, spec.origin.y, spec.origin.z));
    grid->setTransform(xform);
    grid->setName(spec.name);
    grid->setGridClass(openvdb::GRID_FOG_VOLUME);
    return grid;
}

} // namespace

std::string gridTmpPath(const std::string& fileName)
{
    return std::string(DSM_TEST_TMP_DIR) + "/" + fileName;
}

std::string writeGrids(const std::string& fileName, const std::vector<GridSpec>& grids)
{
    openvdb::initialize();
    openvdb::GridPtrVec out;
    for (const GridSpec& spec : grids) {
        switch (spec.storage) {
        case Storage::Float: out.push_back(makeGrid<openvdb::FloatGrid>(spec)); break;
        case Storage::Half: {
            auto g = makeGrid<openvdb::FloatGrid>(spec);
            g->setSaveFloatAsHalf(true);
            out.push_back(g);
            break;
        }
        case Storage::Double: out.push_back(makeGrid<openvdb::DoubleGrid>(spec)); break;
        case Storage::Vec3: {
            auto g = openvdb::Vec3SGrid::create(openvdb::Vec3s(0.0f));
            g->tree().setValue(openvdb::Coord(0, 0, 0), openvdb::Vec3s(1.0f, 0.0f, 0.0f));
            g->setName(spec.name);
            out.push_back(g);
            break;
        }
        }
    }
    const std::string path = gridTmpPath(fileName);
    openvdb::io::File file(path);
    file.write(out);
    file.close();
    return path;
}

std::string writeLevelSetSphere(const std::string& fileName, const std::string& name, float radius,
                                const Vec3& center, float voxelSize)
{
    openvdb::initialize();
    auto grid = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(
        radius, openvdb::Vec3f(float(center.x), float(center.y), float(center.z)), voxelSize);
    grid->setName(name);
    const std::string path = gridTmpPath(fileName);
    openvdb::io::File file(path);
    file.write({grid});
    file.close();
    return path;
}

} // namespace dsm::test
