#pragma once
/// @file PlyReader.h
/// @brief A native, streaming reader of PLY triangle meshes (ascii and both binary encodings),
/// used by loadMesh() for `.ply` files instead of assimp. Needs neither Embree nor assimp.

#include "surface/Geometry.h"

#include <string>

namespace dsm {

/// @brief Reads the faces of a PLY file into a TriangleMesh, in one buffered pass with bounded
/// memory: positions, per-vertex alpha and triangle indices go straight into their final arrays.
///
/// What is read:
/// - `format ascii 1.0`, `binary_little_endian 1.0` and `binary_big_endian 1.0`; `comment` and
///   `obj_info` lines; elements in any order; every PLY scalar type (`char uchar short ushort int
///   uint float double` and the `int8 uint8 int16 uint16 int32 uint32 float32 float64` aliases).
/// - Element `vertex`: properties `x`, `y`, `z` (any scalar type, converted to float; they must be
///   finite) and optional `alpha`: unsigned integer types are divided by their maximum (uchar
///   51 -> 0.2), signed integer types by their maximum, float and double taken as they are.
/// - Element `face`: the list `vertex_indices` (or `vertex_index`) of any integer count and index
///   type; a polygon of n >= 3 vertices becomes the fan (v0, v[k-1], v[k]) for k = 2 .. n-1.
/// - Every other element, and every other property (scalar or list), is skipped.
///
/// The result matches what assimp's PLY importer gave loadMesh(): vertices that no face uses are
/// dropped (order kept), and `vertexOpacity` is the alpha of the used vertices, kept only if
/// some alpha is below 1. Identical vertices are not joined (rays do not need it). `name` is
/// @a path; no transform is applied and validate() is not called.
///
/// Before anything is allocated, the header's counts are checked against the bytes the file
/// has after its header (each item needs at least its fixed bytes in binary, two bytes per
/// value in ascii), so a header claiming 4 billion vertices in a 1 KB file is refused at once.
///
/// @throw IoError    the file cannot be opened or read
/// @throw SceneError the file is not a PLY mesh or is malformed: one message naming the file, the
///                   element, the item and property, and the line (ascii) or byte offset (binary),
///                   e.g. "mesh 'm.ply': PLY element 'face' item 0, property 'vertex_indices' (line
///                   12): vertex index 7 is out of range: the file has 3 vertices"
///
/// @code
/// TriangleMesh m = readPly("tris.ply");
/// transformMesh(m, transform);
/// validate(m);
/// @endcode
TriangleMesh readPly(const std::string& path);

/// @brief Reads the vertices of a PLY file as a point cloud (particles), with the same formats,
/// types, checks and messages as readPly: `x`, `y`, `z` each point's centre; optional `radius`
/// (or Houdini's `pscale`), finite and >= 0, default 1; optional `opacity` (or `alpha`, integer
/// types normalised as readPly's alpha) in [0, 1], kept in `pointOpacity` only if some point's
/// is below 1. Faces and other elements are skipped. `name` is @a path; no transform applied.
/// @throw IoError if the file cannot be read; SceneError if it is not a PLY point cloud
PointSet readPlyPoints(const std::string& path);

} // namespace dsm
