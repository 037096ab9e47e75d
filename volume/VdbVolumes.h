#pragma once
/// @file VdbVolumes.h
/// @brief The volumes of a scene (OpenVDB density grids and analytic boxes), marched into
/// volume transmittance along light rays.
///
/// This header includes no OpenVDB header: the grids live behind a pimpl, so code that bakes
/// volumes compiles without OpenVDB. See docs/VOLUME.md for the loading rules, the sample
/// placement and the measured accuracy.
///
/// @code
/// VolumeScene scene;
/// VdbVolumeDesc smoke;
/// smoke.file = "smoke.vdb";
/// smoke.densityScale = 2.0f;
/// std::string note;
/// scene.addVdb(smoke, &note);          // note says what was converted, if anything
/// auto marcher = scene.makeMarcher(0.1); // one per thread
/// VolumeTransmittanceBuilder builder(scene.channels(), 1e-4f);
/// marcher->march(ray, builder);
/// TransmittanceFunction t = builder.finish();
/// @endcode

#include "core/Math.h"
#include "core/VolumeSource.h"

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace dsm {

/// What to do with a grid whose class is level set (a signed distance field, not a density).
enum class LevelSetPolicy {
    Refuse,       ///< throw SceneError saying how to convert it
    ConvertToFog, ///< convert with OpenVDB's sdfToFogVolume and report it in the note
};

/// @brief One OpenVDB density grid placed in the scene.
///
/// Extinction per world unit at a point is density(point) * densityScale * color[c]. The grid
/// is placed by its file's own transform (index to grid world) followed by @c transform (grid
/// world to scene world).
struct VdbVolumeDesc
{
    std::string file;                ///< path of the .vdb file
    std::string grid = "density";    ///< name of the grid in the file
    Matrix4 transform;               ///< scene transform, applied after the file's own (affine)
    float densityScale = 1.0f;       ///< extinction multiplier, >= 0
    /// Extinction colour multiplier per channel, each >= 0; if not all equal the scene is RGB.
    std::array<float, 3> color{1.0f, 1.0f, 1.0f};
    LevelSetPolicy levelSet = LevelSetPolicy::Refuse;
    /// The most address space OpenVDB may take, beyond what the process already has, while it
    /// reads the file (a hostile file can make its reader allocate and clear gigabytes from
    /// one garbage size field); 0: no limit. It is a process-wide limit (RLIMIT_AS) for the
    /// duration of the read, so leave it 0 where other threads allocate meanwhile or under
    /// AddressSanitizer. The scene loader sets it from the file's size.
    std::uint64_t readMemoryLimit = 0;
};

/// @brief A box of constant extinction between two corners in its local space, placed by an
/// affine @c transform. For tests, examples and analytic checks.
struct BoxVolumeDesc
{
    Vec3 min{0, 0, 0};
    Vec3 max{1, 1, 1};
    /// Extinction per world unit along the ray (as for grids, the transform does not scale
    /// it), per channel, each >= 0; if not all equal the scene is RGB.
    std::array<float, 3> density{1.0f, 1.0f, 1.0f};
    Matrix4 transform; ///< local to world, affine and invertible
};

/// Options of a marcher beyond its step. The defaults are what the bake uses.
struct VolumeMarchOptions
{
    /// Skip empty space with OpenVDB's hierarchical DDA (the default). Off, a grid is marched
    /// over the whole bounding box of its active voxels: for benchmarks and tests only.
    bool skipEmptySpace = true;
};

/// @brief All the volumes of a scene; a VolumeSource for the bake.
///
/// Build it on one thread (addVdb, addBox), then call makeMarcher once per thread. A marcher
/// shares the loaded grids with the scene (read only) and keeps them alive, so it stays valid
/// when the scene is changed or destroyed; volumes added after makeMarcher are not seen by it.
class VolumeScene final : public VolumeSource
{
public:
    VolumeScene();
    ~VolumeScene() override;
    VolumeScene(VolumeScene&&) noexcept;
    VolumeScene& operator=(VolumeScene&&) noexcept;
    VolumeScene(const VolumeScene&) = delete;
    VolumeScene& operator=(const VolumeScene&) = delete;

    /// @brief Loads grid @c desc.grid of @c desc.file and adds it to the scene.
    ///
    /// Float grids (also those stored as half) are used as they are; double grids are
    /// converted to float. NaN voxels are read as 0 (and reported in the note). A level-set
    /// grid is refused or converted to fog as @c desc.levelSet says.
    /// @param note if not null, receives a line to print when something was converted or
    ///             ignored (empty otherwise)
    /// @throw IoError if the file does not exist or cannot be read
    /// @throw FormatError if the file is not an OpenVDB file
    /// @throw SceneError if the grid is missing (listing the grids there are), is not a
    ///        scalar float/double grid, is a refused level set, has a non-affine (frustum)
    ///        transform, or if densityScale, color or transform are invalid
    void addVdb(const VdbVolumeDesc& desc, std::string* note = nullptr);

    /// @brief Adds a homogeneous box.
    /// @throw SceneError if a corner or density is not finite, min > max in some axis, a
    ///        density is negative, or the transform is not affine and invertible
    void addBox(const BoxVolumeDesc& desc);

    /// True if no volume was added.
    bool empty() const;
    /// The number of volumes added (an empty grid counts, though it has no density).
    std::size_t size() const;

    int channels() const override;

    /// Volume @a i's name in messages ("smoke.vdb:density", "box 2").
    const std::string& label(std::size_t i) const;
    /// Volume @a i's smallest voxel side in world units; 0 for a box (no voxels).
    double voxelSize(std::size_t i) const;
    /// @brief The 8 world corners of the region where volume @a i can have density (a grid's
    /// active voxels and the trilinear reach beyond them; a box's corners), in @a corners.
    /// @return false (corners untouched) for a grid with no active voxels
    bool densityCorners(std::size_t i, Vec3 corners[8]) const;

    /// @throw ValueError if @a step is not finite and > 0
    std::unique_ptr<VolumeMarcher> makeMarcher(double step) const override;
    /// @throw ValueError if @a step is not finite and > 0
    std::unique_ptr<VolumeMarcher> makeMarcher(double step, const VolumeMarchOptions& options) const;

    /// size(), one step per volume in the order they were added.
    std::size_t volumeCount() const override;
    /// @throw ValueError unless there is one finite step > 0 per volume
    std::unique_ptr<VolumeMarcher> makeMarcher(const std::vector<double>& steps) const override;
    /// @throw ValueError unless there is one finite step > 0 per volume
    std::unique_ptr<VolumeMarcher> makeMarcher(const std::vector<double>& steps,
                                               const VolumeMarchOptions& options) const;

    /// @brief Per volume, the largest step within @a budget: 256 rays through the grid's
    /// density along @a light's rays are marched at voxel / 32 and at steps of 4, 2, 1, 1/2,
    /// 1/4 and 1/8 voxels; the coarsest step whose p99 error is within budget is kept, grown
    /// towards the next coarser by the trapezoid rule's h^2 law when that is checked to hold.
    /// About 20 ms to 1 s a grid. docs/ACCURACY.md.
    /// @throw ValueError if @a budget is not in (0, 1)
    std::vector<VolumeStepChoice> chooseSteps(double budget, const LightDesc& light) const override;

    void bounds(Vec3& lo, Vec3& hi) const override;

    /// One line per volume ("smoke.vdb:density float fog, 1049275 voxels, voxel 0.476, ...").
    std::vector<std::string> describe() const;

    struct Impl;

private:
    std::unique_ptr<Impl> mImpl;
};

} // namespace dsm
