#include "io/MapStitch.h"

#include "core/Error.h"
#include "io/DeepTile.h"
#include "io/DtexWriter.h"
#include "io/MipMap.h"
#include "io/TileSource.h"

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <set>
#include <sstream>

namespace dsm {

namespace {

std::string fileName(const std::string& path) { return std::filesystem::path(path).filename().string(); }

// The records a region bake adds to the whole map's metadata.
bool isRegionRecord(const std::string& key) { return key == "region" || key.rfind("region_", 0) == 0; }

std::string describe(const PixelRect& r)
{
    std::ostringstream os;
    os << "[" << r.x0 << ", " << r.x1 << ") x [" << r.y0 << ", " << r.y1 << ")";
    return os.str();
}

std::string shortened(const std::string& value)
{
    return value.size() <= 160 ? "\"" + value + "\"" : "\"" + value.substr(0, 160) + "...\"";
}

struct Part
{
    std::string path, name;
    std::unique_ptr<TileSource> source;
    PixelRect region;
    DtexMetadata wholeMetadata; // without the region records
};

PixelRect parseRegion(const Part& part, const std::string& text)
{
    std::istringstream in(text);
    PixelRect r;
    std::string rest;
    if (!(in >> r.x0 >> r.y0 >> r.x1 >> r.y1) || (in >> rest) || r.empty() || r.x0 < 0 || r.y0 < 0 ||
        r.x1 > part.source->width() || r.y1 > part.source->height()) {
        DSM_THROW(FormatError, part.name << ": its region record \"" << text << "\" is not four pixel bounds x0 y0 x1 y1 "
                                         << "of a non-empty rectangle inside its " << part.source->width() << " x "
                                         << part.source->height() << " map");
    }
    return r;
}

// The first difference between two parts' headers, as "their X differ (a: .., b: ..)", or "".
std::string headerDifference(const Part& a, const Part& b)
{
    const DtexHeader& x = a.source->header();
    const DtexHeader& y = b.source->header();
    std::ostringstream os;
    auto differ = [&](const char* what, auto u, auto v) {
        os << "their " << what << " differ (" << a.name << ": " << u << ", " << b.name << ": " << v << ")";
    };
    if (x.width != y.width || x.height != y.height) {
        differ("sizes", std::to_string(x.width) + " x " + std::to_string(x.height),
               std::to_string(y.width) + " x " + std::to_string(y.height));
    } else if (x.tileWidth != y.tileWidth || x.tileHeight != y.tileHeight) {
        differ("tile sizes", x.tileWidth, y.tileWidth);
    } else if (x.channels != y.channels) {
        differ("channels", int(x.channels), int(y.channels));
    } else if (x.valueEncoding != y.valueEncoding) {
        differ("value encodings", toString(x.valueEncoding), toString(y.valueEncoding));
    } else if (x.interpretation != y.interpretation) {
        differ("interpretations", toString(x.interpretation), toString(y.interpretation));
    } else if (std::memcmp(&x.epsilon, &y.epsilon, sizeof x.epsilon) != 0) {
        differ("epsilons", x.epsilon, y.epsilon);
    } else if (std::memcmp(x.worldToLight.m.data(), y.worldToLight.m.data(), sizeof x.worldToLight.m) != 0 ||
               std::memcmp(x.lightToRaster.m.data(), y.lightToRaster.m.data(), sizeof x.lightToRaster.m) != 0) {
        os << "their lights differ (world-to-light and light-to-raster matrices)";
    } else {
        const DtexMetadata& m = a.wholeMetadata;
        const DtexMetadata& n = b.wholeMetadata;
        for (std::size_t i = 0; i < std::max(m.size(), n.size()); ++i) {
            if (i >= m.size() || i >= n.size() || m[i] != n[i]) {
                const std::string key = i < m.size() ? m[i].first : n[i].first;
                const std::string u = i < m.size() && m[i].first == key ? shortened(m[i].second) : "none";
                const std::string v = i < n.size() && n[i].first == key ? shortened(n[i].second) : "none";
                os << "their \"" << key << "\" records differ (" << a.name << ": " << u << ", " << b.name << ": " << v
                   << ")";
                break;
            }
        }
    }
    return os.str();
}

// Pixels of the map no part holds: a rectangle of them, from the grid the regions' edges cut.
bool findUncovered(const std::vector<Part>& parts, int width, int height, PixelRect& missing)
{
    std::set<int> xs{0, width}, ys{0, height};
    for (const Part& p : parts) {
        xs.insert({p.region.x0, p.region.x1});
        ys.insert({p.region.y0, p.region.y1});
    }
    for (auto y = ys.begin(); std::next(y) != ys.end(); ++y) {
        for (auto x = xs.begin(); std::next(x) != xs.end(); ++x) {
            const PixelRect cell{*x, *y, *std::next(x), *std::next(y)};
            bool covered = false;
            for (const Part& p : parts) {
                covered = covered || p.region.contains(cell.x0, cell.y0);
            }
            if (!covered) {
                missing = cell;
                return true;
            }
        }
    }
    return false;
}

std::vector<Part> openParts(const std::vector<std::string>& paths)
{
    if (paths.empty()) {
        DSM_THROW(ValueError, "stitching needs the parts of a map (dsm bake --region); none given");
    }
    std::vector<Part> parts;
    std::set<std::filesystem::path> seen;
    for (const std::string& path : paths) {
        std::error_code ec;
        const std::filesystem::path canonical = std::filesystem::weakly_canonical(path, ec);
        if (!ec && !seen.insert(canonical).second) {
            DSM_THROW(ValueError, "cannot stitch: " << fileName(path) << " is given twice");
        }
        Part part;
        part.path = path;
        part.name = fileName(path);
        part.source = std::make_unique<TileSource>(path);
        const DtexHeader& h = part.source->header();
        bool found = false;
        for (const auto& [key, value] : h.metadata) {
            if (key == "region") {
                part.region = parseRegion(part, value);
                found = true;
            }
            if (!isRegionRecord(key)) {
                part.wholeMetadata.emplace_back(key, value);
            }
        }
        if (!found) {
            DSM_THROW(ValueError, part.name << " is not a region bake (it has no \"region\" record): stitch the parts "
                                               "that dsm bake --region writes");
        }
        if (h.metadataValue("region_compression").empty()) {
            DSM_THROW(FormatError, part.name << " has a region but no \"region_compression\" record");
        }
        parts.push_back(std::move(part));
    }
    const Part& first = parts[0];
    for (std::size_t k = 1; k < parts.size(); ++k) {
        const std::string difference = headerDifference(first, parts[k]);
        if (!difference.empty() || first.source->header().metadataValue("region_compression") !=
                                       parts[k].source->header().metadataValue("region_compression")) {
            DSM_THROW(ValueError, "cannot stitch " << parts[k].name << " with " << first.name
                                                   << ": they are parts of different bakes: "
                                                   << (difference.empty() ? "their tile compressions differ" : difference)
                                                   << "; bake every part from the same scene and settings");
        }
    }
    for (std::size_t a = 0; a < parts.size(); ++a) {
        for (std::size_t b = a + 1; b < parts.size(); ++b) {
            const PixelRect both = parts[a].region.intersect(parts[b].region);
            if (!both.empty()) {
                DSM_THROW(ValueError, "cannot stitch: " << parts[a].name << " (region " << describe(parts[a].region)
                                                        << ") and " << parts[b].name << " (region "
                                                        << describe(parts[b].region) << ") overlap in pixels "
                                                        << describe(both));
            }
        }
    }
    PixelRect missing;
    if (findUncovered(parts, first.source->width(), first.source->height(), missing)) {
        long long held = 0;
        for (const Part& p : parts) {
            held += p.region.area();
        }
        const long long all = static_cast<long long>(first.source->width()) * first.source->height();
        DSM_THROW(ValueError, "cannot stitch: no part holds pixels " << describe(missing) << " of the "
                                                                   << first.source->width() << " x "
                                                                   << first.source->height() << " map ("
                                                                   << all - held << " of its " << all
                                                                   << " pixels are missing); bake that region too");
    }
    return parts;
}

// "zstd" or "zstd 7": the compression and its level (0: the default).
TileCompression compressionNamed(const Part& part, const std::string& text, int& level)
{
    std::istringstream in(text);
    std::string name, rest;
    level = 0;
    in >> name;
    if (!in.eof() && !(in >> level && level >= 1 && level <= 19 && !(in >> rest))) {
        DSM_THROW(FormatError, part.name << ": region_compression \"" << text << "\" is not a compression and a level");
    }
    for (const TileCompression c : {TileCompression::None, TileCompression::Zlib, TileCompression::Zstd}) {
        if (name == toString(c)) {
            return c;
        }
    }
    DSM_THROW(FormatError, part.name << ": unknown region_compression \"" << text << "\"");
}

} // namespace

MapStitchSummary stitchMaps(const std::vector<std::string>& paths, const std::string& output,
                            const MapStitchOptions& options)
{
    const auto start = std::chrono::steady_clock::now();
    const std::vector<Part> parts = openParts(paths);
    const Part& first = parts[0];
    const DtexHeader& h = first.source->header();
    const bool mipmap = h.metadataValue("region_mipmap") == "yes";

    DtexWriterSettings ws;
    ws.width = static_cast<int>(h.width);
    ws.height = static_cast<int>(h.height);
    ws.tileWidth = static_cast<int>(h.tileWidth);
    ws.tileHeight = static_cast<int>(h.tileHeight);
    ws.channels = h.channels;
    ws.valueEncoding = h.valueEncoding;
    ws.compression = compressionNamed(first, h.metadataValue("region_compression"), ws.compressionLevel);
    ws.worldToLight = h.worldToLight;
    ws.lightToRaster = h.lightToRaster;
    ws.epsilon = h.epsilon;
    ws.interpretation = h.interpretation;
    ws.metadata = first.wholeMetadata;
    ws.durable = options.durable;
    DtexWriter writer(output, ws);

    MapStitchSummary summary;
    summary.width = ws.width;
    summary.height = ws.height;
    summary.channels = ws.channels;
    summary.parts = parts.size();
    const TileSource& grid = *first.source;
    std::vector<const Part*> owners;
    std::vector<std::shared_ptr<const DeepTile>> tiles;
    for (int index = 0; index < grid.tileCount(); ++index) {
        if (options.cancel && options.cancel->load()) {
            DSM_THROW(InterruptedError, "interrupted");
        }
        const int x0 = index % grid.tilesX() * grid.tileWidth(), y0 = index / grid.tilesX() * grid.tileHeight();
        const PixelRect tile{x0, y0, std::min(grid.width(), x0 + grid.tileWidth()),
                             std::min(grid.height(), y0 + grid.tileHeight())};
        owners.clear();
        for (const Part& p : parts) {
            if (!p.region.intersect(tile).empty()) {
                owners.push_back(&p);
            }
        }
        if (owners.size() == 1) { // held whole by one part: checked, then copied as that part stored it
            std::vector<std::uint8_t> stored;
            summary.nodes += owners[0]->source->loadTile(index, stored)->nodeCount();
            writer.writeStoredTile(index, owners[0]->source->entry(index), std::move(stored));
            ++summary.tilesCopied;
            continue;
        }
        tiles.clear();
        for (const Part* p : owners) {
            tiles.push_back(p->source->loadTile(index)); // checks every byte it holds
        }
        for (std::size_t k = 0; k < owners.size(); ++k) {
            const PixelRect mine = owners[k]->region.intersect(tile);
            for (int y = mine.y0; y < mine.y1; ++y) {
                for (int x = mine.x0; x < mine.x1; ++x) {
                    VisibilityFunction f = tiles[k]->function(x - x0, y - y0);
                    summary.nodes += f.size();
                    writer.writePixel(x, y, std::move(f));
                }
            }
        }
        ++summary.tilesEncoded;
    }
    writer.finish();
    if (mipmap) {
        // As dsm bake does: the levels go into a new file that replaces the base whole.
        MipMapOptions mip;
        mip.threads = options.threads;
        mip.compression = ws.compression;
        mip.compressionLevel = ws.compressionLevel;
        mip.durable = options.durable;
        mip.cancel = options.cancel;
        addMipLevels(output, mip);
        summary.mipmapped = true;
    }
    std::error_code ec;
    summary.fileBytes = std::filesystem::file_size(output, ec);
    if (options.removeParts) { // only once the whole map is in place, and never the map itself
        const std::filesystem::path map = std::filesystem::weakly_canonical(output, ec);
        for (const std::string& part : paths) {
            std::error_code partError;
            if (std::filesystem::weakly_canonical(part, partError) == map) {
                continue;
            }
            if (std::remove(part.c_str()) != 0) {
                summary.warnings.push_back("cannot remove " + part + ": " + std::strerror(errno));
            }
        }
    }
    summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return summary;
}

} // namespace dsm
