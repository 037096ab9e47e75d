#include "surface/MeshLoader.h"

#include "core/Error.h"
#include "core/InputFile.h"
#include "core/Strings.h"
#include "surface/EmbreeXmlReader.h"
#include "surface/PlyReader.h"

#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <assimp/mesh.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <cerrno>
#include <cstdio>
#include <limits>

namespace dsm {

TriangleMesh loadMesh(const std::string& path, const Matrix4& transform)
{
    // A .ply file is read natively: one streaming pass straight into the final arrays, where
    // assimp's importer needed about 650 bytes a vertex (issue 11).
    if (isEmbreeXmlPath(path)) {
        return loadEmbreeXmlMesh(path, transform); // Embree's scenes: their triangle and quad meshes
    }
    if (hasExtension(path, ".ply")) {
        TriangleMesh mesh = readPly(path);
        transformMesh(mesh, transform);
        validate(mesh);
        return mesh;
    }
    return loadMeshWithAssimp(path, transform);
}

std::vector<TriangleMesh> loadMeshes(const std::string& path, const Matrix4& transform)
{
    if (isEmbreeXmlPath(path)) {
        return loadEmbreeXmlMeshes(path, transform);
    }
    std::vector<TriangleMesh> meshes;
    meshes.push_back(loadMesh(path, transform));
    return meshes;
}

TriangleMesh loadMeshWithAssimp(const std::string& path, const Matrix4& transform)
{
    // 1. A readable regular file (not a directory or a pipe, on which assimp would hang or
    //    riddle): that is an IoError, not a format problem.
    checkInputFile(path, "mesh");

    // 2. Let assimp read, triangulate and flatten it; drop points and lines.
    Assimp::Importer importer;
    importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
    const unsigned flags = aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_PreTransformVertices |
                           aiProcess_SortByPType | aiProcess_ValidateDataStructure;
    const aiScene* scene = importer.ReadFile(path, flags);
    if (!scene) {
        DSM_THROW(SceneError, "cannot read mesh '" << path << "': " << importer.GetErrorString());
    }
    if (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) {
        DSM_THROW(SceneError, "cannot read mesh '" << path << "': assimp marked the scene incomplete");
    }

    // 3. Merge all meshes; their vertices are already in the file's root space.
    TriangleMesh mesh;
    mesh.name = path;
    std::vector<float> alpha;
    bool translucent = false;
    for (unsigned mi = 0; mi < scene->mNumMeshes; ++mi) {
        const aiMesh* m = scene->mMeshes[mi];
        if (!m || !(m->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) {
            continue;
        }
        const std::size_t base = mesh.vertexCount();
        if (base + m->mNumVertices > std::numeric_limits<std::uint32_t>::max()) {
            DSM_THROW(SceneError, "mesh '" << path << "' has more than 2^32 - 1 vertices");
        }
        for (unsigned v = 0; v < m->mNumVertices; ++v) {
            mesh.positions.push_back(m->mVertices[v].x);
            mesh.positions.push_back(m->mVertices[v].y);
            mesh.positions.push_back(m->mVertices[v].z);
            const float a = m->mColors[0] ? m->mColors[0][v].a : 1.0f;
            translucent = translucent || !(a >= 1.0f);
            alpha.push_back(a);
        }
        for (unsigned fi = 0; fi < m->mNumFaces; ++fi) {
            const aiFace& face = m->mFaces[fi];
            if (face.mNumIndices != 3) {
                continue; // a point or line that survived: no surface
            }
            for (unsigned k = 0; k < 3; ++k) {
                if (face.mIndices[k] >= m->mNumVertices) {
                    DSM_THROW(SceneError, "mesh '" << path << "': face " << fi << " of mesh " << mi << " uses vertex "
                                                   << face.mIndices[k] << " but that mesh has " << m->mNumVertices
                                                   << " vertices");
                }
                mesh.triangles.push_back(static_cast<std::uint32_t>(base + face.mIndices[k]));
            }
        }
    }
    if (mesh.triangles.empty()) {
        DSM_THROW(SceneError, "mesh '" << path << "' contains no triangles (" << scene->mNumMeshes
                                       << " meshes); expected a surface mesh");
    }
    if (translucent) {
        mesh.vertexOpacity = std::move(alpha);
    }

    // 4. Place it and check it.
    transformMesh(mesh, transform);
    validate(mesh);
    return mesh;
}

std::vector<PointSet> loadPoints(const std::string& path, const Matrix4& transform)
{
    const std::string ext = lowerExtension(path);
    if (ext == ".ply") {
        PointSet points = readPlyPoints(path);
        transformPoints(points, transform);
        validate(points);
        return {std::move(points)};
    }
    if (isEmbreeXmlPath(path)) {
        return loadEmbreeXmlPoints(path, transform);
    }
    DSM_THROW(SceneError, "point cloud '" << path << "': unknown extension '" << ext
                                          << "'; expected .ply (a vertex list) or Embree .xml / .xml.gz");
}

} // namespace dsm
