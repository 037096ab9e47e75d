#include "core/LightFit.h"

#include "core/Error.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace dsm {

namespace {

constexpr double MARGIN = 0.05;
constexpr double MAX_FITTED_FOV = 170.0;
constexpr double DEGREES = 180.0 / 3.14159265358979323846;

} // namespace

LightExtent::LightExtent(const LightDesc& light)
    : mType(light.type),
      mWorldToCamera(light.type == LightType::Point ? Matrix4::translate(-light.from)
                                                    : LightProjection::worldToCamera(light)),
      mLo{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()},
      mHi{-std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()},
      mMinDepth(std::numeric_limits<double>::infinity()), mMaxDepth(-std::numeric_limits<double>::infinity())
{
}

void LightExtent::add(const Vec3& world, double radius)
{
    const Vec3 c = mWorldToCamera.transformPoint(world);
    if (!(std::isfinite(c.x) && std::isfinite(c.y) && std::isfinite(c.z))) {
        return;
    }
    const double r = std::abs(radius);
    ++mPoints;
    if (mType == LightType::Point) {
        // The depth in the face the point falls in: its largest coordinate off the light
        // (which a ball of radius r changes by at most r). Nothing is outside a point light.
        const double depth = std::max({std::abs(c.x), std::abs(c.y), std::abs(c.z)});
        mMaxDepth = std::max(mMaxDepth, depth + r);
        mMinPointDepth = std::min(mMinPointDepth, depth - r);
        mBoxLo = Vec3(std::min(mBoxLo.x, c.x - r), std::min(mBoxLo.y, c.y - r), std::min(mBoxLo.z, c.z - r));
        mBoxHi = Vec3(std::max(mBoxHi.x, c.x + r), std::max(mBoxHi.y, c.y + r), std::max(mBoxHi.z, c.z + r));
        updatePointMinDepth();
        for (int a = 0; a < 2; ++a) {
            mLo[a] = std::min(mLo[a], 0.0);
            mHi[a] = std::max(mHi[a], 0.0);
        }
        return;
    }
    mMinDepth = std::min(mMinDepth, c.z - r);
    mMaxDepth = std::max(mMaxDepth, c.z + r);
    double x0 = c.x - r, x1 = c.x + r, y0 = c.y - r, y1 = c.y + r;
    if (mType == LightType::Spot) {
        // A ball in front of the light is within the tangents of its box's nearest face.
        const double z = c.z - r;
        if (!(z > 0.0)) {
            ++mBehind;
            return;
        }
        x0 = x0 < 0 ? x0 / z : x0 / (c.z + r);
        x1 = x1 > 0 ? x1 / z : x1 / (c.z + r);
        y0 = y0 < 0 ? y0 / z : y0 / (c.z + r);
        y1 = y1 > 0 ? y1 / z : y1 / (c.z + r);
    }
    mLo[0] = std::min(mLo[0], x0);
    mHi[0] = std::max(mHi[0], x1);
    mLo[1] = std::min(mLo[1], y0);
    mHi[1] = std::max(mHi[1], y1);
}

void LightExtent::merge(const LightExtent& other)
{
    mPoints += other.mPoints;
    mBehind += other.mBehind;
    for (int a = 0; a < 2; ++a) {
        mLo[a] = std::min(mLo[a], other.mLo[a]);
        mHi[a] = std::max(mHi[a], other.mHi[a]);
    }
    mMinDepth = std::min(mMinDepth, other.mMinDepth);
    mMaxDepth = std::max(mMaxDepth, other.mMaxDepth);
    if (mType == LightType::Point) {
        mMinPointDepth = std::min(mMinPointDepth, other.mMinPointDepth);
        mBoxLo = Vec3(std::min(mBoxLo.x, other.mBoxLo.x), std::min(mBoxLo.y, other.mBoxLo.y),
                      std::min(mBoxLo.z, other.mBoxLo.z));
        mBoxHi = Vec3(std::max(mBoxHi.x, other.mBoxHi.x), std::max(mBoxHi.y, other.mBoxHi.y),
                      std::max(mBoxHi.z, other.mBoxHi.z));
        updatePointMinDepth();
    }
}

void LightExtent::updatePointMinDepth()
{
    // The nearest depth of any point in the box around the points (which holds the objects
    // whose vertices they are: a large quad's middle can be far nearer than its corners): the
    // largest of the box's gaps to the light along the axes, 0 when it holds the light.
    auto gap = [](double lo, double hi) { return lo > 0.0 ? lo : hi < 0.0 ? -hi : 0.0; };
    mMinDepth = std::max({gap(mBoxLo.x, mBoxHi.x), gap(mBoxLo.y, mBoxHi.y), gap(mBoxLo.z, mBoxHi.z)});
}

LightExtent LightExtent::deeperBy(double by) const
{
    LightExtent e = *this;
    e.mMinDepth += by;
    e.mMaxDepth += by;
    e.mMinPointDepth += by;
    return e;
}

LightDesc fitLight(const LightDesc& light, const LightFitParts& parts, const LightExtent& extent, int width,
                   int height)
{
    LightDesc fitted = light;
    if (!parts.any()) {
        return fitted;
    }
    if (extent.empty() || (light.type == LightType::Spot && extent.points() == extent.behind() && parts.extent)) {
        DSM_THROW(ValueError, "the light cannot be fitted to the scene: "
                                  << (extent.empty() ? "it has no objects" : "every object is behind the spot light"));
    }
    const double w = width, h = height;
    const double hw = extent.halfWidth(), hh = extent.halfHeight();
    if (parts.extent) {
        if (!(std::max(hw, hh) > 0.0)) {
            DSM_THROW(ValueError, "the light cannot be fitted to the scene: every object lies on the light's axis");
        }
        if (light.type == LightType::Directional) {
            // The half-sizes with the margin, grown to the map's aspect (square pixels).
            const double pad = MARGIN * std::max(hw, hh);
            const double x = hw + pad, y = hh + pad;
            const double perPixel = std::max(x / w, y / h);
            fitted.size[0] = 2.0 * perPixel * w;
            fitted.size[1] = 2.0 * perPixel * h;
        } else {
            // The tangent across the shorter side that takes in both half-extents.
            const double narrow = std::min(w, h);
            const double t = (1.0 + MARGIN) * std::max(hw * narrow / w, hh * narrow / h);
            fitted.fov = std::min(MAX_FITTED_FOV, 2.0 * std::atan(t) * DEGREES);
        }
    }
    if (light.type == LightType::Point) {
        // Depths are each face's: at most the largest coordinate off the light, and at least
        // that over the face's tangent in the overlap, where a face sees its neighbour's part.
        const int faceSize = std::min(width, height);
        const double t = faceSize > 2 * light.cubeOverlap ? cubeFaceTangent(faceSize, light.cubeOverlap) : 1.0;
        const double pad = MARGIN * (extent.maxDepth() - extent.minDepth()) + 1e-6 * std::abs(extent.maxDepth());
        if (parts.nearDepth) {
            const double nearest = (extent.minDepth() - pad) / t;
            fitted.nearDepth = nearest > 0.0 ? nearest : std::max(0.5 * extent.minDepth() / t, 1e-6 * extent.maxDepth());
        }
        if (parts.farDepth) {
            fitted.farDepth = std::max(extent.maxDepth() + pad, fitted.nearDepth + std::max(pad, 1e-6));
        }
        return fitted;
    }
    if (parts.nearDepth || parts.farDepth) {
        const double depthSpan = extent.maxDepth() - extent.minDepth();
        const double across = light.type == LightType::Directional
                                  ? 2.0 * std::max(hw, hh)
                                  : 2.0 * std::max(hw, hh) * std::max(extent.maxDepth(), 0.0);
        const double pad = MARGIN * std::max(depthSpan, across) + 1e-6 * std::abs(extent.maxDepth());
        // A directional light's depths are measured from `from`, whose plane only says where
        // depth 0 is: objects behind it (a tilted light over a large ground) move it back
        // along the light's direction, to where near = 0 takes them in. The map is the same
        // but for that depth origin.
        double shift = 0.0;
        if (parts.nearDepth) {
            const double nearest = extent.minDepth() - pad;
            if (light.type == LightType::Spot) {
                fitted.nearDepth = nearest > 0.0 ? nearest : std::max(0.5 * extent.minDepth(), 1e-6 * extent.maxDepth());
            } else if (nearest < 0.0) {
                shift = -nearest;
                fitted.from = light.from - normalize(light.to - light.from) * shift;
                fitted.nearDepth = 0.0;
            } else {
                fitted.nearDepth = nearest;
            }
        }
        if (parts.farDepth) {
            fitted.farDepth = std::max(extent.maxDepth() + shift + pad, fitted.nearDepth + std::max(pad, 1e-6));
        } else {
            fitted.farDepth += shift; // the same plane, from the moved origin
        }
    }
    return fitted;
}

namespace {

// A relative slack so that an object fitted exactly (or touching the edge) is inside.
constexpr double SLACK = 1e-9;

// The window's half extents across the light: world units (directional) or tangents (spot).
void windowHalf(const LightProjection& light, double half[2])
{
    const LightDesc& d = light.desc();
    if (d.type == LightType::Directional) {
        half[0] = 0.5 * d.size[0];
        half[1] = 0.5 * d.size[1];
    } else {
        const double t = std::tan(0.5 * d.fov / DEGREES);
        const double narrow = std::min(light.width(), light.height());
        half[0] = t * light.width() / narrow;
        half[1] = t * light.height() / narrow;
    }
}

} // namespace

void pixelsCovered(const LightProjection& light, const LightExtent& extent, double pixels[2])
{
    pixels[0] = pixels[1] = 0.0;
    if (light.desc().type == LightType::Point || extent.points() == extent.behind()) {
        return;
    }
    double half[2];
    windowHalf(light, half);
    const double size[2] = {double(light.width()), double(light.height())};
    for (int a = 0; a < 2; ++a) {
        const double across = std::min(extent.upper(a), half[a]) - std::max(extent.lower(a), -half[a]);
        pixels[a] = std::max(0.0, across) / (2.0 * half[a]) * size[a];
    }
}

WindowCover windowCover(const LightProjection& light, const LightExtent& extent)
{
    if (extent.points() == extent.behind()) {
        return extent.empty() ? WindowCover::Inside : WindowCover::Outside;
    }
    double half[2];
    windowHalf(light, half);
    bool partly = extent.behind() > 0;
    for (int a = 0; a < 2; ++a) {
        const double h = half[a] * (1 + SLACK);
        if (extent.upper(a) < -h || extent.lower(a) > h) {
            return WindowCover::Outside;
        }
        partly = partly || extent.lower(a) < -h || extent.upper(a) > h;
    }
    return partly ? WindowCover::Partly : WindowCover::Inside;
}

std::string describeOutside(const LightProjection& light, const LightExtent& extent, bool partlyOutsideMatters)
{
    if (extent.empty()) {
        return "";
    }
    const LightDesc& d = light.desc();
    std::ostringstream os;
    os.precision(4);
    auto add = [&](auto&&... parts) {
        if (os.tellp() > 0) {
            os << "; ";
        }
        (os << ... << parts);
    };
    const WindowCover cover = windowCover(light, extent);
    const bool spot = d.type == LightType::Spot;
    if (cover == WindowCover::Outside) {
        add("is outside the ", spot ? "spot light's cone" : "light's window", ": it casts no shadow in the map");
        return os.str();
    }
    if (cover == WindowCover::Partly && partlyOutsideMatters) {
        if (extent.behind() > 0) {
            add("is partly behind the spot light (", extent.behind(), " of ", extent.points(), " points)");
        }
        double half[2];
        windowHalf(light, half);
        if (extent.halfWidth() > half[0] * (1 + SLACK) || extent.halfHeight() > half[1] * (1 + SLACK)) {
            if (!spot) {
                add("reaches outside the light's ", d.size[0], " x ", d.size[1], " window (it needs ",
                    2 * extent.halfWidth(), " x ", 2 * extent.halfHeight(), " around the light's axis)");
            } else {
                const double narrow = std::min(light.width(), light.height());
                const double needed = 2.0 *
                                      std::atan(std::max(extent.halfWidth() * narrow / light.width(),
                                                         extent.halfHeight() * narrow / light.height())) *
                                      DEGREES;
                add("reaches outside the spot light's fov of ", d.fov, " degrees (it needs ", needed, ")");
            }
        }
    }
    const double scale = std::max({std::abs(extent.minDepth()), std::abs(extent.maxDepth()), 1e-30});
    if (extent.minPointDepth() < d.nearDepth - SLACK * scale) {
        add("starts ", d.nearDepth - extent.minPointDepth(), " before near (", d.nearDepth, ")");
    }
    if (extent.maxDepth() > d.farDepth + SLACK * scale) {
        add("ends ", extent.maxDepth() - d.farDepth, " beyond far (", d.farDepth, ")");
    }
    return os.str();
}

std::string describeFit(const LightDesc& light, const LightFitParts& parts, const LightDesc& given)
{
    std::ostringstream os;
    os.precision(5);
    auto add = [&](auto&&... p) {
        if (os.tellp() > 0) {
            os << ", ";
        }
        (os << ... << p);
    };
    if (parts.extent) {
        if (light.type == LightType::Directional) {
            add("size ", light.size[0], " x ", light.size[1]);
        } else {
            add("fov ", light.fov);
        }
    }
    if (parts.nearDepth) {
        add("near ", light.nearDepth);
    }
    if (parts.farDepth) {
        add("far ", light.farDepth);
    }
    const double moved = length(light.from - given.from);
    if (moved > 0.0) {
        add("from moved ", moved, " back along the light's direction to (", light.from.x, ", ", light.from.y, ", ",
            light.from.z, ")");
    }
    return os.str();
}

} // namespace dsm
