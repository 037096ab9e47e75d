// A point light's map: its six cube faces, each baked as the square spot light
// cubeFaceLight gives, then written together as an image set named by the faces.

#include "bake/detail/Baker.h"

#include "core/Error.h"
#include "io/DtexImageSet.h"
#include "io/TemporaryFile.h"

#include <algorithm>
#include <chrono>
#include <filesystem>

namespace dsm {
namespace detail {

namespace {

void checkCubeSettings(const BakeSettings& s)
{
    if (s.width != s.height) {
        DSM_THROW(ValueError, "a point light's cube faces are square: the resolution is " << s.width << " x " << s.height
                                                                                          << "; give one number");
    }
    if (!s.region.empty() || !s.tiles.empty()) {
        DSM_THROW(ValueError, "region and tile bakes are of one image; a point light's map has six faces");
    }
}

// The face's scene: the point light replaced by the face's spot.
BakeScene faceScene(const BakeScene& scene, int face, int resolution)
{
    BakeScene f = scene;
    f.light = cubeFaceLight(scene.light, face, resolution);
    return f;
}

// One volume step for all faces, so that faces agree where they overlap.
BakeSettings cubeSettings(const BakeScene& scene, const BakeSettings& requested)
{
    checkCubeSettings(requested);
    BakeSettings s = requested;
    resolveAutoVolumeSteps(scene, s);
    return s;
}

} // namespace

BakeSummary bakeCube(const BakeScene& scene, const BakeSettings& requested, const std::string& outputPath,
                     const BakeProgressCallback& progress)
{
    const auto start = std::chrono::steady_clock::now();
    const BakeSettings settings = cubeSettings(scene, requested);
    BakeSummary total;
    if (!settings.traceOnly) {
        total.removedStaleFiles = removeStaleTemporaries(outputPath);
    }
    // Each face goes to a temporary file of the output (removed whatever happens; a killed
    // bake's are found by the next one's clean-up), then all six into the image set.
    TemporaryFiles temporaries;
    std::vector<std::pair<std::string, std::string>> faces;
    for (int face = 0; face < CUBE_FACES; ++face) {
        BakeSettings s = settings;
        s.metadata.emplace_back("cube_face", cubeFaceName(face));
        BakeProgressCallback faceProgress;
        if (progress) {
            faceProgress = [&, face](const BakeProgress& p) {
                BakeProgress all = p;
                all.bucketsDone = face * p.bucketsTotal + p.bucketsDone;
                all.bucketsTotal = CUBE_FACES * p.bucketsTotal;
                all.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
                all.fraction = (face + p.fraction) / CUBE_FACES;
                progress(all);
            };
        }
        std::string path;
        if (!settings.traceOnly) {
            path = temporaries.add(outputPath);
            faces.emplace_back(cubeFaceName(face), path);
        }
        const BakeSummary f = bakeImage(faceScene(scene, face, settings.width), s, path, faceProgress);
        total.width = f.width;
        total.height = f.height;
        total.channels = std::max(total.channels, f.channels);
        total.pixels += f.pixels;
        total.rays += f.rays;
        total.refinedPixels += f.refinedPixels;
        total.surface += f.surface;
        total.volume.rays += f.volume.rays;
        total.volume.samples += f.volume.samples;
        total.volume.earlyExits += f.volume.earlyExits;
        total.sampleNodes += f.sampleNodes;
        total.nodesBeforeCompression += f.nodesBeforeCompression;
        total.nodesAfterCompression += f.nodesAfterCompression;
        total.maxCompressionError = std::max(total.maxCompressionError, f.maxCompressionError);
    }
    if (!settings.traceOnly) {
        if (settings.cancel && settings.cancel->load()) {
            DSM_THROW(InterruptedError, "interrupted");
        }
        writeDtexImageSet(outputPath, faces);
        std::error_code ec;
        total.fileBytes = std::filesystem::file_size(outputPath, ec);
    }
    total.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return total;
}

BakeEstimate estimateCube(const BakeScene& scene, const BakeSettings& requested)
{
    const BakeSettings settings = cubeSettings(scene, requested);
    BakeEstimate total;
    for (int face = 0; face < CUBE_FACES; ++face) {
        const BakeEstimate e = estimateImage(faceScene(scene, face, settings.width), settings);
        total.pixels += e.pixels;
        total.rays += e.rays;
        total.channels = std::max(total.channels, e.channels);
        total.sampleNodes += e.sampleNodes;
        total.storedNodes += e.storedNodes;
        total.fileBytes += e.fileBytes;
        total.memoryBytes = std::max(total.memoryBytes, e.memoryBytes); // one face at a time
    }
    total.fileBytes += DTEX_IMAGE_SET_HEADER_SIZE + CUBE_FACES * (DTEX_IMAGE_ENTRY_SIZE + 8);
    return total;
}

} // namespace detail
} // namespace dsm
