#include "io/MapMerge.h"

#include "core/Compressor.h"
#include "core/Error.h"
#include "core/LightProjection.h"
#include "core/ProductMerge.h"
#include "core/Threads.h"
#include "io/DeepShadowMap.h"
#include "io/DtexImageSet.h"
#include "io/DtexWriter.h"
#include "io/Half.h"
#include "io/MipMap.h"
#include "io/TemporaryFile.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <sstream>

namespace dsm {

namespace {

std::string fileName(const std::string& path) { return std::filesystem::path(path).filename().string(); }

// The first element where two matrices differ by more than 1e-9 of their largest element, or
// -1: maps merged pixel by pixel must see the world through the same pixels and depths.
int differingElement(const Matrix4& a, const Matrix4& b)
{
    double scale = 1.0;
    for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) {
            scale = std::max({scale, std::abs(a.m[r][c]), std::abs(b.m[r][c])});
        }
    }
    for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) {
            if (!(std::abs(a.m[r][c] - b.m[r][c]) <= 1e-9 * scale)) {
                return 4 * r + c;
            }
        }
    }
    return -1;
}

std::string describeRow(const Matrix4& m, int row)
{
    std::ostringstream os;
    os.precision(9);
    os << "(" << m.m[row][0] << ", " << m.m[row][1] << ", " << m.m[row][2] << ", " << m.m[row][3] << ")";
    return os.str();
}

// Readers tolerate values that rise with depth (rounding noise, FORMAT.md), but the product
// of rising functions is no visibility and the compressor keeps its output from rising: noise
// up to MAX_RISE is levelled (returning by how much), more is a corrupt map.
constexpr double MAX_RISE = 1e-4;

double levelRises(VisibilityFunction& f, const std::string& name, int i, int j)
{
    double levelled = 0.0;
    float lowest[MAX_CHANNELS] = {1.0f, 1.0f, 1.0f};
    for (std::size_t k = 0; k < f.size(); ++k) {
        float v[MAX_CHANNELS];
        bool changed = false;
        for (int c = 0; c < f.channels(); ++c) {
            v[c] = f.value(k, c);
            if (k > 0 && v[c] > lowest[c]) {
                if (double(v[c]) - lowest[c] > MAX_RISE) {
                    DSM_THROW(FormatError, name << ": pixel (" << i << ", " << j << ") rises from " << lowest[c]
                                                << " to " << v[c] << " at depth " << f.depth(k)
                                                << "; visibility never increases with depth, so the map is "
                                                   "corrupt: re-bake it");
                }
                levelled = std::max(levelled, double(v[c]) - lowest[c]);
                v[c] = lowest[c];
                changed = true;
            }
            lowest[c] = v[c];
        }
        if (changed) {
            f.setValues(k, v);
        }
    }
    return levelled;
}

} // namespace

void checkMergeable(const std::vector<const DeepShadowMap*>& maps, const std::vector<std::string>& names)
{
    if (maps.size() < 2 || names.size() != maps.size()) {
        DSM_THROW(ValueError, "merging needs at least two maps; got " << maps.size());
    }
    const DeepShadowMap& first = *maps[0];
    const std::string& firstName = names[0];
    for (std::size_t k = 1; k < maps.size(); ++k) {
        const DeepShadowMap& map = *maps[k];
        const std::string prefix = "cannot merge " + names[k] + " with " + firstName + ": ";
        if (map.width() != first.width() || map.height() != first.height()) {
            DSM_THROW(ValueError, prefix << "it is " << map.width() << " x " << map.height() << " pixels, "
                                         << firstName << " " << first.width() << " x " << first.height()
                                         << "; merged maps must be baked at one resolution");
        }
        if (map.interpretation() != first.interpretation()) {
            DSM_THROW(ValueError, prefix << "it is read as " << toString(map.interpretation()) << ", " << firstName
                                         << " as " << toString(first.interpretation())
                                         << "; bake both with the same interpretation");
        }
        struct Named
        {
            const char* name;
            const Matrix4& a;
            const Matrix4& b;
        };
        for (const Named& m : {Named{"world-to-light", map.worldToLight(), first.worldToLight()},
                               Named{"light-to-raster", map.lightToRaster(), first.lightToRaster()}}) {
            const int e = differingElement(m.a, m.b);
            if (e >= 0) {
                DSM_THROW(ValueError,
                          prefix << "another light: its " << m.name << " matrix row " << e / 4 << " is "
                                 << describeRow(m.a, e / 4) << ", " << firstName << "'s "
                                 << describeRow(m.b, e / 4)
                                 << "; merged maps must be baked for one light (a light fitted automatically "
                                    "fits each scene's own objects: give its size, near and far, or fov, "
                                    "explicitly)");
            }
        }
    }
}

namespace {

// Whether two files hold the same bytes (one file by two paths, or a copy).
bool sameBytes(const std::string& a, const std::string& b)
{
    std::error_code ea, eb;
    if (std::filesystem::equivalent(a, b, ea) && !ea) {
        return true;
    }
    const auto sa = std::filesystem::file_size(a, ea), sb = std::filesystem::file_size(b, eb);
    if (ea || eb || sa != sb) {
        return false;
    }
    std::ifstream fa(a, std::ios::binary), fb(b, std::ios::binary);
    std::vector<char> ba(1 << 20), bb(1 << 20);
    while (fa && fb) {
        fa.read(ba.data(), std::streamsize(ba.size()));
        fb.read(bb.data(), std::streamsize(bb.size()));
        if (fa.gcount() != fb.gcount() || !std::equal(ba.begin(), ba.begin() + fa.gcount(), bb.begin())) {
            return false;
        }
    }
    return fa.eof() && fb.eof();
}

// A mip-mapped map's images: "level 0", "level 1", ...
bool isMipMapped(const std::vector<DtexImageEntry>& images)
{
    bool levels = images.size() > 1;
    for (std::size_t k = 0; k < images.size() && levels; ++k) {
        levels = images[k].name == mipLevelName(static_cast<int>(k));
    }
    return levels;
}

// The merge of image @a images[k] (DeepShadowMapOptions::image) of every input k.
MapMergeSummary mergeImage(const std::vector<std::string>& inputs, const std::vector<std::string>& images,
                           const std::string& output, const MapMergeOptions& options)
{
    const auto start = std::chrono::steady_clock::now();
    std::vector<std::unique_ptr<DeepShadowMap>> owned;
    std::vector<const DeepShadowMap*> maps;
    std::vector<std::string> names;
    for (std::size_t k = 0; k < inputs.size(); ++k) {
        const std::string& path = inputs[k];
        DeepShadowMapOptions open;
        open.image = images[k];
        owned.push_back(std::make_unique<DeepShadowMap>(path, open));
        maps.push_back(owned.back().get());
        names.push_back(fileName(path));
    }
    checkMergeable(maps, names);
    const DeepShadowMap& first = *maps[0];

    MapMergeSummary summary;
    summary.width = first.width();
    summary.height = first.height();
    summary.interpretation = first.interpretation();
    summary.valueEncoding = ValueEncoding::Float16;
    float largestEpsilon = 0.0f;
    double inputEpsilons = 0.0;
    for (const DeepShadowMap* m : maps) {
        summary.channels = std::max(summary.channels, m->channels());
        if (m->header().valueEncoding != ValueEncoding::Float16) {
            summary.valueEncoding = ValueEncoding::Float32;
        }
        largestEpsilon = std::max(largestEpsilon, m->epsilon());
        inputEpsilons += m->epsilon();
    }
    if (options.epsilon >= 0.0f && !std::isfinite(options.epsilon)) {
        DSM_THROW(ValueError, "merge tolerance is " << options.epsilon << ", expected a finite value >= 0");
    }
    const float epsilon = options.epsilon >= 0.0f ? options.epsilon : largestEpsilon;
    summary.epsilon = epsilon;
    summary.errorBound = double(epsilon) + inputEpsilons;

    // The error budget: an eighth of epsilon for the products' chords, the rest compression.
    const double chordBudget = epsilon > 0.0f ? epsilon / 8.0 : 1e-5;
    const double chordPerProduct = chordBudget / double(maps.size() - 1);
    CompressionOptions compression;
    compression.epsilon = epsilon > 0.0f ? static_cast<float>(epsilon - chordBudget) : 0.0f;
    compression.interpretation = summary.interpretation;
    if (summary.valueEncoding == ValueEncoding::Float16) {
        compression.quantize = quantizeToHalf;
        compression.quantizationError = HALF_ROUNDING_IN_UNIT_INTERVAL;
        if (compression.epsilon < compression.quantizationError) {
            DSM_THROW(ValueError, "every input stores float16 values, which round by up to "
                                      << HALF_ROUNDING_IN_UNIT_INTERVAL << ": a merge tolerance of " << epsilon
                                      << " cannot hold; use at least "
                                      << HALF_ROUNDING_IN_UNIT_INTERVAL * 8.0 / 7.0);
        }
    }

    // The first input's reader metadata; what was merged, and the bound.
    DtexWriterSettings ws;
    ws.width = summary.width;
    ws.height = summary.height;
    ws.tileWidth = static_cast<int>(first.header().tileWidth);
    ws.tileHeight = static_cast<int>(first.header().tileHeight);
    ws.channels = summary.channels;
    ws.valueEncoding = summary.valueEncoding;
    ws.compression = options.compression;
    ws.compressionLevel = options.compressionLevel;
    ws.worldToLight = first.worldToLight();
    ws.lightToRaster = first.lightToRaster();
    ws.epsilon = static_cast<float>(summary.errorBound);
    ws.interpretation = summary.interpretation;
    ws.durable = options.durable;
    for (const char* key : {"filter", "lookup_filter", "light", "depth_origin", "cube_face"}) {
        const std::string value = first.header().metadataValue(key);
        if (!value.empty()) {
            ws.metadata.emplace_back(key, value);
        }
    }
    std::ostringstream merge;
    for (std::size_t k = 0; k < maps.size(); ++k) {
        merge << (k ? " x " : "") << names[k];
    }
    merge << "; compressed within " << epsilon << ", within " << summary.errorBound
          << " of the product of their exact visibilities";
    ws.metadata.emplace_back("merge", merge.str());
    for (std::size_t k = 0; k < maps.size(); ++k) {
        std::ostringstream in;
        in << names[k] << ": epsilon " << maps[k]->epsilon();
        const std::string bake = maps[k]->header().metadataValue("bake");
        if (!bake.empty()) {
            in << "; " << bake;
        }
        ws.metadata.emplace_back("merge_input_" + std::to_string(k + 1), in.str());
        const std::string filter = maps[k]->header().metadataValue("filter");
        const std::string firstFilter = first.header().metadataValue("filter");
        if (k > 0 && filter != firstFilter) {
            summary.warnings.push_back(names[k] + " was baked with the filter '" + filter + "', " + names[0] +
                                       " with '" + firstFilter + "': the merged map's shadow edges mix both");
        }
    }

    DtexWriter writer(output, ws);
    const int tilesX = (summary.width + ws.tileWidth - 1) / ws.tileWidth;
    const int tilesY = (summary.height + ws.tileHeight - 1) / ws.tileHeight;
    const int tileCount = tilesX * tilesY;
    const int threadCount = std::min(tileCount, threadsFor(options.threads));
    std::atomic<int> nextTile{0};
    std::atomic<bool> failed{false};
    std::mutex mutex; // guards the summary's counters and firstError
    std::exception_ptr firstError;

    auto work = [&]() {
        try {
            std::vector<VisibilityFunction> tile;
            VisibilityFunction product(1), next(1);
            std::uint64_t inputNodes = 0, productNodes = 0, nodes = 0;
            double maxError = 0.0;
            for (int t = nextTile++; t < tileCount && !failed; t = nextTile++) {
                if (options.cancel && options.cancel->load()) {
                    DSM_THROW(InterruptedError, "merge interrupted; " << output << " was not written");
                }
                const int x0 = (t % tilesX) * ws.tileWidth, y0 = (t / tilesX) * ws.tileHeight;
                const int x1 = std::min(summary.width, x0 + ws.tileWidth);
                const int y1 = std::min(summary.height, y0 + ws.tileHeight);
                tile.resize(static_cast<std::size_t>(x1 - x0) * static_cast<std::size_t>(y1 - y0), VisibilityFunction(1));
                std::size_t p = 0;
                for (int j = y0; j < y1; ++j) {
                    for (int i = x0; i < x1; ++i, ++p) {
                        product = maps[0]->pixelFunction(i, j);
                        inputNodes += product.size();
                        // Levelling noise changes the product by at most the sum of the rises.
                        double chord = levelRises(product, names[0], i, j);
                        for (std::size_t k = 1; k < maps.size(); ++k) {
                            VisibilityFunction other = maps[k]->pixelFunction(i, j);
                            inputNodes += other.size();
                            chord += levelRises(other, names[k], i, j);
                            chord += multiplyStored(product, other, summary.interpretation, chordPerProduct, next);
                            std::swap(product, next);
                        }
                        productNodes += product.size();
                        const double error = compress(product, compression, tile[p]);
                        maxError = std::max(maxError, error + chord);
                        nodes += tile[p].size();
                    }
                }
                writer.writeBucket(x0, y0, x1 - x0, y1 - y0, tile);
            }
            std::lock_guard<std::mutex> lock(mutex);
            summary.inputNodes += inputNodes;
            summary.productNodes += productNodes;
            summary.nodes += nodes;
            summary.maxError = std::max(summary.maxError, maxError);
        } catch (...) {
            failed = true;
            std::lock_guard<std::mutex> lock(mutex);
            if (!firstError) {
                firstError = std::current_exception();
            }
        }
    };
    runOnThreads(threadCount, work);
    if (firstError) {
        std::rethrow_exception(firstError); // the writer's destructor removes its temporary file
    }
    writer.finish();
    std::error_code ec;
    summary.fileBytes = std::filesystem::file_size(output, ec);
    summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return summary;
}

} // namespace

MapMergeSummary mergeMaps(const std::vector<std::string>& inputs, const std::string& output,
                          const MapMergeOptions& options)
{
    for (std::size_t a = 0; a < inputs.size() && options.refuseRepeatedInputs; ++a) {
        for (std::size_t b = a + 1; b < inputs.size(); ++b) {
            std::error_code ec;
            if (std::filesystem::equivalent(inputs[a], inputs[b], ec) && !ec) {
                const std::string names = inputs[a] == inputs[b] ? fileName(inputs[a])
                                                                  : fileName(inputs[a]) + " (as " + inputs[b] + ")";
                DSM_THROW(ValueError, "cannot merge: " << names << " is given twice (inputs " << a + 1 << " and "
                                                       << b + 1 << "): a map merged with itself squares its shadow");
            }
            if (sameBytes(inputs[a], inputs[b])) {
                DSM_THROW(ValueError, "cannot merge: " << fileName(inputs[b]) << " is a copy of "
                                                       << fileName(inputs[a])
                                                       << " (the same bytes): a map merged with itself squares its "
                                                          "shadow");
            }
        }
    }
    // Point lights' maps are merged face by face into a point light's map.
    std::vector<bool> cube;
    bool mipmapped = false;
    std::vector<std::string> images; // the image of each input merged
    std::vector<std::string> unusedImage; // inputs merged whole although options.image names one
    for (const std::string& path : inputs) {
        const std::vector<DtexImageEntry> entries = readDtexImages(path);
        cube.push_back(isCubeMap(entries));
        mipmapped = mipmapped || isMipMapped(entries);
        const bool set = entries.size() > 1 && !cube.back() && !isMipMapped(entries);
        if (set && options.image.empty()) {
            std::string list;
            for (const DtexImageEntry& e : entries) {
                list += (list.empty() ? "" : ", ") + e.name;
            }
            DSM_THROW(ValueError, "cannot merge " << fileName(path) << ": it is an image set of " << entries.size()
                                                  << " images (" << list << "): name the one to merge with --image");
        }
        images.push_back(set ? options.image : "");
        if (!set && !options.image.empty() && entries.size() > 1) {
            unusedImage.push_back(fileName(path) + (cube.back() ? " (a point light's map, merged face by face)"
                                                                : " (a mip-mapped map, merged whole)"));
        }
    }
    const auto warnUnused = [&](MapMergeSummary& s) {
        for (const std::string& what : unusedImage) {
            s.warnings.push_back("--image " + options.image + " is not used for " + what);
        }
    };
    const auto cubes = static_cast<std::size_t>(std::count(cube.begin(), cube.end(), true));
    if (cubes == 0 && !mipmapped) {
        MapMergeSummary s = mergeImage(inputs, images, output, options);
        warnUnused(s);
        return s;
    }
    if (cubes == 0) {
        // The merged map into a temporary, its levels built again beside it, and only then the
        // whole renamed into place: a failure or Ctrl-C leaves nothing at the output.
        const auto start = std::chrono::steady_clock::now();
        TemporaryFiles temporaries;
        const std::string base = temporaries.add(output), levelled = temporaries.add(output);
        MapMergeOptions baseOptions = options;
        baseOptions.durable = false;
        MapMergeSummary s = mergeImage(inputs, images, base, baseOptions);
        MipMapOptions mip;
        mip.threads = options.threads;
        mip.compression = options.compression;
        mip.compressionLevel = options.compressionLevel;
        mip.durable = options.durable;
        mip.cancel = options.cancel;
        mip.sourceName = fileName(output);
        const MipMapSummary levels = writeMipMap(base, levelled, mip);
        renameIntoPlace(levelled, output);
        s.mipLevels = static_cast<int>(levels.sizes.size()) - 1;
        s.fileBytes = levels.fileBytes;
        s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        warnUnused(s);
        return s;
    }
    if (cubes != inputs.size()) {
        const std::size_t plain = static_cast<std::size_t>(std::find(cube.begin(), cube.end(), false) - cube.begin());
        const std::size_t point = static_cast<std::size_t>(std::find(cube.begin(), cube.end(), true) - cube.begin());
        DSM_THROW(ValueError, fileName(inputs[plain]) << " is not a point light's map (six cube faces) and "
                                                      << fileName(inputs[point])
                                                      << " is: maps of different lights cannot be merged");
    }
    const auto start = std::chrono::steady_clock::now();
    TemporaryFiles temporaries; // the merged faces, until they are in the image set
    std::vector<std::pair<std::string, std::string>> faces;
    MapMergeSummary total;
    for (int f = 0; f < CUBE_FACES; ++f) {
        faces.emplace_back(cubeFaceName(f), temporaries.add(output));
        MapMergeOptions faceOptions = options;
        faceOptions.durable = false; // the image set is made durable
        MapMergeSummary s;
        try {
            s = mergeImage(inputs, std::vector<std::string>(inputs.size(), cubeFaceName(f)), faces.back().second,
                           faceOptions);
        } catch (const ValueError& e) {
            DSM_THROW(ValueError, "face " << cubeFaceName(f) << ": " << e.what());
        }
        if (f == 0) {
            total = s;
        } else {
            total.channels = std::max(total.channels, s.channels);
            total.errorBound = std::max(total.errorBound, s.errorBound);
            total.maxError = std::max(total.maxError, s.maxError);
            total.inputNodes += s.inputNodes;
            total.productNodes += s.productNodes;
            total.nodes += s.nodes;
        }
    }
    warnUnused(total);
    writeDtexImageSet(output, faces, options.durable);
    std::error_code ec;
    total.fileBytes = std::filesystem::file_size(output, ec);
    total.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return total;
}

} // namespace dsm
