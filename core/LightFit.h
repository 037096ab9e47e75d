#pragma once
/// @file LightFit.h
/// @brief Lights fitted to their scene: where objects lie in a light's view, the window (or
/// fov) and depth range that take them all in, and what a given light leaves out.

#include "core/LightProjection.h"
#include "core/Math.h"

#include <algorithm>
#include <cstddef>
#include <string>

namespace dsm {

/// Which parts of a light are fitted to the scene (a scene file's omitted or "auto" keys).
struct LightFitParts
{
    bool extent = false;    ///< a directional light's size, a spot light's fov
    bool nearDepth = false; ///< near
    bool farDepth = false;  ///< far
    bool any() const { return extent || nearDepth || farDepth; }
};

/// @brief Where a set of points (and balls around them) lies in a light's view, gathered in
/// the light's own camera space (LightProjection::worldToCamera). Needs only the light's
/// from, to and up, so it can be gathered before the light's size or fov is known.
///
/// Directional: the range of x and y (world units off the light's axis). Spot: the range of
/// x / z and y / z (tangents off its axis) of the points in front of the light; points at or
/// behind its plane are counted in behind(). Both: the nearest and farthest depth z. Point:
/// depth is the largest coordinate off the light (the depth in the cube face the point falls
/// in), the nearest taken over the box around the points (the objects between them can be
/// nearer than any of them), and every point is inside (the ranges across are 0).
class LightExtent
{
public:
    /// @throw ValueError if the light's from, to and up give no frame
    explicit LightExtent(const LightDesc& light);

    /// Adds a world point, or the ball of @a radius around it.
    void add(const Vec3& world, double radius = 0.0);
    /// Adds another extent gathered for the same light.
    void merge(const LightExtent& other);

    bool empty() const { return mPoints == 0; }
    std::size_t points() const { return mPoints; }
    std::size_t behind() const { return mBehind; }
    /// The range across the light: x (a = 0) or y (a = 1), in world units or tangents.
    double lower(int a) const { return mLo[a]; }
    double upper(int a) const { return mHi[a]; }
    /// The largest |x| and |y|: half the window (or tangent) centred on the axis that takes
    /// the points in.
    double halfWidth() const { return std::max(-mLo[0], mHi[0]) + 0.0; } // + 0: never -0
    double halfHeight() const { return std::max(-mLo[1], mHi[1]) + 0.0; }
    double minDepth() const { return mMinDepth; }
    /// The nearest depth of the points themselves: minDepth(), but for a point light, whose
    /// minDepth() is the box bound (nearer than any point when the box holds the light: a
    /// shell around it), the nearest point's. Where an object surely starts.
    double minPointDepth() const { return mType == LightType::Point ? mMinPointDepth : mMinDepth; }
    double maxDepth() const { return mMaxDepth; }
    /// The extent seen from a light @a by further back along the same axis (fitLight moves a
    /// directional light's `from` so): every depth @a by larger.
    LightExtent deeperBy(double by) const;

private:
    LightType mType;
    Matrix4 mWorldToCamera;
    double mLo[2], mHi[2];
    double mMinDepth, mMaxDepth;
    std::size_t mPoints = 0, mBehind = 0;
    // Point: the box around the points (balls), light at the origin, and its nearest depth.
    Vec3 mBoxLo{INFINITY, INFINITY, INFINITY}, mBoxHi{-INFINITY, -INFINITY, -INFINITY};
    double mMinPointDepth = INFINITY;
    void updatePointMinDepth();
};

/// @brief @a light with the parts @a parts names fitted to @a extent for a width x height map.
///
/// - A directional window takes in every point with a margin of 5% of its larger half-size on
///   each side, and has the map's aspect ratio (square pixels).
/// - A spot fov takes in every point in front of the light, 5% wider in tangent, at most 170
///   degrees (points behind the light cannot be taken in; describeOutside() says so).
/// - near and far take in every depth with a margin of 5% of the scene's larger extent
///   (across or in depth); near stays >= 0 (a spot's > 0). A directional light with objects
///   behind its `from` has `from` moved back along its direction until near 0 takes them in
///   (a given far then keeps its plane). A point light's near is divided
///   by its faces' tangent (cubeFaceTangent), for the overlap where a face sees its
///   neighbour's objects at smaller depths.
/// @throw ValueError if the extent is empty, or fitting the window or fov finds no extent
///        across the light (all points on its axis)
LightDesc fitLight(const LightDesc& light, const LightFitParts& parts, const LightExtent& extent, int width,
                   int height);

/// How much of @a extent lies across the light's window (or cone), ignoring depth.
enum class WindowCover { Inside, Partly, Outside };
WindowCover windowCover(const LightProjection& light, const LightExtent& extent);

/// What of @a extent @a light (for its map) leaves out, as a phrase ("reaches outside the
/// light's 4 x 4 window (it needs 6 x 6 ...); starts 0.5 before near"), or "" when it takes
/// all of it in. With @a partlyOutsideMatters false, an extent partly across the window is
/// not mentioned (one wholly outside still is).
std::string describeOutside(const LightProjection& light, const LightExtent& extent,
                            bool partlyOutsideMatters = true);

/// The map pixels @a extent covers across @a light (x and y, clipped to the window): how
/// many pixels its shadow is drawn with. 0 for a point light, whose extents have no width.
void pixelsCovered(const LightProjection& light, const LightExtent& extent, double pixels[2]);

/// The fitted parts of @a light as a phrase for summaries and metadata ("size 4.4 x 4.4,
/// near 3.1, far 7.9").
std::string describeFit(const LightDesc& light, const LightFitParts& parts, const LightDesc& given);

} // namespace dsm
