#pragma once
/// @file SceneObjects.h
/// @brief Internals of scene/: the object types of a scene file's "objects" (docs/SCENE.md),
/// each parsing its own parameters, in one table keyed by type name. Private to scene/.
///
/// The caller (SceneFile.cpp's parseObject) does what every object shares: its type, name,
/// "transform" and "motion" before the type's parse, and after it, adding what the parse made
/// to the scene's surfaces or volumes and measuring where it lies in the light's view.

#include "scene/SceneFile.h"

#include <optional>
#include <string>
#include <vector>

namespace dsm {
namespace detail {

class SceneValue;

/// What an object type's parse is given: the object and what the caller read of it.
struct ObjectParameters
{
    const SceneValue& object; ///< the object's JSON ("objects[2]")
    const Scene& scene;       ///< its folder and frame, where its data paths resolve
    const Matrix4& transform; ///< its "transform" (identity when it has none)
    const Motion& motion;     ///< its "motion" placements (empty when it has none)
};

/// What an object type's parse makes, for the caller to add to the scene: surfaces (one
/// object may give several meshes, curve sets or point sets: a file's), or one volume.
struct ObjectParts
{
    std::vector<TriangleMesh> meshes;
    std::vector<CurveSet> curves;
    std::vector<PointSet> points;
    std::optional<BoxVolumeDesc> box;
    std::optional<VdbVolumeDesc> vdb;
};

/// One object type of a scene file.
struct ObjectType
{
    const char* name; ///< its "type" in the file: "quad", "vdb"
    bool volume;      ///< marched, not traced: never motion-blurred; a frame may keep the volumes alone
    bool planar;      ///< it cannot shadow itself (ObjectExtent::planar)
    /// @brief Checks the object's keys and reads its parameters.
    /// @throw SceneError naming the file, the JSON path and what is wrong
    ObjectParts (*parse)(const ObjectParameters& parameters);
};

/// Every object type, in the order the unknown-type message lists them.
const std::vector<ObjectType>& objectTypes();
/// The type named @a name, or null when there is none.
const ObjectType* findObjectType(const std::string& name);
/// Every type's name, for the unknown-type message: "quad, sphere, ..., box_volume or vdb".
std::string objectTypeList();

/// @brief A data file named in the scene (the string @a v), relative to the scene's folder (the
/// scene file's, or the working folder for a scene from a pipe), its `$F` replaced by the
/// scene's frame.
/// @throw SceneError if it names a frame and the scene has none, or the file does not exist
std::string resolve(const SceneValue& v, const Scene& scene);

} // namespace detail
} // namespace dsm
