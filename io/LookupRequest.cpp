#include "io/LookupRequest.h"

#include "core/Error.h"

#include <cmath>

namespace dsm {

LookupOptions lookupOptionsFor(const DeepShadowMap* map, const LookupRequest& r, const char* flagPrefix)
{
    LookupOptions options;
    const PixelFilter recommended = map ? map->recommendedLookupFilter() : PixelFilter(FilterType::Triangle, 2.0);
    if (r.filter.empty()) {
        options.filter = r.width > 0 ? PixelFilter(recommended.type(), r.width) : recommended;
    } else {
        options.filter = PixelFilter::parse(r.filter, r.width > 0 ? r.width : 2.0);
    }
    if (!(r.footprint >= 0.0) || !std::isfinite(r.footprint)) {
        DSM_THROW(ArgumentError, flagPrefix << "footprint is " << r.footprint << "; expected a finite radius >= 0");
    }
    options.footprint = r.footprint;
    if (r.bias) {
        if (!(*r.bias >= 0.0) || !std::isfinite(*r.bias)) {
            DSM_THROW(ArgumentError, flagPrefix << "bias is " << *r.bias << "; expected a finite depth >= 0");
        }
        options.bias = *r.bias;
    } else {
        options.autoBias = true; // the map's estimate, slope-scaled by the normal when given
    }
    if (r.normal) {
        const Vec3& n = *r.normal;
        if (!(std::isfinite(length(n)) && length(n) > 0.0)) {
            DSM_THROW(ArgumentError, flagPrefix << "normal is " << n.x << " " << n.y << " " << n.z
                                                << "; expected a finite non-zero vector");
        }
        options.normal = n;
    }
    return options;
}

} // namespace dsm
