// What the bake writes into the map's header: its size and encoding, the light's matrices,
// and the metadata records readers and `dsm stitch` use.

#include "bake/detail/Baker.h"

#include "io/DtexWriter.h"

#include <sstream>

namespace dsm {
namespace detail {

namespace {

// The "bake" record: the settings the map was baked with, for people.
std::string describeSettings(const BakeSettings& s)
{
    std::ostringstream os;
    os << "samples " << s.samples << "x" << s.samples;
    if (s.minSamples > 0 && s.minSamples < s.samples) {
        os << " (adaptive from " << s.minSamples << "x" << s.minSamples << ")";
    }
    os << ", filter " << toString(s.filter.type()) << " " << s.filter.width() << ", epsilon " << s.epsilon;
    if (s.volumeSteps.empty()) {
        os << ", volume step " << s.volumeStep;
    } else {
        os << ", volume steps";
        if (s.autoVolumeStep) {
            os << " auto (error " << autoVolumeStepBudget(s) << ")";
        }
        for (const double h : s.volumeSteps) {
            os << " " << h;
        }
    }
    os << ", cutoff " << s.cutoff << ", seed " << s.seed;
    return os.str();
}

} // namespace

DtexWriterSettings mapWriterSettings(const BakeSettings& settings, const Baker& baker)
{
    DtexWriterSettings ws;
    ws.width = settings.width;
    ws.height = settings.height;
    ws.tileWidth = ws.tileHeight = settings.tileSize;
    ws.channels = baker.channels();
    ws.valueEncoding = settings.valueEncoding;
    ws.compression = settings.compression;
    ws.compressionLevel = settings.compressionLevel;
    ws.worldToLight = baker.light().worldToLight();
    ws.lightToRaster = baker.light().lightToRaster();
    ws.epsilon = settings.epsilon;
    ws.interpretation = settings.interpretation;
    ws.metadata = settings.metadata;
    ws.metadata.emplace_back("bake", describeSettings(settings));
    // What readers need to look the map up well (DeepShadowMap reads both): the bake's filter,
    // whose footprint a surface's own step is spread over (the self-shadowing bias grows with
    // it), and the lookup filter recommended (bilinear).
    ws.metadata.emplace_back("filter", settings.filter.name());
    if (settings.shutterClose > settings.shutterOpen) {
        std::ostringstream shutter;
        shutter.precision(17);
        shutter << settings.shutterOpen << " " << settings.shutterClose;
        ws.metadata.emplace_back("shutter", shutter.str());
    }
    ws.metadata.emplace_back("lookup_filter", PixelFilter(FilterType::Triangle, 2.0).name());
    ws.metadata.emplace_back("light", baker.light().toString());
    if (!settings.region.empty()) {
        // What `dsm stitch` needs beyond the header: which pixels this part holds, and how
        // the whole map's tiles are compressed (the stitch encodes shared tiles again).
        const BakeSettings::Region& r = settings.region;
        std::ostringstream region;
        region << r.x0 << " " << r.y0 << " " << r.x1 << " " << r.y1;
        ws.metadata.emplace_back("region", region.str());
        // The level it used, not "the default": a stitch by another version encodes alike.
        const int level = compressionLevelUsed(settings.compression, settings.compressionLevel);
        ws.metadata.emplace_back("region_compression", std::string(toString(settings.compression)) +
                                                           (level != 0 ? " " + std::to_string(level) : ""));
        ws.region = settings.region;
    }
    if (baker.light().depthOrigin() != 0.0) {
        std::ostringstream origin;
        origin.precision(17);
        origin << baker.light().depthOrigin();
        ws.metadata.emplace_back("depth_origin", origin.str());
    }
    return ws;
}

} // namespace detail
} // namespace dsm
