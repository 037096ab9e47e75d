#pragma once
/// @file SceneFile.h
/// @brief JSON scene files (docs/SCENE.md): a light, a camera, map settings and objects.

#include "bake/Bake.h"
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
    double fov = 40; ///< full vertical angle in degrees
    int width = 640;
    int height = 480;
};

/// Which of the accuracy knobs the scene file sets (they win over `max_error`'s choice).
struct ExplicitKnobs
{
    bool samples = false, volumeStep = false, epsilon = false;
};

/// A scene file, loaded: surfaces committed, volumes loaded, settings filled in.
struct Scene
{
    std::string path;
    LightDesc light;
    std::optional<CameraDesc> camera;
    BakeSettings settings;
    ExplicitKnobs explicitKnobs;
    double maxError = 0; ///< the map block's `max_error` (0: none): choose the knobs for it
    std::unique_ptr<SurfaceScene> surfaces; ///< null when the scene has no surfaces
    std::unique_ptr<VolumeScene> volumes;   ///< null when the scene has no volumes
    std::vector<std::string> notes;         ///< things worth telling the user (converted grids...)

    /// The view a bake takes of it.
    BakeScene bakeScene() const;
};

/// @brief Reads and checks a scene file, loads every file it names (relative to the scene's
/// folder), and builds the surfaces and volumes.
/// @throw SceneError with one line naming the file, the JSON path and what is wrong
/// ("scene.json: objects[2].opacity: expected a number in [0, 1] or [r, g, b], got 1.5")
Scene loadScene(const std::string& path);

/// Parses scene JSON text (for tests); @a path names it in messages and anchors relative paths.
Scene parseScene(const std::string& text, const std::string& path);

} // namespace dsm
