#include "io/MipMap.h"

#include "core/Compressor.h"
#include "core/Error.h"
#include "core/ProductMerge.h"
#include "core/Threads.h"
#include "core/VisibilityMerge.h"
#include "io/DeepShadowMap.h"
#include "io/DtexImageSet.h"
#include "io/DtexWriter.h"
#include "io/Half.h"
#include "io/TemporaryFile.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <mutex>

namespace dsm {

std::string mipLevelName(int level) { return "level " + std::to_string(level); }

namespace {

// Removes the level files when the work ends, however it ends.
struct LevelFiles
{
    std::vector<std::string> paths;
    ~LevelFiles()
    {
        for (const std::string& p : paths) {
            std::remove(p.c_str());
        }
    }
};

} // namespace

MipMapSummary writeMipMap(const std::string& input, const std::string& output, const MipMapOptions& options)
{
    const auto start = std::chrono::steady_clock::now();
    if (readDtexImages(input).size() != 1) {
        DSM_THROW(ValueError, input << " is an image set; give one map (dsm pack and dsm mipmap take single maps)");
    }
    const DeepShadowMap map(input);
    const DtexHeader& h = map.header();
    const float epsilon = options.epsilon >= 0.0f ? options.epsilon : h.epsilon;
    if (!std::isfinite(epsilon)) {
        DSM_THROW(ValueError, "mip-map tolerance is " << epsilon << ", expected a finite value >= 0");
    }
    CompressionOptions compression;
    compression.epsilon = epsilon;
    compression.interpretation = map.interpretation();
    if (h.valueEncoding == ValueEncoding::Float16) {
        compression.quantize = quantizeToHalf;
        compression.quantizationError = HALF_ROUNDING_IN_UNIT_INTERVAL;
        if (epsilon < compression.quantizationError) {
            DSM_THROW(ValueError, input << " stores float16 values, which round by up to "
                                        << HALF_ROUNDING_IN_UNIT_INTERVAL << ": levels cannot be within " << epsilon
                                        << "; give --epsilon " << HALF_ROUNDING_IN_UNIT_INTERVAL << " or more");
        }
    }

    MipMapSummary summary;
    summary.sizes.emplace_back(map.width(), map.height());
    LevelFiles levels;
    std::vector<std::pair<std::string, std::string>> images{{mipLevelName(0), input}};
    std::mutex mutex;
    for (int level = 1; summary.sizes.back() != std::make_pair(1, 1); ++level) {
        const int block = 1 << level;
        const int width = (map.width() + block - 1) / block, height = (map.height() + block - 1) / block;
        summary.sizes.emplace_back(width, height);
        DtexWriterSettings ws;
        ws.width = width;
        ws.height = height;
        ws.tileWidth = std::min<int>(static_cast<int>(h.tileWidth), width);
        ws.tileHeight = std::min<int>(static_cast<int>(h.tileHeight), height);
        ws.channels = map.channels();
        ws.valueEncoding = h.valueEncoding;
        ws.compression = options.compression;
        ws.compressionLevel = options.compressionLevel;
        ws.worldToLight = map.worldToLight();
        ws.lightToRaster = map.lightToRaster();
        for (int c = 0; c < 4; ++c) { // raster x and y shrink by the block; depth stays
            ws.lightToRaster.m[0][c] /= block;
            ws.lightToRaster.m[1][c] /= block;
        }
        ws.epsilon = epsilon;
        ws.interpretation = map.interpretation();
        ws.durable = false; // the set is synced once, when it is written
        for (const char* key : {"filter", "lookup_filter", "light", "depth_origin"}) {
            const std::string value = h.metadataValue(key);
            if (!value.empty()) {
                ws.metadata.emplace_back(key, value);
            }
        }
        const std::string source =
            options.sourceName.empty() ? std::filesystem::path(input).filename().string() : options.sourceName;
        ws.metadata.emplace_back("mipmap_level", std::to_string(level) + " of " + source);
        levels.paths.push_back(temporaryPathFor(output) + ".level" + std::to_string(level));
        DtexWriter writer(levels.paths.back(), ws);

        const int tilesX = (width + ws.tileWidth - 1) / ws.tileWidth;
        const int tileCount = tilesX * ((height + ws.tileHeight - 1) / ws.tileHeight);
        std::atomic<int> nextTile{0};
        std::atomic<bool> failed{false};
        std::exception_ptr firstError;
        auto work = [&]() {
            try {
                std::vector<VisibilityFunction> tile, children;
                std::vector<const TransmittanceFunction*> pointers;
                std::vector<float> weights;
                VisibilityMerger merger;
                VisibilityFunction average(1);
                double maxError = 0.0;
                std::uint64_t nodes = 0;
                for (int t = nextTile++; t < tileCount && !failed; t = nextTile++) {
                    if (options.cancel && options.cancel->load()) {
                        DSM_THROW(InterruptedError, "mip-mapping interrupted; " << output << " was not written");
                    }
                    const int x0 = (t % tilesX) * ws.tileWidth, y0 = (t / tilesX) * ws.tileHeight;
                    const int x1 = std::min(width, x0 + ws.tileWidth), y1 = std::min(height, y0 + ws.tileHeight);
                    tile.resize(static_cast<std::size_t>(x1 - x0) * static_cast<std::size_t>(y1 - y0),
                                VisibilityFunction(1));
                    std::size_t p = 0;
                    for (int j = y0; j < y1; ++j) {
                        for (int i = x0; i < x1; ++i, ++p) {
                            children.clear();
                            for (int y = j * block; y < std::min(map.height(), (j + 1) * block); ++y) {
                                for (int x = i * block; x < std::min(map.width(), (i + 1) * block); ++x) {
                                    children.push_back(map.pixelFunction(x, y));
                                    if (map.interpretation() == Interpretation::Discrete) {
                                        // Held values as steps, which the merge reads exactly.
                                        VisibilityFunction held(1);
                                        multiplyStored(children.back(), VisibilityFunction(1),
                                                       Interpretation::Discrete, 1.0, held);
                                        children.back() = std::move(held);
                                    }
                                }
                            }
                            pointers.clear();
                            for (const VisibilityFunction& f : children) {
                                pointers.push_back(&f);
                            }
                            weights.assign(children.size(), 1.0f);
                            merger.merge(pointers, weights, average);
                            maxError = std::max(maxError, compress(average, compression, tile[p]));
                            nodes += tile[p].size();
                        }
                    }
                    writer.writeBucket(x0, y0, x1 - x0, y1 - y0, tile);
                }
                std::lock_guard<std::mutex> lock(mutex);
                summary.maxError = std::max(summary.maxError, maxError);
                summary.nodes += nodes;
            } catch (...) {
                failed = true;
                std::lock_guard<std::mutex> lock(mutex);
                if (!firstError) {
                    firstError = std::current_exception();
                }
            }
        };
        runOnThreads(std::min(tileCount, threadsFor(options.threads)), work);
        if (firstError) {
            std::rethrow_exception(firstError);
        }
        writer.finish();
        images.emplace_back(mipLevelName(level), levels.paths.back());
    }
    writeDtexImageSet(output, images, options.durable);
    std::error_code ec;
    summary.fileBytes = std::filesystem::file_size(output, ec);
    summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return summary;
}

MipMapSummary addMipLevels(const std::string& path, const MipMapOptions& options)
{
    const std::string temporary = temporaryPathFor(path);
    MipMapSummary levels;
    try {
        levels = writeMipMap(path, temporary, options);
    } catch (...) {
        std::remove(temporary.c_str());
        throw;
    }
    renameIntoPlace(temporary, path);
    return levels;
}

} // namespace dsm
