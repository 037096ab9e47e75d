#pragma once
/// @file SceneFile.h
/// @brief JSON scene files (docs/SCENE.md): a light, a camera, map settings and objects.

#include "bake/Bake.h"
#include "core/LightFit.h"
#include "core/LightProjection.h"
#include "surface/SurfaceScene.h"
#include "volume/VdbVolumes.h"

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace dsm {

/// The viewer's camera of `dsm render` (a pinhole).
struct CameraDesc
{
    Vec3 from{6, 4, 6};
    Vec3 to{0, 1, 0};
    Vec3 up{0, 1, 0};
    double fov = 40; ///< full angle in degrees across the shorter image side (vertical when landscape)
    int width = 640;
    int height = 480;
};

/// Which of the accuracy knobs the scene file sets (they win over `max_error`'s choice).
struct ExplicitKnobs
{
    bool samples = false, volumeStep = false, epsilon = false;
};

/// Where one of the scene's objects lies in the light's view.
struct ObjectExtent
{
    std::string label; ///< for messages: "objects[2] \"ground\"", "objects[0] (vdb smoke.vdb)"
    LightExtent extent;
    bool planar = false; ///< a quad: it cannot shadow itself
    bool castsShadows = true; ///< false: a receiver only (`"casts_shadows": false`), in no map
};

/// A scene file, loaded: surfaces committed, volumes loaded, settings filled in.
struct Scene
{
    std::string path;           ///< for messages ("standard input" for "-")
    std::string folder;         ///< where relative data paths start
    std::optional<int> frame;   ///< the frame its `$F` paths name (SceneSequence), if any
    /// What the surfaces and the volumes were built from (the objects' JSON, frame paths
    /// substituted): a frame whose keys are the previous frame's keeps its surfaces or volumes.
    std::string surfaceKey, volumeKey;
    bool reusedSurfaces = false, reusedVolumes = false; ///< kept from the previous frame
    LightDesc light;            ///< as written; the parts lightFit names are placeholders
    LightFitParts lightFit;     ///< the light's omitted or "auto" size (fov), near and far
    std::vector<ObjectExtent> objectExtents; ///< one per object, in file order
    std::optional<CameraDesc> camera;
    BakeSettings settings;
    ExplicitKnobs explicitKnobs;
    double maxError = 0; ///< the map block's `max_error` (0: none): choose the knobs for it
    bool mipmap = false; ///< the map block's `mipmap`: write prefiltered levels too (io/MipMap.h)
    std::unique_ptr<SurfaceScene> surfaces; ///< null when the scene has no surfaces
    std::unique_ptr<VolumeScene> volumes;   ///< null when the scene has no volumes
    std::vector<std::string> notes;         ///< things worth telling the user (converted grids...)

    /// The view a bake takes of it, its light fitted for settings.width x settings.height.
    BakeScene bakeScene() const;

    /// The light for a width x height map: lightFit's parts fitted to the objects (fitLight).
    /// @throw SceneError if they cannot be (every object behind a spot light)
    LightDesc lightFor(int width, int height) const;
    /// Every object's extent, together.
    LightExtent objectsExtent() const;
    /// @brief One line per object that the light for a width x height map does not take in
    /// whole ("objects[1] (sphere) reaches outside the light's 4 x 4 window ...").
    ///
    /// A quad partly across the window (a ground larger than the window, the usual case) is
    /// not mentioned unless an object partly outside the window lies deeper than its nearest
    /// point, which its shadow might fall on: a quad does not shadow itself.
    std::vector<std::string> objectsOutsideLight(int width, int height) const;
    /// @brief One line per shadow-casting object that covers fewer than 4 pixels of a width x
    /// height map across its larger side (its shadow is lost in the filter), naming the
    /// resolution that would give it 16.
    std::vector<std::string> objectsTooSmall(int width, int height) const;
};

/// @brief @a text with `$F` replaced by @a frame and `$F2` ... `$F9` by @a frame padded
/// with zeros to that many digits (Houdini's `$F4`: smoke.0042.vdb), `$$` by `$`.
std::string substituteFrame(const std::string& text, int frame);
/// Whether @a text names a frame: `$F` or `$F2` ... `$F9`.
bool namesFrame(const std::string& text);

/// `--frames A-B[:STEP]` or `A`: frames A, A + STEP, ... up to B.
struct FrameRange
{
    int first = 1, last = 1, step = 1;
    std::vector<int> frames() const;
};
/// @throw ValueError naming what is wrong ("--frames 10-1: the last frame is before the first")
FrameRange parseFrameRange(const std::string& text);

/// What a scene file asks for, read without loading its data: for checking a farm's jobs
/// before they are submitted.
struct SceneOutline
{
    BakeSettings settings; ///< the map block, as parseScene reads it
    LightType lightType = LightType::Directional;
};

/// @brief Reads @a path's light and map blocks as parseScene does, and checks that every data
/// file its objects name exists at each of @a frames (nullopt: the scene as it is), resolved
/// as the bake resolves them.
/// @throw IoError if the file cannot be read; SceneError as parseScene, the first missing file
///        named with its object, frame and path
SceneOutline outlineScene(const std::string& path, const std::vector<std::optional<int>>& frames);

/// @brief A scene file baked frame after frame: its text is read once; each frame's data paths
/// have `$F`, `$F4`... replaced by the frame's number, and what the frame before loaded is kept
/// when its files and settings are the same: a static groom or mesh is read and its BVH built
/// once, a static VDB read once, while an animated smoke is read frame by frame.
class SceneSequence
{
public:
    /// @throw IoError if the file cannot be read
    explicit SceneSequence(const std::string& path);
    /// The scene at @a frame (a file it names that does not exist is a SceneError naming the
    /// frame and the path). The Scene of the call before is consumed: keep no reference to it.
    /// @throw SceneError as loadScene
    Scene& load(int frame);
    /// Whether any of the scene's data paths names a frame.
    bool animated() const { return mAnimated; }
    /// Whether the scene file's map block gives a `max_error`.
    bool asksForMaxError() const { return mAsksForMaxError; }
    /// Drops what the last load kept: the next load builds every surface and volume anew.
    void forget();

private:
    std::string mPath, mText, mFolder;
    bool mAnimated = false, mAsksForMaxError = false;
    std::unique_ptr<Scene> mScene;
};

/// @brief Reads and checks a scene file, loads every file it names (relative to the scene's
/// folder; to the working folder for "-", standard input, or another pipe), and builds the
/// surfaces and volumes.
/// @throw SceneError with one line naming the file, the JSON path and what is wrong
/// ("scene.json: objects[2].opacity: expected a number in [0, 1] or [r, g, b], got 1.5")
Scene loadScene(const std::string& path);

/// Parses scene JSON text (for tests); @a path names it in messages and anchors relative paths.
Scene parseScene(const std::string& text, const std::string& path);
/// Parses scene JSON text named @a path in messages, its relative paths under @a folder; at
/// @a frame if given (without one, a path naming a frame is refused). The surfaces or volumes
/// of @a previous (the frame before) are moved into the result when their keys match.
Scene parseScene(const std::string& text, const std::string& path, const std::string& folder,
                 std::optional<int> frame = std::nullopt, Scene* previous = nullptr);

} // namespace dsm
