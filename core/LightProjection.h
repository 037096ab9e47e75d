#pragma once
/// @file LightProjection.h
/// @brief How a light sees the scene: pixel -> light ray, world point -> (pixel, depth).

#include "core/Math.h"
#include "core/Ray.h"

#include <iosfwd>
#include <string>

namespace dsm {

enum class LightType {
    Directional, ///< orthographic: parallel rays through a window of a given size
    Spot,        ///< perspective: rays from the light's position within a field of view
    Point,       ///< every direction: six cube faces, each baked as a square spot light (cubeFaceLight)
};

const char* toString(LightType type);

/// What a user says about a light (the scene file's `light` block).
struct LightDesc
{
    LightType type = LightType::Directional;
    Vec3 from{0, 10, 0};      ///< the light's position (for a directional light, the window centre)
    Vec3 to{0, 0, 0};         ///< a point it looks at
    Vec3 up{0, 0, 1};         ///< roughly up in the map; must not be parallel to to - from
    double size[2] = {4, 4};  ///< directional: the window's width and height in world units
    double fov = 45;          ///< spot: full angle in degrees across the shorter image side
    double nearDepth = 0.01;  ///< depth range of the map along the viewing axis (a point light's: each face's)
    double farDepth = 1e4;
    /// Point: the pixels each cube face reaches past its 90 degrees on every side, so that a
    /// lookup filter up to this radius near a face's edge stays inside the face's image.
    int cubeOverlap = 8;
};

/// The cube faces of a point light, in file order: +x, -x, +y, -y, +z, -z.
constexpr int CUBE_FACES = 6;

/// "+x", "-x", "+y", "-y", "+z", "-z": the image names of a point light's map.
const char* cubeFaceName(int face);

/// The unit axis face @a face looks down.
Vec3 cubeFaceAxis(int face);

/// @brief The face a direction from the light falls in: its dominant axis (ties go to the
/// earlier face in file order). Lookups into a point light's map read this face.
int cubeFaceOf(const Vec3& direction);

/// @brief Face @a face of point light @a point for faces of @a resolution pixels a side: a
/// square spot light at the point's position looking down the face's axis (up: +y for the
/// x and z faces, +z for the y faces), its fov widened from 90 degrees so that the face's
/// own 90 degrees span the middle resolution - 2 x cubeOverlap pixels. near and far are the
/// point's.
/// @throw ValueError if resolution <= 2 x cubeOverlap, or cubeOverlap < 0
LightDesc cubeFaceLight(const LightDesc& point, int face, int resolution);

/// The tangent a cube face of @a resolution pixels and @a overlap pixels reaches: 1 for no
/// overlap (90 degrees), resolution / (resolution - 2 overlap).
double cubeFaceTangent(int resolution, int overlap);

/// @brief The light's camera and raster transforms for a map of width x height pixels.
///
/// Light camera space: x right, y up, and +z along the viewing direction (from -> to), so a
/// point's depth is its camera-space z. Raster space: pixel (i, j) covers [i, i+1) x [j, j+1),
/// j = 0 the top row. These are the two matrices stored in the DTEX header; lookups use the
/// same formulas (see io/DeepShadowMap.h).
///
/// @code
/// LightProjection light(desc, 512, 512);
/// Ray r = light.ray(10.5, 20.5);         // through the centre of pixel (10, 20)
/// RasterPosition p = light.project(r.at(3.0));
/// @endcode
class LightProjection
{
public:
    /// @throw ValueError for a point light (bake its faces: cubeFaceLight), if the light has
    ///        no extent (zero size or fov outside (0, 180)),
    ///        from == to, up parallel to the view, near/far not 0 <= near < far, or a zero
    ///        resolution, or a non-finite depth origin
    /// @param depthOrigin  subtracted from every depth (see depthOrigin())
    LightProjection(const LightDesc& desc, int width, int height, double depthOrigin = 0.0);

    /// @brief The depth a map's depth axis starts from: map depth = light camera z - origin.
    ///
    /// Float32 depths keep 2^-24 of their magnitude, 0.06 units at a light 1e6 away, where a
    /// slab of smoke is a few units deep. Measuring depth from just before the scene keeps the
    /// precision of the scene's own depth extent. worldToLight() and lightToRaster() include
    /// the shift (the perspective divide adds it back), so any reader of the two matrices
    /// gets map depths without knowing about it. See chooseDepthOrigin().
    double depthOrigin() const { return mDepthOrigin; }

    /// @brief The depth origin a map of the box [lo, hi] needs: 0 when the box's nearest depth
    /// is within 16 times its size (its diagonal: float depths then lose at most 4 bits over
    /// the scene's scale, and the map's depths are the light's own), else just before the
    /// box's nearest depth. An empty box gives 0.
    static double chooseDepthOrigin(const LightDesc& desc, const Vec3& lo, const Vec3& hi);

    /// @brief The light's own camera (depth from the light, no depth origin): x right, y up,
    /// +z from -> to. Needs only from, to and up.
    /// @throw ValueError if from == to (or not finite) or up is parallel to the view
    static Matrix4 worldToCamera(const LightDesc& desc);

    const LightDesc& desc() const { return mDesc; }
    int width() const { return mWidth; }
    int height() const { return mHeight; }
    const Matrix4& worldToLight() const { return mWorldToLight; }
    const Matrix4& lightToRaster() const { return mLightToRaster; }

    /// @brief The light ray through raster position (x, y), e.g. (i + u, j + v) for a
    /// subpixel sample (u, v) of pixel (i, j). tMin/tMax cover [near, far] in the light's
    /// depth; ray.depth(t) is the map depth (the light's depth minus depthOrigin()).
    Ray ray(double x, double y) const;

    /// Raster position and map depth of a world point (x, y may fall outside the image; behind
    /// a spot light, valid is false).
    struct RasterPosition
    {
        double x = 0, y = 0, depth = 0;
        bool valid = false;
    };
    RasterPosition project(const Vec3& world) const;

    std::string toString() const;

private:
    LightDesc mDesc;
    int mWidth, mHeight;
    double mDepthOrigin = 0;
    Matrix4 mWorldToCamera, mCameraToWorld; // the light's own camera, depth from the light
    Matrix4 mWorldToLight, mLightToRaster;  // the map's: depth from mDepthOrigin
    double mTanHalf = 0;   // spot: tan(fov / 2) across the shorter side
    double mHalfExtent[2] = {0, 0}; // camera-space half width/height at depth 1 (spot) or of the window
};

std::ostream& operator<<(std::ostream& os, const LightProjection& light);

} // namespace dsm
