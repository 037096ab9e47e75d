// Mesh loading against its floor: reading the file's bytes, and building Embree's BVH.
//
//   dsm_bench_mesh_load MESH MODE
//
// MODE is one of
//   read        fread the whole file in 1 MiB chunks (the floor of any loader)
//   native      loadMesh() (readPly() for .ply files)
//   assimp      loadMeshWithAssimp()
//   native+bvh  loadMesh(), then SurfaceScene::addMesh() and commit() (Embree's BVH)
//   assimp+bvh  likewise through assimp
// and one line is printed: the seconds of each phase and the process's peak resident size
// (getrusage), so run one mode per process. Issue 11 asks that loading cost no more than
// reading plus building the BVH.

#include "core/Error.h"
#include "surface/Geometry.h"
#include "surface/MeshLoader.h"
#include "surface/SurfaceScene.h"

#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

namespace {

double seconds(std::chrono::steady_clock::time_point since)
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

double peakMegabytes()
{
    rusage usage{};
    getrusage(RUSAGE_SELF, &usage);
    return double(usage.ru_maxrss) / 1024.0; // KiB on Linux
}

} // namespace

int main(int argc, char** argv)
{
    if (argc != 3) {
        std::fprintf(stderr, "usage: %s MESH read|native|assimp|native+bvh|assimp+bvh\n", argv[0]);
        return 2;
    }
    const std::string path = argv[1], mode = argv[2];
    try {
        const auto start = std::chrono::steady_clock::now();
        if (mode == "read") {
            std::FILE* f = std::fopen(path.c_str(), "rb");
            if (!f) {
                std::perror(path.c_str());
                return 1;
            }
            std::vector<char> buffer(1 << 20);
            std::size_t total = 0, got;
            while ((got = std::fread(buffer.data(), 1, buffer.size(), f)) > 0) {
                total += got;
            }
            std::fclose(f);
            std::printf("%s read: %zu bytes in %.3f s, peak %.1f MB\n", path.c_str(), total, seconds(start),
                        peakMegabytes());
            return 0;
        }
        const bool bvh = mode == "native+bvh" || mode == "assimp+bvh";
        const bool assimp = mode == "assimp" || mode == "assimp+bvh";
        if (!bvh && !assimp && mode != "native") {
            std::fprintf(stderr, "unknown mode '%s'\n", mode.c_str());
            return 2;
        }
        dsm::TriangleMesh mesh = assimp ? dsm::loadMeshWithAssimp(path) : dsm::loadMesh(path);
        const double load = seconds(start);
        const double loadPeak = peakMegabytes();
        const std::size_t vertices = mesh.vertexCount(), triangles = mesh.triangles.size() / 3;
        const double geometryMb =
            double(mesh.positions.size() * 4 + mesh.triangles.size() * 4 + mesh.vertexOpacity.size() * 4) / 1048576.0;
        double build = 0;
        if (bvh) {
            const auto buildStart = std::chrono::steady_clock::now();
            dsm::SurfaceScene scene;
            scene.addMesh(std::move(mesh));
            scene.commit();
            build = seconds(buildStart);
        }
        std::printf("%s %s: %zu vertices, %zu triangles, geometry %.1f MB; load %.3f s (peak %.1f MB)", path.c_str(),
                    mode.c_str(), vertices, triangles, geometryMb, load, loadPeak);
        if (bvh) {
            std::printf(", BVH %.3f s", build);
        }
        std::printf(", peak %.1f MB\n", peakMegabytes());
    } catch (const dsm::Error& e) {
        std::fprintf(stderr, "dsm_bench_mesh_load: %s\n", e.what());
        return 1;
    }
    return 0;
}
