// The parallel bake of one image, and bake() itself (the point light's six faces are in
// CubeBake.cpp).

#include "bake/detail/Baker.h"

#include "core/Error.h"
#include "core/Threads.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <exception>
#include <filesystem>
#include <mutex>
#include <optional>
#include <sstream>

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

namespace dsm {

std::string BakeSummary::toString() const
{
    std::ostringstream os;
    os << width << " x " << height << " pixels, " << channels << (channels == 1 ? " channel" : " channels") << "\n"
       << "rays " << rays << ", surface hits " << surface.hits << " (" << surface.duplicates
       << " duplicates removed, " << surface.cappedRays << " rays at the hit cap)";
    if (refinedPixels > 0) {
        os << ", " << refinedPixels << " of " << pixels << " pixels refined";
    }
    if (volume.samples > 0 || volume.rays > 0) {
        os << ", volume samples " << volume.samples << " on " << volume.rays << " rays";
    }
    os << "\nnodes " << nodesBeforeCompression << " before compression, " << nodesAfterCompression << " after ("
       << (nodesBeforeCompression ? 100.0 * double(nodesAfterCompression) / double(nodesBeforeCompression) : 100.0)
       << "%), largest compression error " << maxCompressionError << "\n"
       << "file " << fileBytes << " bytes, " << seconds << " s";
    return os.str();
}

// ThreadSanitizer cannot see how TBB (a library built without it) hands work to its threads,
// and reports the set-up the workers read as races: a TSan build fans the bake out on plain
// threads instead (the same work on each).
#if defined(__SANITIZE_THREAD__)
#define DSM_THREAD_SANITIZER 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define DSM_THREAD_SANITIZER 1
#endif
#endif

namespace detail {

BakeSummary bakeImage(const BakeScene& scene, const BakeSettings& requested, const std::string& outputPath,
                      const BakeProgressCallback& progress)
{
    const auto start = std::chrono::steady_clock::now();
    const BakeSettings settings = resolvedSettings(scene, requested);
    const Baker baker(scene, settings);
    checkBakeFits(settings, baker);

    const DtexWriterSettings ws = mapWriterSettings(settings, baker);
    std::optional<DtexWriter> writer;
    if (!settings.traceOnly) {
        writer.emplace(outputPath, ws);
    }

    const std::vector<Bucket> buckets = makeBuckets(settings, baker.bucketSize(settings.tileSize, !settings.tiles.empty()));
    const int threadCount = threadsFor(settings.threads);

    BakeSummary summary;
    summary.width = settings.width;
    summary.height = settings.height;
    summary.channels = baker.channels();
    std::atomic<std::size_t> nextBucket{0};
    std::atomic<bool> failed{false};
    std::mutex mutex; // guards summary, firstError, done and the progress callback
    std::exception_ptr firstError;
    std::size_t done = 0;
    // Progress weighs each bucket by its expected cost, probed before the bake.
    std::vector<double> bucketCost;
    double costTotal = 0.0, costDone = 0.0;
    if (progress) {
        bucketCost = probeBuckets(scene, settings, baker, buckets, nullptr);
        for (const double c : bucketCost) {
            costTotal += c;
        }
    }

    auto work = [&]() {
        try {
            Worker w(scene, settings);
            // Buckets are taken in row-major order, so tiles complete nearly in file order
            // and the writer buffers few of them.
            while (!failed) {
                if (settings.cancel && settings.cancel->load()) {
                    DSM_THROW(InterruptedError, "interrupted");
                }
                const std::size_t b = nextBucket++;
                if (b >= buckets.size()) {
                    break;
                }
                baker.bakeBucket(buckets[b], w, writer ? &*writer : nullptr);
                std::lock_guard<std::mutex> lock(mutex);
                ++done;
                if (progress) {
                    costDone += bucketCost[b];
                    progress({done, buckets.size(),
                              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
                              done == buckets.size() ? 1.0 : std::min(1.0, costDone / costTotal)});
                }
            }
            std::lock_guard<std::mutex> lock(mutex);
            summary.rays += w.raysTraced;
            summary.refinedPixels += w.refined;
            summary.pixels += w.pixels;
            summary.sampleNodes += w.sampleNodes;
            summary.nodesBeforeCompression += w.nodesBefore;
            summary.nodesAfterCompression += w.nodesAfter;
            summary.maxCompressionError = std::max(summary.maxCompressionError, w.maxError);
            if (w.tracer) {
                summary.surface += w.tracer->stats();
            }
            if (w.marcher) {
                summary.volume.rays += w.marcher->stats().rays;
                summary.volume.samples += w.marcher->stats().samples;
                summary.volume.earlyExits += w.marcher->stats().earlyExits;
            }
        } catch (...) {
            failed = true;
            std::lock_guard<std::mutex> lock(mutex);
            if (!firstError) {
                firstError = std::current_exception();
            }
        }
    };
#ifdef DSM_THREAD_SANITIZER
    runOnThreads(threadCount, work);
#else
    // TBB's workers (shared with Embree and OpenVDB, so nothing is oversubscribed), each
    // pulling the next bucket: row-major completion, where TBB's own range splitting would
    // hand the threads distant halves of the image and make the writer buffer them.
    tbb::task_arena arena(threadCount);
    arena.execute([&] { tbb::parallel_for(0, threadCount, [&](int) { work(); }, tbb::simple_partitioner()); });
#endif
    if (firstError) {
        std::rethrow_exception(firstError); // the writer's destructor removes its temporary file
    }
    if (writer) {
        writer->finish();
        std::error_code ec;
        summary.fileBytes = std::filesystem::file_size(outputPath, ec);
        summary.removedStaleFiles = writer->removedStaleFiles();
    }
    summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return summary;
}

} // namespace detail

BakeSummary bake(const BakeScene& scene, const BakeSettings& settings, const std::string& outputPath,
                 const BakeProgressCallback& progress)
{
    if (scene.light.type == LightType::Point) {
        return detail::bakeCube(scene, settings, outputPath, progress);
    }
    return detail::bakeImage(scene, settings, outputPath, progress);
}

} // namespace dsm
