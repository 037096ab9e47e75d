#include "core/LightProjection.h"

#include "core/Error.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <ostream>
#include <sstream>

namespace dsm {

const char* toString(LightType type)
{
    return type == LightType::Directional ? "directional" : type == LightType::Spot ? "spot" : "point";
}

const char* cubeFaceName(int face)
{
    static const char* const NAMES[CUBE_FACES] = {"+x", "-x", "+y", "-y", "+z", "-z"};
    return face >= 0 && face < CUBE_FACES ? NAMES[face] : "?";
}

Vec3 cubeFaceAxis(int face)
{
    const double s = face % 2 == 0 ? 1.0 : -1.0;
    return face / 2 == 0 ? Vec3(s, 0, 0) : face / 2 == 1 ? Vec3(0, s, 0) : Vec3(0, 0, s);
}

int cubeFaceOf(const Vec3& d)
{
    const double ax = std::abs(d.x), ay = std::abs(d.y), az = std::abs(d.z);
    if (ax >= ay && ax >= az) {
        return d.x >= 0.0 ? 0 : 1;
    }
    if (ay >= az) {
        return d.y >= 0.0 ? 2 : 3;
    }
    return d.z >= 0.0 ? 4 : 5;
}

double cubeFaceTangent(int resolution, int overlap)
{
    return double(resolution) / double(resolution - 2 * overlap);
}

LightDesc cubeFaceLight(const LightDesc& point, int face, int resolution)
{
    if (point.cubeOverlap < 0 || resolution <= 2 * point.cubeOverlap) {
        DSM_THROW(ValueError, "a point light's faces of " << resolution << " pixels cannot reach " << point.cubeOverlap
                                                          << " pixels past their edges: expected a resolution above "
                                                          << 2 * point.cubeOverlap << " and an overlap >= 0");
    }
    if (face < 0 || face >= CUBE_FACES) {
        DSM_THROW(ValueError, "cube face " << face << " does not exist: expected 0 to 5");
    }
    LightDesc d = point;
    d.type = LightType::Spot;
    const Vec3 axis = cubeFaceAxis(face);
    d.to = point.from + axis;
    d.up = face / 2 == 1 ? Vec3(0, 0, 1) : Vec3(0, 1, 0);
    d.fov = 2.0 * std::atan(cubeFaceTangent(resolution, point.cubeOverlap)) * 180.0 / 3.14159265358979323846;
    return d;
}

Matrix4 LightProjection::worldToCamera(const LightDesc& desc)
{
    const Vec3 view = desc.to - desc.from;
    if (!(length(view) > 0.0) || !std::isfinite(length(view))) {
        DSM_THROW(ValueError, "the light looks from " << desc.from << " to " << desc.to
                                                      << ": expected two different finite points");
    }
    const Vec3 zAxis = normalize(view);
    const Vec3 side = cross(zAxis, desc.up);
    if (!(length(side) > 1e-9 * length(desc.up))) {
        DSM_THROW(ValueError, "the light's up vector " << desc.up << " is parallel to its view direction "
                                                       << zAxis << "; choose another up vector");
    }
    // Camera axes: z forward, y up (up projected off z), x = z cross y: right in the image
    // when looking down +z with y up. Like RenderMan's camera space this is left-handed.
    const Vec3 yAxis = normalize(desc.up - zAxis * dot(desc.up, zAxis));
    const Vec3 xAxis = cross(zAxis, yAxis);
    Matrix4 rot;
    rot.m[0] = {xAxis.x, xAxis.y, xAxis.z, 0};
    rot.m[1] = {yAxis.x, yAxis.y, yAxis.z, 0};
    rot.m[2] = {zAxis.x, zAxis.y, zAxis.z, 0};
    return rot * Matrix4::translate(-desc.from);
}

LightProjection::LightProjection(const LightDesc& desc, int width, int height, double depthOrigin)
    : mDesc(desc), mWidth(width), mHeight(height), mDepthOrigin(depthOrigin)
{
    if (!std::isfinite(depthOrigin)) {
        DSM_THROW(ValueError, "the map's depth origin is " << depthOrigin << ", expected a finite number");
    }
    if (width <= 0 || height <= 0) {
        DSM_THROW(ValueError, "the map resolution is " << width << " x " << height << ", expected positive sizes");
    }
    if (desc.type == LightType::Point) {
        DSM_THROW(ValueError, "a point light has no single projection: each of its six cube faces has one "
                              "(cubeFaceLight)");
    }
    mWorldToCamera = worldToCamera(desc);
    mCameraToWorld = mWorldToCamera.inverse();

    if (!(desc.nearDepth >= 0.0 && desc.farDepth > desc.nearDepth) || !std::isfinite(desc.farDepth)) {
        DSM_THROW(ValueError, "the light's depth range is near " << desc.nearDepth << ", far " << desc.farDepth
                                                                 << "; expected 0 <= near < far, both finite");
    }
    const double w = width, h = height;
    if (desc.type == LightType::Directional) {
        if (!(desc.size[0] > 0.0 && desc.size[1] > 0.0) || !std::isfinite(desc.size[0] * desc.size[1])) {
            DSM_THROW(ValueError, "a directional light's window is " << desc.size[0] << " x " << desc.size[1]
                                                                     << "; expected a positive size");
        }
        mHalfExtent[0] = 0.5 * desc.size[0];
        mHalfExtent[1] = 0.5 * desc.size[1];
        // x_raster = (x / size_x + 1/2) W, y_raster = (1/2 - y / size_y) H.
        mLightToRaster = Matrix4();
        mLightToRaster.m[0] = {w / desc.size[0], 0, 0, 0.5 * w};
        mLightToRaster.m[1] = {0, -h / desc.size[1], 0, 0.5 * h};
        mLightToRaster.m[2] = {0, 0, 1, 0};
    } else {
        if (!(desc.fov > 0.0 && desc.fov < 180.0)) {
            DSM_THROW(ValueError, "a spot light's fov is " << desc.fov << " degrees; expected a value in (0, 180)");
        }
        mTanHalf = std::tan(0.5 * desc.fov * 3.14159265358979323846 / 180.0);
        // The angle is across the shorter side, as RenderMan's and pbrt's fov (and the camera's).
        const double narrow = std::min(w, h);
        mHalfExtent[0] = mTanHalf * w / narrow;
        mHalfExtent[1] = mTanHalf * h / narrow;
        // x_raster = (x / (z hx) + 1) W / 2 after dividing by w = z; z_raster = 1 / z (unused).
        mLightToRaster = Matrix4();
        mLightToRaster.m[0] = {0.5 * w / mHalfExtent[0], 0, 0.5 * w, 0};
        mLightToRaster.m[1] = {0, -0.5 * h / mHalfExtent[1], 0.5 * h, 0};
        mLightToRaster.m[2] = {0, 0, 0, 1};
        mLightToRaster.m[3] = {0, 0, 1, 0};
    }
    // The map's light space is the camera's, slid back along z by the depth origin; the raster
    // transform slides it forward again first (a no-op for the orthographic window).
    mWorldToLight = Matrix4::translate(Vec3(0, 0, -mDepthOrigin)) * mWorldToCamera;
    mLightToRaster = mLightToRaster * Matrix4::translate(Vec3(0, 0, mDepthOrigin));
}

double LightProjection::chooseDepthOrigin(const LightDesc& desc, const Vec3& lo, const Vec3& hi)
{
    if (!(lo.x <= hi.x && lo.y <= hi.y && lo.z <= hi.z)) {
        return 0.0;
    }
    const LightProjection light(desc, 1, 1);
    double nearest = std::numeric_limits<double>::infinity();
    for (int corner = 0; corner < 8; ++corner) {
        const Vec3 p(corner & 1 ? hi.x : lo.x, corner & 2 ? hi.y : lo.y, corner & 4 ? hi.z : lo.z);
        nearest = std::min(nearest, light.mWorldToCamera.transformPoint(p).z);
    }
    // The box's size, not its depth extent: a flat scene facing the light has no depth
    // extent, but its detail is on the scale of its size.
    const double size = length(hi - lo);
    if (!(nearest > 16.0 * size) || !std::isfinite(nearest)) {
        return 0.0;
    }
    // Just before the box, so every depth in it is positive; a margin of a thousandth of
    // the size (and a few float steps of the depth) keeps rounding off the nearest surface.
    return nearest - 1e-3 * size - 1e-6 * nearest;
}

Ray LightProjection::ray(double x, double y) const
{
    const double u = 2.0 * x / mWidth - 1.0;  // -1 at the left edge, 1 at the right
    const double v = 1.0 - 2.0 * y / mHeight; // 1 at the top, -1 at the bottom
    Ray r;
    if (mDesc.type == LightType::Directional) {
        r.origin = mCameraToWorld.transformPoint({u * mHalfExtent[0], v * mHalfExtent[1], 0.0});
        r.direction = normalize(mCameraToWorld.transformVector({0, 0, 1}));
        r.depthScale = 1.0;
    } else {
        const Vec3 cam = normalize(Vec3(u * mHalfExtent[0], v * mHalfExtent[1], 1.0));
        r.origin = mDesc.from;
        r.direction = normalize(mCameraToWorld.transformVector(cam));
        r.depthScale = cam.z; // depth = t cos(angle to the axis)
    }
    r.tMin = mDesc.nearDepth / r.depthScale;
    r.tMax = mDesc.farDepth / r.depthScale;
    r.depthOffset = -mDepthOrigin;
    return r;
}

LightProjection::RasterPosition LightProjection::project(const Vec3& world) const
{
    const Vec3 cam = mWorldToLight.transformPoint(world);
    RasterPosition p;
    p.depth = cam.z;
    if (mDesc.type == LightType::Spot && !(cam.z + mDepthOrigin > 0.0)) {
        return p; // behind the light
    }
    const Vec3 raster = mLightToRaster.transformPoint(cam);
    p.x = raster.x;
    p.y = raster.y;
    p.valid = std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.depth);
    return p;
}

std::string LightProjection::toString() const
{
    std::ostringstream os;
    os << "LightProjection(" << dsm::toString(mDesc.type) << ", from " << mDesc.from << " to " << mDesc.to << ", "
       << mWidth << " x " << mHeight;
    if (mDesc.type == LightType::Directional) {
        os << ", window " << mDesc.size[0] << " x " << mDesc.size[1];
    } else {
        os << ", fov " << mDesc.fov;
    }
    os << ", depth " << mDesc.nearDepth << " to " << mDesc.farDepth;
    if (mDepthOrigin != 0.0) {
        os << ", depth origin " << mDepthOrigin;
    }
    os << ")";
    return os.str();
}

std::ostream& operator<<(std::ostream& os, const LightProjection& light) { return os << light.toString(); }

} // namespace dsm
