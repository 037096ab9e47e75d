#include "volume/VdbVolumes.h"

#include "core/Error.h"
#include "core/InputFile.h"
#include "volume/detail/VolumeData.h"

#include <openvdb/io/File.h>
#include <openvdb/tools/ChangeBackground.h>
#include <openvdb/tools/Count.h>
#include <openvdb/tools/LevelSetUtil.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <mutex>
#include <optional>
#include <sstream>

#include <sys/resource.h>
#include <unistd.h>

namespace dsm {

using detail::VolumeData;

struct VolumeScene::Impl
{
    detail::VolumeList volumes;
    int channels = 1;
};

namespace {

// Caps the process's address space at what it has now plus @a extra bytes, for its lifetime
// (VdbVolumeDesc::readMemoryLimit); does nothing for 0 or when the current size is unknown.
class AddressSpaceCap
{
public:
    explicit AddressSpaceCap(std::uint64_t extra)
    {
        if (extra == 0 || ::getrlimit(RLIMIT_AS, &mOld) != 0) {
            return;
        }
        std::uint64_t pages = 0;
        if (FILE* f = std::fopen("/proc/self/statm", "r")) {
            unsigned long long p = 0;
            if (std::fscanf(f, "%llu", &p) == 1) {
                pages = p;
            }
            std::fclose(f);
        }
        if (pages == 0) {
            return;
        }
        const std::uint64_t now = pages * static_cast<std::uint64_t>(::sysconf(_SC_PAGESIZE));
        rlimit capped = mOld;
        const std::uint64_t limit = now + extra;
        if (mOld.rlim_cur != RLIM_INFINITY && limit >= mOld.rlim_cur) {
            return; // already tighter
        }
        capped.rlim_cur = static_cast<rlim_t>(limit);
        mActive = ::setrlimit(RLIMIT_AS, &capped) == 0;
    }
    ~AddressSpaceCap()
    {
        if (mActive) {
            ::setrlimit(RLIMIT_AS, &mOld);
        }
    }
    AddressSpaceCap(const AddressSpaceCap&) = delete;
    AddressSpaceCap& operator=(const AddressSpaceCap&) = delete;

private:
    rlimit mOld{};
    bool mActive = false;
};

void initializeOpenVdb()
{
    static std::once_flag once;
    std::call_once(once, [] { openvdb::initialize(); });
}

bool isAffine(const Matrix4& m)
{
    return m.m[3][0] == 0.0 && m.m[3][1] == 0.0 && m.m[3][2] == 0.0 && m.m[3][3] == 1.0;
}

/// Checks a scene transform and returns its inverse.
Matrix4 checkedInverse(const Matrix4& m, const std::string& what)
{
    if (!m.isFinite()) {
        DSM_THROW(SceneError, "the transform of " << what << " is not finite: " << m);
    }
    if (!isAffine(m)) {
        DSM_THROW(SceneError, "the transform of " << what << " is not affine (last row " << m.m[3][0] << ' '
                                                  << m.m[3][1] << ' ' << m.m[3][2] << ' ' << m.m[3][3]
                                                  << ", expected 0 0 0 1): volumes take no projection");
    }
    Matrix4 inverse;
    try {
        inverse = m.inverse();
    } catch (const ValueError&) {
        DSM_THROW(SceneError, "the transform of " << what << " is singular (it flattens the volume): " << m);
    }
    if (!inverse.isFinite()) {
        DSM_THROW(SceneError, "the transform of " << what << " is too close to singular: " << m);
    }
    return inverse;
}

bool allEqual(const float* v)
{
    return v[0] == v[1] && v[1] == v[2];
}

std::string gridClassName(openvdb::GridClass gridClass)
{
    switch (gridClass) {
    case openvdb::GRID_LEVEL_SET: return "level set";
    case openvdb::GRID_FOG_VOLUME: return "fog";
    case openvdb::GRID_STAGGERED: return "staggered";
    default: return "";
    }
}

/// "density (float fog)", "vel (vec3s)".
std::string describeGridMeta(const openvdb::GridBase& grid)
{
    std::string kind = grid.valueType();
    const std::string cls = gridClassName(grid.getGridClass());
    if (!cls.empty()) {
        kind += " " + cls;
    }
    return grid.getName() + " (" + kind + ")";
}

std::string fileName(const std::string& path)
{
    return std::filesystem::path(path).filename().string();
}

openvdb::FloatGrid::Ptr toFloatGrid(const openvdb::GridBase::Ptr& base)
{
    if (auto f = openvdb::gridPtrCast<openvdb::FloatGrid>(base)) {
        return f;
    }
    auto d = openvdb::gridPtrCast<openvdb::DoubleGrid>(base);
    if (!d) {
        return nullptr;
    }
    // The value-converting deep copy keeps the topology (voxels, tiles, active states).
    auto tree = std::make_shared<openvdb::FloatTree>(d->tree());
    openvdb::FloatGrid::Ptr f = openvdb::FloatGrid::create(tree);
    f->setTransform(d->transform().copy());
    f->setName(d->getName());
    f->setGridClass(d->getGridClass());
    return f;
}

} // namespace

VolumeScene::VolumeScene() : mImpl(std::make_unique<Impl>()) {}
VolumeScene::~VolumeScene() = default;
VolumeScene::VolumeScene(VolumeScene&&) noexcept = default;
VolumeScene& VolumeScene::operator=(VolumeScene&&) noexcept = default;

void VolumeScene::addVdb(const VdbVolumeDesc& desc, std::string* note)
{
    if (note) {
        note->clear();
    }
    std::vector<std::string> notes;
    const std::string& path = desc.file;
    const std::string label = path + ":" + desc.grid;

    // 1. The description's own values.
    if (!std::isfinite(desc.densityScale) || desc.densityScale < 0.0f) {
        DSM_THROW(SceneError, "volume " << label << " has density scale " << desc.densityScale
                                        << ", expected a finite number >= 0");
    }
    for (int c = 0; c < 3; ++c) {
        const float v = desc.color[static_cast<std::size_t>(c)];
        if (!std::isfinite(v) || v < 0.0f) {
            DSM_THROW(SceneError, "volume " << label << " has colour " << desc.color[0] << ' ' << desc.color[1] << ' '
                                            << desc.color[2] << ", expected finite numbers >= 0");
        }
    }
    checkedInverse(desc.transform, "volume " + label);

    // 2. The file.
    checkInputFile(path, "volume file");
    initializeOpenVdb();
    openvdb::io::File file(path);
    std::optional<AddressSpaceCap> cap; // while OpenVDB reads the file
    cap.emplace(desc.readMemoryLimit);
    try {
        file.open(/*delayLoad=*/false);
    } catch (const std::bad_alloc&) {
        DSM_THROW(FormatError, "'" << path << "': reading it needed more than " << desc.readMemoryLimit
                                   << " bytes of memory, more than a file of its size can hold; it is corrupt");
    } catch (const std::exception& e) {
        DSM_THROW(FormatError, "'" << path << "' is not a readable OpenVDB file (" << e.what()
                                   << "); expected a .vdb written by OpenVDB 3 or later");
    }

    // 3. The grid: by name, listing what is there when it is missing.
    openvdb::GridBase::Ptr base;
    try {
        openvdb::GridPtrVecPtr metas = file.readAllGridMetadata();
        openvdb::GridBase::Ptr meta;
        for (const auto& m : *metas) {
            if (m && m->getName() == desc.grid) {
                meta = m;
                break;
            }
        }
        if (!meta) {
            std::ostringstream have;
            for (std::size_t i = 0; i < metas->size(); ++i) {
                have << (i ? ", " : "") << describeGridMeta(*(*metas)[i]);
            }
            file.close();
            if (metas->empty()) {
                DSM_THROW(SceneError, fileName(path) << " has no grid '" << desc.grid << "'; it has no grids at all");
            }
            DSM_THROW(SceneError, fileName(path) << " has no grid '" << desc.grid << "'; it has: " << have.str());
        }
        if (meta->valueType() != "float" && meta->valueType() != "double") {
            file.close();
            DSM_THROW(SceneError, "grid '" << desc.grid << "' in " << fileName(path) << " holds " << meta->valueType()
                                           << " values; a density must be a float or double scalar grid");
        }
        base = file.readGrid(desc.grid);
        file.close();
        cap.reset();
    } catch (const dsm::Error&) {
        throw;
    } catch (const std::bad_alloc&) {
        DSM_THROW(FormatError, "cannot read grid '" << desc.grid << "' from '" << path << "': it needed more than "
                                                    << desc.readMemoryLimit
                                                    << " bytes of memory, more than a file of its size can hold; "
                                                       "it is corrupt");
    } catch (const std::exception& e) {
        DSM_THROW(FormatError, "cannot read grid '" << desc.grid << "' from '" << path << "': " << e.what()
                                                    << "; the file may be truncated or corrupt");
    }
    openvdb::FloatGrid::Ptr grid = toFloatGrid(base);
    if (!grid) {
        DSM_THROW(SceneError, "grid '" << desc.grid << "' in " << fileName(path) << " holds " << base->valueType()
                                       << " values; a density must be a float or double scalar grid");
    }
    if (base->isType<openvdb::DoubleGrid>()) {
        notes.push_back("converted double grid '" + desc.grid + "' in " + fileName(path) + " to float");
    }

    // 4. to 8. OpenVDB throws its own exceptions on a grid it read but cannot use (a
    // transform of zero scale, say): each is a SceneError naming the grid.
    std::shared_ptr<VolumeData> data;
    try {
        // 4. The grid's transform must be affine (index space to world by one matrix).
        if (!grid->transform().isLinear()) {
            DSM_THROW(SceneError, "grid '" << desc.grid << "' in " << fileName(path) << " has a "
                                           << grid->transform().mapType()
                                           << " transform; only linear (affine) grid transforms are supported: "
                                              "resample it to a linear transform");
        }

        // 5. Level sets are distances, not densities.
        if (grid->getGridClass() == openvdb::GRID_LEVEL_SET) {
            if (desc.levelSet == LevelSetPolicy::Refuse) {
                DSM_THROW(SceneError,
                          "grid '" << desc.grid << "' in " << fileName(path)
                                   << " is a level set, not a density; convert it to a fog volume (Houdini: Convert "
                                      "VDB, Convert To: Fog Volume; OpenVDB: tools::sdfToFogVolume) or set level_set: "
                                      "fog to convert it on load");
            }
            float minValue = std::numeric_limits<float>::infinity();
            for (auto it = grid->cbeginValueOn(); it; ++it) {
                minValue = std::min(minValue, *it);
            }
            const float band = std::min(std::abs(minValue), grid->background());
            openvdb::tools::sdfToFogVolume(*grid);
            std::ostringstream os;
            os << "converted level set '" << desc.grid << "' in " << fileName(path)
               << " to fog: density ramps from 0 at the surface to 1 at " << band
               << " world units inside (the inner half of the narrow band), 1 deeper inside";
            notes.push_back(os.str());
        } else if (grid->background() != 0.0f) {
            // Only active regions are marched; inside them the inactive voxels would read the
            // background, so a non-zero background would add density in patches.
            const float bg = grid->background();
            openvdb::tools::changeBackground(grid->tree(), 0.0f);
            std::ostringstream os;
            os << "grid '" << desc.grid << "' in " << fileName(path) << " has background " << bg
               << "; inactive voxels are read as 0 (only active voxels carry density)";
            notes.push_back(os.str());
        }

        // 6. NaN voxels would spread through trilinear interpolation: read them as 0.
        std::size_t nanCount = 0;
        for (auto it = grid->tree().beginValueAll(); it; ++it) {
            if (std::isnan(*it)) {
                it.setValue(0.0f);
                ++nanCount;
            }
        }
        if (nanCount > 0) {
            std::ostringstream os;
            os << "grid '" << desc.grid << "' in " << fileName(path) << " has " << nanCount
               << " NaN values; they are read as 0 (empty)";
            notes.push_back(os.str());
        }

        // 7. Index space to world: the file's own map, then the scene transform.
        // OpenVDB's Mat4d acts on row vectors (p' = p M, translation in row 3): transpose it.
        const openvdb::Mat4d gm = grid->transform().baseMap()->getAffineMap()->getMat4();
        Matrix4 indexToGrid;
        for (int r = 0; r < 4; ++r) {
            for (int c = 0; c < 4; ++c) {
                indexToGrid.m[static_cast<std::size_t>(r)][static_cast<std::size_t>(c)] = gm(c, r);
            }
        }
        data = std::make_shared<VolumeData>();
        data->kind = VolumeData::Kind::Grid;
        data->label = label;
        data->localToWorld = desc.transform * indexToGrid;
        data->worldToLocal = checkedInverse(data->localToWorld, "grid '" + desc.grid + "' in " + fileName(path) +
                                                                    " (its own transform times the scene's)");
        for (int c = 0; c < 3; ++c) {
            data->sigma[c] = desc.densityScale * desc.color[static_cast<std::size_t>(c)];
        }
        data->rgb = !allEqual(data->sigma);

        const std::uint64_t voxels = grid->activeVoxelCount();
        const openvdb::Vec3d voxelSize = grid->voxelSize();
        data->hasDensity = !grid->empty() && grid->tree().activeVoxelCount() + grid->tree().activeTileCount() > 0;
        if (data->hasDensity) {
            const openvdb::CoordBBox box = grid->evalActiveVoxelBoundingBox();
            // Trilinear density is non-zero only within one voxel of an active voxel's centre.
            data->localMin = Vec3(box.min().x() - 1, box.min().y() - 1, box.min().z() - 1);
            data->localMax = Vec3(box.max().x() + 1, box.max().y() + 1, box.max().z() + 1);
            // Marching happens in index space: an identity-transform shallow copy (sharing the
            // tree) lets the intersector accept grids with non-uniform voxels too.
            // The marcher reads leaf buffers directly (TrilinearSampler.h): make sure every one
            // is allocated and loaded now, on this thread.
            for (auto leaf = grid->tree().beginLeaf(); leaf; ++leaf) {
                leaf->buffer().data();
            }
            openvdb::FloatGrid::Ptr indexGrid = grid->copy();
            indexGrid->setTransform(openvdb::math::Transform::createLinearTransform(1.0));
            data->grid = indexGrid;
            // Dilation 1: the trilinear stencil reads one voxel beyond the active ones.
            data->intersector = std::make_shared<detail::GridIntersector>(*indexGrid, 1);
        } else {
            notes.push_back("grid '" + desc.grid + "' in " + fileName(path) + " has no active voxels: it adds no density");
        }
        std::ostringstream d;
        d << label << ": " << (base->isType<openvdb::DoubleGrid>() ? "double" : "float") << " "
          << gridClassName(grid->getGridClass()) << ", " << voxels << " active voxels, voxel size " << voxelSize.x();
        if (voxelSize.x() != voxelSize.y() || voxelSize.x() != voxelSize.z()) {
            d << " x " << voxelSize.y() << " x " << voxelSize.z();
        }
        d << ", extinction " << data->sigma[0];
        if (data->rgb) {
            d << ' ' << data->sigma[1] << ' ' << data->sigma[2];
        }
        d << " per unit density";
        if (data->hasDensity) {
            // What the user placed, in the scene's units: where it is, and the densities it holds
            // (a transform that scales the grid does not scale its density: docs/SCENE.md).
            const openvdb::math::MinMax<float> range = openvdb::tools::minMax(grid->tree());
            Vec3 lo, hi;
            detail::worldBox(*data, lo, hi);
            d << ", densities " << range.min() << " to " << range.max() << ", world box (" << lo.x << ", " << lo.y << ", "
              << lo.z << ") to (" << hi.x << ", " << hi.y << ", " << hi.z << ")";
        }
        data->description = d.str();
    } catch (const dsm::Error&) {
        throw;
    } catch (const std::exception& e) {
        DSM_THROW(SceneError, "grid '" << desc.grid << "' in " << fileName(path) << " cannot be used: " << e.what()
                                       << "; the file may be corrupt");
    }

    mImpl->volumes.push_back(std::move(data));
    if (mImpl->volumes.back()->rgb) {
        mImpl->channels = 3;
    }
    if (note) {
        for (std::size_t i = 0; i < notes.size(); ++i) {
            *note += (i ? "; " : "") + notes[i];
        }
    }
}

void VolumeScene::addBox(const BoxVolumeDesc& desc)
{
    std::ostringstream labelStream;
    labelStream << "box " << mImpl->volumes.size();
    const std::string label = labelStream.str();
    for (int a = 0; a < 3; ++a) {
        if (!std::isfinite(desc.min[a]) || !std::isfinite(desc.max[a]) || desc.min[a] > desc.max[a]) {
            DSM_THROW(SceneError, label << " has corners " << desc.min << " and " << desc.max
                                        << ", expected finite corners with min <= max in every axis");
        }
    }
    for (float v : desc.density) {
        if (!std::isfinite(v) || v < 0.0f) {
            DSM_THROW(SceneError, label << " has density " << desc.density[0] << ' ' << desc.density[1] << ' '
                                        << desc.density[2] << ", expected finite numbers >= 0");
        }
    }
    auto data = std::make_shared<VolumeData>();
    data->kind = VolumeData::Kind::Box;
    data->label = label;
    data->localToWorld = desc.transform;
    data->worldToLocal = checkedInverse(desc.transform, label);
    data->localMin = desc.min;
    data->localMax = desc.max;
    for (int c = 0; c < 3; ++c) {
        data->sigma[c] = desc.density[static_cast<std::size_t>(c)];
    }
    data->rgb = !allEqual(data->sigma);
    std::ostringstream d;
    // Six significant digits, as a user writes them: 1.1, not 1.1000000000000001.
    d << label << ": homogeneous box (" << desc.min.x << ", " << desc.min.y << ", " << desc.min.z << ") to ("
      << desc.max.x << ", " << desc.max.y << ", " << desc.max.z << "), extinction " << data->sigma[0];
    if (data->rgb) {
        d << ' ' << data->sigma[1] << ' ' << data->sigma[2];
    }
    data->description = d.str();
    mImpl->volumes.push_back(std::move(data));
    if (mImpl->volumes.back()->rgb) {
        mImpl->channels = 3;
    }
}

bool VolumeScene::empty() const
{
    return mImpl->volumes.empty();
}

std::size_t VolumeScene::size() const
{
    return mImpl->volumes.size();
}

const std::string& VolumeScene::label(std::size_t i) const
{
    return mImpl->volumes.at(i)->label;
}

double VolumeScene::voxelSize(std::size_t i) const
{
    const detail::VolumeData& v = *mImpl->volumes.at(i);
    return v.kind == detail::VolumeData::Kind::Grid ? detail::smallestVoxelSide(v) : 0.0;
}

bool VolumeScene::densityCorners(std::size_t i, Vec3 corners[8]) const
{
    const detail::VolumeData& v = *mImpl->volumes.at(i);
    if (!v.hasDensity) {
        return false;
    }
    for (int c = 0; c < 8; ++c) {
        corners[c] = v.localToWorld.transformPoint(Vec3((c & 1) ? v.localMax.x : v.localMin.x,
                                                        (c & 2) ? v.localMax.y : v.localMin.y,
                                                        (c & 4) ? v.localMax.z : v.localMin.z));
    }
    return true;
}

int VolumeScene::channels() const
{
    return mImpl->channels;
}

std::unique_ptr<VolumeMarcher> VolumeScene::makeMarcher(double step) const
{
    return makeMarcher(step, VolumeMarchOptions());
}

std::unique_ptr<VolumeMarcher> VolumeScene::makeMarcher(double step, const VolumeMarchOptions& options) const
{
    return makeMarcher(std::vector<double>(mImpl->volumes.size(), step), options);
}

std::size_t VolumeScene::volumeCount() const
{
    return mImpl->volumes.size();
}

std::unique_ptr<VolumeMarcher> VolumeScene::makeMarcher(const std::vector<double>& steps) const
{
    return makeMarcher(steps, VolumeMarchOptions());
}

std::unique_ptr<VolumeMarcher> VolumeScene::makeMarcher(const std::vector<double>& steps,
                                                        const VolumeMarchOptions& options) const
{
    if (steps.size() != mImpl->volumes.size()) {
        DSM_THROW(ValueError, steps.size() << " volume steps for " << mImpl->volumes.size()
                                           << " volumes; expected one per volume");
    }
    for (const double step : steps) {
        if (!(std::isfinite(step) && step > 0.0)) {
            DSM_THROW(ValueError, "volume step is " << step << ", expected a finite number of world units > 0");
        }
    }
    return detail::makeSceneMarcher(mImpl->volumes, mImpl->channels, steps, options);
}

std::vector<VolumeStepChoice> VolumeScene::chooseSteps(double budget, const LightDesc& light) const
{
    return detail::chooseVolumeSteps(mImpl->volumes, mImpl->channels, budget, light);
}

void VolumeScene::bounds(Vec3& lo, Vec3& hi) const
{
    const double inf = std::numeric_limits<double>::infinity();
    lo = Vec3(inf, inf, inf);
    hi = Vec3(-inf, -inf, -inf);
    for (const auto& v : mImpl->volumes) {
        if (!v->hasDensity) {
            continue;
        }
        Vec3 vlo, vhi;
        detail::worldBox(*v, vlo, vhi);
        lo = Vec3(std::min(lo.x, vlo.x), std::min(lo.y, vlo.y), std::min(lo.z, vlo.z));
        hi = Vec3(std::max(hi.x, vhi.x), std::max(hi.y, vhi.y), std::max(hi.z, vhi.z));
    }
}

std::vector<std::string> VolumeScene::describe() const
{
    std::vector<std::string> lines;
    for (const auto& v : mImpl->volumes) {
        lines.push_back(v->description);
    }
    return lines;
}

} // namespace dsm
