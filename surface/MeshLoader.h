#pragma once
/// @file MeshLoader.h
/// @brief Reads triangle meshes (OBJ, PLY and the other formats assimp reads) into a TriangleMesh.

#include "core/Math.h"
#include "surface/Geometry.h"

#include <string>
#include <vector>

namespace dsm {

/// @brief Loads every mesh of a file, merged into one triangulated TriangleMesh: `.ply` files
/// (any case) with readPly(), every other format through assimp.
///
/// The node hierarchy is flattened (each mesh is placed by its node transforms), polygons are
/// triangulated, identical vertices are joined, and points and lines are dropped. Then
/// @a transform is applied to every position. `name` is @a path; `opacity` is 1; `quads` stays
/// empty.
///
/// Per-vertex opacity: when the file carries per-vertex colours (the first colour set), their
/// alpha becomes `vertexOpacity`, but only if some alpha is below 1 (an all-opaque alpha channel
/// carries no information and is dropped). Vertices of meshes without colours get 1. Material
/// opacity (OBJ `d`, ...) is ignored.
///
/// readPly() gives the same triangles, vertices and per-vertex opacity (the `alpha` property) as
/// assimp did on PLY files, in one pass and bounded memory, with two differences: identical
/// vertices are not joined, and a face of fewer than 3 vertices is refused (assimp dropped it
/// as a point or line), as is anything else malformed (see PlyReader.h).
///
/// @param path      the mesh file; `.ply` selects readPly(), any other extension (or content)
///                  selects the assimp importer
/// @param transform applied to the positions after loading
/// @throw IoError    if the file cannot be opened ("cannot open mesh 'x.ply': No such file or directory")
/// @throw SceneError if readPly() or assimp cannot read it (with their message), it has no
///                   triangles, or the result fails validate()
///
/// @code
/// TriangleMesh bunny = loadMesh("bunny.ply", Matrix4::scale({10, 10, 10}));
/// bunny.opacity = {0.5f, 0.5f, 0.5f};
/// @endcode
TriangleMesh loadMesh(const std::string& path, const Matrix4& transform = Matrix4::identity());

/// @brief As loadMesh(), keeping apart what moves: an Embree XML scene's still meshes merged
/// into the first, then each mesh a <TransformAnimation> moves by itself, with its Motion (in
/// its own space). Other files: loadMesh()'s one mesh.
std::vector<TriangleMesh> loadMeshes(const std::string& path, const Matrix4& transform = Matrix4::identity());

/// @brief loadMesh() through assimp for every format, `.ply` included: the reference the native
/// PLY reader is tested against, and a way to get assimp's joined vertices. Same contract as
/// loadMesh(), at assimp's memory cost (hundreds of bytes a vertex).
TriangleMesh loadMeshWithAssimp(const std::string& path, const Matrix4& transform = Matrix4::identity());

/// @brief Loads a file's particles: a PLY vertex list (readPlyPoints: `x y z`, optional
/// `radius` or `pscale`, optional `opacity`) or Embree XML `<Points>` (loadEmbreeXmlPoints, one
/// set per element), with @a transform applied (radii scale with it) and each set validated.
/// @throw IoError, SceneError as the readers; SceneError for another extension
std::vector<PointSet> loadPoints(const std::string& path, const Matrix4& transform = Matrix4::identity());

} // namespace dsm
