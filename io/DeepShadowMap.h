#pragma once
/// @file DeepShadowMap.h
/// @brief Opening a DTEX deep shadow map and looking up visibility: the renderer-facing API.

#include "core/Math.h"
#include "core/PixelFilter.h"
#include "core/TransmittanceFunction.h"
#include "io/DtexFormat.h"
#include "io/LookupContext.h"
#include "io/TileCache.h"
#include "io/TileSource.h"

#include <array>
#include <cstddef>
#include <limits>
#include <memory>
#include <string>

namespace dsm {

/// Options for opening a map.
struct DeepShadowMapOptions
{
    /// cacheBytes meaning "size the cache to the map": the whole map decoded (so a render
    /// decodes each tile once), but at least TileCache::DEFAULT_BUDGET_BYTES and at most
    /// AUTO_CACHE_MAX_BYTES.
    static constexpr std::size_t AUTO_CACHE = std::numeric_limits<std::size_t>::max();
    static constexpr std::size_t AUTO_CACHE_MAX_BYTES = std::size_t(1) << 30; // 1 GiB
    std::size_t cacheBytes = AUTO_CACHE; ///< tile cache budget in bytes, or AUTO_CACHE
    /// Which image of an image set (io/DtexImageSet.h) to open: its name, or its index as
    /// digits; empty: the first. A single-image file has one image, index 0.
    std::string image;
};

/// How a lookup filters and biases.
struct LookupOptions
{
    /// The footprint around the projected point, in map pixels (default: a width-1 box,
    /// i.e. the one pixel containing the point). Use a width-2 triangle for bilinear,
    /// a width-3 box for 3x3 percentage-closer-style averaging.
    PixelFilter filter;
    /// Subtracted from the point's depth before evaluation, against self-shadowing: a
    /// surface exactly at a step would otherwise shadow itself (evaluation returns the
    /// value after a step). In light-space depth units.
    double bias = 0.0;
    /// World-point lookups only: replace @c bias by the map's own estimate for the point
    /// (DeepShadowMap::selfShadowBias), slope-scaled by @c normal when it is not zero.
    bool autoBias = false;
    Vec3 normal{0, 0, 0}; ///< the surface's world-space normal at the point, for autoBias (either side)
    /// World-point lookups into a mip-mapped map only (io/MipMap.h): the radius, in world
    /// units, of the area the lookup stands for (a renderer's ray differentials). Where it
    /// covers more of the map's pixels than the filter does, the lookup reads the two levels
    /// whose pixels fit it best and blends them; 0 (the default), or no levels: the map as it is.
    double footprint = 0.0;
};

/// A pixel's depth range: its first and last node depths.
struct DepthRange
{
    float nearest = std::numeric_limits<float>::infinity();
    float farthest = -std::numeric_limits<float>::infinity();
    /// True for an empty pixel (no nodes: V = 1 at every depth).
    bool empty() const { return !(nearest <= farthest); }
};

/// A world point projected into the map.
struct RasterPoint
{
    double x = 0; ///< raster x: pixel i covers [i, i + 1)
    double y = 0; ///< raster y: pixel j covers [j, j + 1), j = 0 the top row
    double depth = 0; ///< light camera-space z (distance along the light's +z viewing axis)
    bool valid = false; ///< false behind a perspective light (w <= 0) or for non-finite input
    /// A point light's map (DeepShadowMap::isCubeMap): the face the position is in, whose
    /// raster it is (DeepShadowMap::cubeFace). 0 for other maps.
    int face = 0;
};

/// @brief An open deep shadow map: the header, a tile cache, and visibility lookups.
///
/// Conventions (docs/FORMAT.md, "Coordinates"): light camera space looks down +z, so the
/// depth of a point is its light camera-space z, positive in front of the light. A world
/// point p maps to cam = worldToLight * p, depth = cam.z, and (x, y) = lightToRaster * cam
/// (with the homogeneous divide), where pixel (i, j) covers [i, i+1) x [j, j+1) and j = 0
/// is the top row. Pixels outside the image count as fully lit (V = 1): a shadow map casts
/// no shadow beyond its extent. Points behind a perspective light are lit.
///
/// Visibility at pixel (i, j) and depth z is the stored function V(z) read with the map's
/// interpretation (continuous: linear between nodes; discrete: a staircase), constant
/// before the first node and after the last, 1 for an empty pixel. A filtered lookup is
/// sum_k w_k V_k(z - bias) / sum_k w_k over the pixels whose centres fall in the footprint.
///
/// A point light's map (six images named "+x", "-x", "+y", "-y", "+z", "-z", each a
/// perspective face of the cube around the light) opened without naming an image is a cube
/// map. Its world-point calls (worldToRaster(), visibility(), visibilityRgb(),
/// selfShadowBias()) go to the face the point falls in: the face whose axis is nearest the
/// direction from the light to the point (its dominant axis). There, a footprint's pixels
/// are each read at the depth where their own ray meets the sphere around the light through
/// the point (not at the face's depth plane, which differs between two faces), and each face
/// reaches past its 90 degrees (the bake's overlap, docs/SCENE.md), so a filter up to that
/// radius never leaves the face; a wider one is narrowed, only where it would, to the
/// distance to the face's edge, which is the same on both sides of the edge. cubeFace(f) is
/// face f by itself; the per-pixel calls (width(), pixelVisibility(), lookupRaster(), ...)
/// of the cube map itself are face +x's, read as a plain perspective map. docs/FORMAT.md,
/// "Point lights: cube maps".
///
/// All lookups are const and safe to call from many threads at once; each thread passes
/// its own LookupContext (or uses the overloads without one, which use a thread_local
/// context). Tiles are validated when they are loaded into the cache, so lookups check
/// nothing; a corrupt tile makes the lookup that loads it throw FormatError (call
/// validateAllTiles() after opening to find that out up front).
///
/// @code
/// DeepShadowMap map("key.dtex");
/// LookupOptions opts;
/// opts.filter = PixelFilter(FilterType::Box, 3.0);  // 3x3 pixels
/// opts.bias = 0.01;
/// LookupContext ctx;                                 // one per thread
/// float v = map.visibility(worldPoint, opts, ctx);   // 0: in shadow, 1: lit
/// @endcode
class DeepShadowMap
{
public:
    /// @throw IoError if the file cannot be read; FormatError if it is not a valid DTEX map
    explicit DeepShadowMap(const std::string& path, const DeepShadowMapOptions& options = {});
    /// Releases the calling thread's thread_local context if it follows this map. Other
    /// threads' thread_local contexts keep their tiles (up to LookupContext's table of 256)
    /// until they use another map or exit: destroy a map's own contexts first when that matters.
    ~DeepShadowMap();
    DeepShadowMap(const DeepShadowMap&) = delete;
    DeepShadowMap& operator=(const DeepShadowMap&) = delete;

    const std::string& path() const { return mSource->path(); }
    const DtexHeader& header() const { return mSource->header(); }
    int width() const { return mWidth; }
    int height() const { return mHeight; }
    int channels() const { return mChannels; }
    Interpretation interpretation() const { return mInterpretation; }
    const Matrix4& worldToLight() const { return header().worldToLight; }
    const Matrix4& lightToRaster() const { return header().lightToRaster; }
    float epsilon() const { return header().epsilon; }
    const DtexMetadata& metadata() const { return header().metadata; }
    TileCache& cache() const { return *mCache; }
    const TileSource& source() const { return *mSource; }
    /// The memory all of the map's stored tiles take once decoded (as the cache counts it).
    std::size_t decodedBytes() const { return mDecodedBytes; }

    /// Projects a world point into the map (see the class comment for the conventions).
    RasterPoint worldToRaster(const Vec3& worldPoint) const;

    /// The lookup filter the bake recommends (its `lookup_filter` metadata; a width-2
    /// triangle, bilinear, for maps without it).
    const PixelFilter& recommendedLookupFilter() const { return mLookupFilter; }
    /// Prefiltered levels above this map (io/MipMap.h), 0 if it has none; level L >= 1.
    int mipLevels() const { return static_cast<int>(mLevels.size()); }
    const DeepShadowMap& mipLevel(int level) const { return *mLevels.at(static_cast<std::size_t>(level - 1)); }
    /// A point light's map opened as a cube (see the class comment).
    bool isCubeMap() const { return !mFaces.empty(); }
    /// Face @a face (0 to 5, in cubeFaceName order) of a cube map, a plain perspective map
    /// whose footprints are read on the sphere around the light (see the class comment);
    /// for a map that is not a cube, the map itself (its only "face", 0).
    const DeepShadowMap& cubeFace(int face) const
    {
        return mFaces.empty() ? *this : *mFaces.at(static_cast<std::size_t>(face));
    }
    /// The face a world point falls in (0 for a map that is not a cube).
    int cubeFaceOf(const Vec3& worldPoint) const;
    /// The radius in pixels of the filter the map was baked with (its `filter` metadata; 1,
    /// the default Gaussian's, for maps without it).
    double bakeFilterRadius() const { return mBakeFilterRadius; }

    /// @brief The depth bias a surface at @a worldPoint needs not to shadow itself: its own
    /// step is spread over the bake's and the lookup's filter footprints, R = bake radius +
    /// lookup radius pixels, across which a surface of normal n moves in depth by up to
    /// R (|dz/dx| + |dz/dy|) (dz/dx, dz/dy: its depth per raster pixel, from the map's own
    /// matrices at that point), capped at a slope of 4 (76 degrees: grazing surfaces are
    /// dark anyway). Without a normal (null or zero), a surface at 45 degrees: R pixels'
    /// world size in depth. Plus a few float ulps of the depth. docs/FORMAT.md.
    double selfShadowBias(const Vec3& worldPoint, const Vec3* normal, const PixelFilter& lookupFilter) const;

    /// @brief Filtered grey visibility at a world point: for an RGB map, the mean of the
    /// channels. Hot path: no validation.
    /// @throw FormatError only if a tile it loads is corrupt
    float visibility(const Vec3& worldPoint, const LookupOptions& options, LookupContext& context) const;
    float visibility(const Vec3& worldPoint, const LookupOptions& options = LookupOptions()) const;

    /// Filtered RGB visibility at a world point; a grey map gives three equal values.
    /// Hot path: no validation.
    std::array<float, 3> visibilityRgb(const Vec3& worldPoint, const LookupOptions& options,
                                       LookupContext& context) const;
    std::array<float, 3> visibilityRgb(const Vec3& worldPoint, const LookupOptions& options = LookupOptions()) const;

    /// @brief Filtered visibility at raster position (x, y) and light-space depth @a depth,
    /// into out[0 .. channels()-1]: for renderers that project points themselves.
    /// Hot path: no validation.
    void lookupRaster(double x, double y, double depth, const LookupOptions& options, LookupContext& context,
                      float* out) const;

    /// @brief V(i, j, z) of one pixel into out[0 .. channels()-1]; 1 outside the image.
    /// Hot path: no validation.
    void pixelVisibility(int i, int j, double z, float* out, LookupContext& context) const;
    /// Grey V(i, j, z) (the channel mean for RGB maps), with a thread_local context.
    float pixelVisibility(int i, int j, double z) const;

    /// @brief The depth range of pixel (i, j) (RenderMan's DtexGetZRange).
    /// @throw ValueError if the pixel is outside the image
    DepthRange depthRange(int i, int j) const;

    /// @brief A copy of pixel (i, j)'s stored function.
    /// @throw ValueError if the pixel is outside the image
    VisibilityFunction pixelFunction(int i, int j) const;

    /// @brief Loads and checks every stored tile, bypassing the cache.
    /// @throw FormatError at the first corrupt tile
    void validateAllTiles() const;

private:
    // A projected world point's lookup, with its own bias when options.autoBias asks for it.
    void lookupWorld(const Vec3& worldPoint, const RasterPoint& rp, const LookupOptions& options,
                     LookupContext& context, float* out) const;
    const DeepTile* tileFor(int tileIndex, LookupContext& context) const;
    // A tile-table miss: fetch from the cache (first dropping tiles the cache has dropped).
    [[gnu::noinline]] const DeepTile* fetchTile(int tileIndex, LookupContext& context) const;
    void evaluatePixelInImage(int i, int j, double z, float* out, LookupContext& context) const;
    void bindContext(LookupContext& context) const;
    // The world-point calls within this image (a cube map's go to a face first).
    RasterPoint worldToRasterInImage(const Vec3& worldPoint) const;
    void lookupWorldPoint(const Vec3& worldPoint, const LookupOptions& options, LookupContext& context,
                          float* out) const;
    // A cube map's lookup: in the face the point falls in, with that face's context, the
    // filter kept inside the face's image.
    void lookupCube(const Vec3& worldPoint, const LookupOptions& options, LookupContext& context, float* out) const;
    // Opens image options.image of @a images, the file's image table (read once for a
    // mip-mapped map and all its levels).
    DeepShadowMap(const std::string& path, const DeepShadowMapOptions& options,
                  const std::vector<DtexImageEntry>& images);
    static LookupContext& threadContext();

    std::shared_ptr<TileSource> mSource;
    std::unique_ptr<TileCache> mCache;
    std::vector<std::unique_ptr<DeepShadowMap>> mLevels; // a mip-mapped map's levels 1, 2, ...
    std::vector<std::unique_ptr<DeepShadowMap>> mFaces;  // a cube map's six faces
    Vec3 mCubeCentre;                                    // a cube map's light position
    // A cube map's face: footprints read on the sphere around the light (lookupRaster), from
    // the tangents u = (x - a) / b, v = (y - c) / d of raster (x, y), and the depth origin.
    bool mRadialTaps = false;
    double mRadialOrigin = 0.0;
    double mRadialRaster[4] = {0, 1, 0, 1}; // a, b, c, d
    double radialU(double x) const { return (x - mRadialRaster[0]) / mRadialRaster[1]; }
    double radialV(double y) const { return (y - mRadialRaster[2]) / mRadialRaster[3]; }
    static double square(double t) { return t * t; }
    std::array<Vec3, 6> mCubeAxes{};                     // and each face's viewing axis
    std::vector<std::uint8_t> mEmptyTile; // per tile: 1 if stored as offset 0
    std::uint64_t mId;
    std::size_t mDecodedBytes = 0;
    // Pixel -> (tile, pixel in tile): a shift and a mask for power-of-two tiles (the usual
    // case), else a division.
    int tileOf(int i, int size, int shift) const { return shift >= 0 ? i >> shift : i / size; }

    int mWidth, mHeight, mChannels, mTileWidth, mTileHeight, mTilesX;
    int mTileShiftX = -1, mTileShiftY = -1; // log2 of the tile size, -1 if not a power of two
    Interpretation mInterpretation;
    PixelFilter mLookupFilter{FilterType::Triangle, 2.0};
    double mBakeFilterRadius = 1.0;
};

} // namespace dsm
