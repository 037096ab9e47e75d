#include "core/SceneBounds.h"

#include "core/SurfaceSource.h"
#include "core/VolumeSource.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace dsm {

bool rayStartBounds(const SurfaceSource* surfaces, const VolumeSource* volumes, Vec3& lo, Vec3& hi)
{
    const double inf = std::numeric_limits<double>::infinity();
    auto makeEmpty = [&] {
        lo = Vec3(inf, inf, inf);
        hi = Vec3(-inf, -inf, -inf);
    };
    makeEmpty();
    bool finite = true;
    auto add = [&](const Vec3& a, const Vec3& b) {
        if (!(a.x <= b.x && a.y <= b.y && a.z <= b.z)) {
            // Empty (lo > hi), or NaN: a source without bounds cannot be clipped to.
            finite = finite && !(std::isnan(a.x + a.y + a.z + b.x + b.y + b.z));
            return;
        }
        finite = finite && std::isfinite(a.x + a.y + a.z + b.x + b.y + b.z);
        lo = Vec3(std::min(lo.x, a.x), std::min(lo.y, a.y), std::min(lo.z, a.z));
        hi = Vec3(std::max(hi.x, b.x), std::max(hi.y, b.y), std::max(hi.z, b.z));
    };
    Vec3 a, b;
    if (surfaces) {
        surfaces->bounds(a, b);
        add(a, b);
    }
    if (volumes) {
        volumes->bounds(a, b);
        add(a, b);
    }
    if (!finite || !(lo.x <= hi.x)) {
        makeEmpty();
        return false;
    }
    const double magnitude = std::max({std::abs(lo.x), std::abs(lo.y), std::abs(lo.z), std::abs(hi.x),
                                       std::abs(hi.y), std::abs(hi.z)});
    const double pad = 1e-4 * length(hi - lo) + 1e-9 * (1.0 + magnitude);
    lo = lo - Vec3(pad, pad, pad);
    hi = hi + Vec3(pad, pad, pad);
    return true;
}

} // namespace dsm
