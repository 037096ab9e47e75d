#include "io/DeepShadowMap.h"

#include "core/Error.h"
#include "core/LightProjection.h"
#include "io/MipMap.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <sstream>
#include <vector>

namespace dsm {

namespace {

std::atomic<std::uint64_t> gNextMapId{1};

// Footprints up to this many pixels a side keep their weights on the stack.
constexpr int STACK_FOOTPRINT = 64;

// Footprints of up to this many pixels (8x8) take the prefetching path of lookupRaster.
constexpr int MAX_TAPS = 64;

// One pixel of a footprint between the passes of lookupRaster. No member initialisers: an
// array of 64 is declared per lookup, and only the entries used are written.
struct Tap
{
    const float* depths;
    const float* values;
    std::uint32_t count;
    double depth; // where the pixel is read (a cube map's face: its own depth on the sphere)
    int cursor; // the pixel's cursor slot in the context; -1: lit (outside, or an empty tile)
    std::int64_t key;
    double weight;
};

} // namespace

namespace {

std::shared_ptr<TileSource> openImage(const std::string& path, const std::string& selector,
                                      const std::vector<DtexImageEntry>& images)
{
    if (images.size() == 1 && images[0].offset == 0 && images[0].name.empty()) {
        // A single-image file (or a broken one: its own checks say what is wrong first).
        auto source = std::make_shared<TileSource>(path);
        findDtexImage(images, selector, path);
        return source;
    }
    return std::make_shared<TileSource>(path, &images[findDtexImage(images, selector, path)]);
}

// The centre of projection of a perspective map (where its rows x, y and w of the world to
// homogeneous raster transform all vanish), and the map's viewing axis (where w grows).
// @return false when the map is not perspective
bool perspectiveCentre(const Matrix4& worldToLight, const Matrix4& lightToRaster, Vec3& centre, Vec3& axis)
{
    const Matrix4 m = lightToRaster * worldToLight;
    const auto& r = m.m;
    const int rows[3] = {0, 1, 3};
    double a[3][3], b[3];
    for (int k = 0; k < 3; ++k) {
        for (int c = 0; c < 3; ++c) {
            a[k][c] = r[rows[k]][c];
        }
        b[k] = -r[rows[k]][3];
    }
    auto det3 = [](const double x[3][3]) {
        return x[0][0] * (x[1][1] * x[2][2] - x[1][2] * x[2][1]) - x[0][1] * (x[1][0] * x[2][2] - x[1][2] * x[2][0]) +
               x[0][2] * (x[1][0] * x[2][1] - x[1][1] * x[2][0]);
    };
    const double det = det3(a);
    if (!(std::abs(det) > 0.0) || !std::isfinite(det)) {
        return false;
    }
    double solution[3];
    for (int c = 0; c < 3; ++c) {
        double x[3][3];
        for (int k = 0; k < 3; ++k) {
            for (int cc = 0; cc < 3; ++cc) {
                x[k][cc] = cc == c ? b[k] : a[k][cc];
            }
        }
        solution[c] = det3(x) / det;
    }
    centre = Vec3(solution[0], solution[1], solution[2]);
    axis = Vec3(r[3][0], r[3][1], r[3][2]);
    const double len = length(axis);
    if (!(len > 0.0) || !std::isfinite(len) || !std::isfinite(length(centre))) {
        return false;
    }
    axis = axis * (1.0 / len);
    return true;
}

} // namespace

DeepShadowMap::DeepShadowMap(const std::string& path, const DeepShadowMapOptions& options)
    : DeepShadowMap(path, options, readDtexImages(path))
{
}

DeepShadowMap::DeepShadowMap(const std::string& path, const DeepShadowMapOptions& options,
                             const std::vector<DtexImageEntry>& images)
    : mSource(openImage(path, options.image, images)), mId(gNextMapId++)
{
    const DtexHeader& h = mSource->header();
    for (int t = 0; t < mSource->tileCount(); ++t) {
        const TileTableEntry& e = mSource->entry(t);
        if (!e.empty()) {
            const std::size_t tx = static_cast<std::size_t>(t) % h.tilesX, ty = static_cast<std::size_t>(t) / h.tilesX;
            const std::size_t w = std::min<std::size_t>(h.tileWidth, h.width - tx * h.tileWidth);
            const std::size_t ht = std::min<std::size_t>(h.tileHeight, h.height - ty * h.tileHeight);
            mDecodedBytes += DeepTile::byteSizeFor(w * ht, static_cast<std::size_t>(e.nodeCount), h.channels);
        }
    }
    std::size_t budget = options.cacheBytes;
    if (budget == DeepShadowMapOptions::AUTO_CACHE) {
        budget = std::max(TileCache::DEFAULT_BUDGET_BYTES,
                          std::min(mDecodedBytes, DeepShadowMapOptions::AUTO_CACHE_MAX_BYTES));
    }
    mCache = std::make_unique<TileCache>(mSource, budget);
    // A mip-mapped file (io/MipMap.h) opened at level 0: its levels come with it.
    if (options.image.empty() || options.image == "0" || options.image == mipLevelName(0)) {
        bool mipmapped = images.size() > 1;
        for (std::size_t k = 0; k < images.size() && mipmapped; ++k) {
            mipmapped = images[k].name == mipLevelName(static_cast<int>(k));
        }
        for (std::size_t k = 1; mipmapped && k < images.size(); ++k) {
            DeepShadowMapOptions level;
            level.image = mipLevelName(static_cast<int>(k));
            mLevels.push_back(std::unique_ptr<DeepShadowMap>(new DeepShadowMap(path, level, images)));
        }
    }
    // A point light's map opened without naming a face: its six faces come with it (this
    // map is also face +x, for the per-pixel calls).
    if (options.image.empty() && dsm::isCubeMap(images)) {
        for (int f = 0; f < CUBE_FACES; ++f) {
            DeepShadowMapOptions faceOptions;
            faceOptions.cacheBytes = options.cacheBytes;
            faceOptions.image = cubeFaceName(f);
            mFaces.push_back(std::unique_ptr<DeepShadowMap>(new DeepShadowMap(path, faceOptions, images)));
            DeepShadowMap& face = *mFaces.back();
            if (face.header().channels != h.channels) {
                DSM_THROW(FormatError, path << ": image \"" << cubeFaceName(f) << "\" of a point light's map has "
                                            << face.header().channels << " channels, face +x " << h.channels);
            }
            const auto& m = face.lightToRaster().m;
            // A perspective face as cubeFaceLight makes them (raster x from camera x / z only,
            // y from y / z): its footprints can be read on the sphere (lookupRaster).
            face.mRadialTaps = m[0][0] != 0.0 && m[1][1] != 0.0 && m[0][1] == 0.0 && m[1][0] == 0.0 &&
                               m[3][0] == 0.0 && m[3][1] == 0.0 && m[3][2] == 1.0;
            face.mRadialOrigin = m[3][3];
            face.mRadialRaster[0] = m[0][2];
            face.mRadialRaster[1] = m[0][0];
            face.mRadialRaster[2] = m[1][2];
            face.mRadialRaster[3] = m[1][1];
            Vec3 centre;
            if (!perspectiveCentre(face.worldToLight(), face.lightToRaster(), centre,
                                   mCubeAxes[static_cast<std::size_t>(f)])) {
                DSM_THROW(FormatError, path << ": image \"" << cubeFaceName(f)
                                            << "\" of a point light's map is not a perspective projection");
            }
            if (f == 0) {
                mCubeCentre = centre;
            }
        }
    }
    mWidth = static_cast<int>(h.width);
    mHeight = static_cast<int>(h.height);
    mChannels = h.channels;
    mTileWidth = static_cast<int>(h.tileWidth);
    mTileHeight = static_cast<int>(h.tileHeight);
    mTilesX = static_cast<int>(h.tilesX);
    for (int shift = 0; shift < 31; ++shift) {
        mTileShiftX = (1 << shift) == mTileWidth ? shift : mTileShiftX;
        mTileShiftY = (1 << shift) == mTileHeight ? shift : mTileShiftY;
    }
    mInterpretation = h.interpretation;
    // What the bake recorded for readers ("type width"); maps without it keep the defaults.
    auto parseFilter = [](const std::string& text, PixelFilter& out) {
        std::istringstream in(text);
        std::string type;
        double width = 0;
        if (in >> type >> width) {
            try {
                out = PixelFilter::parse(type, width);
                return true;
            } catch (const ValueError&) {
            }
        }
        return false;
    };
    for (const auto& [key, value] : h.metadata) {
        PixelFilter f;
        if (key == "filter" && parseFilter(value, f)) {
            mBakeFilterRadius = f.radius();
        } else if (key == "lookup_filter" && parseFilter(value, f)) {
            mLookupFilter = f;
        }
    }
    mEmptyTile.resize(h.tileCount);
    for (std::uint32_t t = 0; t < h.tileCount; ++t) {
        mEmptyTile[t] = mSource->isEmpty(static_cast<int>(t)) ? 1 : 0;
    }
}

DeepShadowMap::~DeepShadowMap()
{
    LookupContext& context = threadContext();
    if (context.mMapId == mId) {
        context.reset();
    }
    // A cube map's lookups went through the thread context's face contexts.
    for (std::size_t f = 0; f < mFaces.size(); ++f) {
        std::unique_ptr<LookupContext>& face = context.mFaces[f];
        if (face && face->mMapId == mFaces[f]->mId) {
            face.reset();
        }
    }
}

LookupContext& DeepShadowMap::threadContext()
{
    static thread_local LookupContext context;
    return context;
}

void DeepShadowMap::bindContext(LookupContext& context) const
{
    if (context.mMapId != mId) {
        context.reset();
        context.mMapId = mId;
    }
    if (!context.mRetired.empty()) {
        context.mRetired.clear(); // no lookup is under way: nothing reads them any more
    }
}

int DeepShadowMap::cubeFaceOf(const Vec3& p) const
{
    if (mFaces.empty()) {
        return 0;
    }
    const Vec3 d = p - mCubeCentre;
    // Ties (an edge, a corner) go to the earlier face, as cubeFaceOf's: axes read from the
    // matrices are a few ulps off, so scores within 1e-12 of each other tie.
    const double tie = 1e-12 * std::max({std::abs(d.x), std::abs(d.y), std::abs(d.z)});
    int best = 0;
    double bestScore = -INFINITY;
    for (int f = 0; f < CUBE_FACES; ++f) {
        const double score = dot(mCubeAxes[static_cast<std::size_t>(f)], d);
        if (score > bestScore + tie) {
            best = f;
            bestScore = score;
        }
    }
    return best;
}

void DeepShadowMap::lookupCube(const Vec3& p, const LookupOptions& options, LookupContext& context, float* out) const
{
    const std::size_t f = static_cast<std::size_t>(cubeFaceOf(p));
    std::unique_ptr<LookupContext>& faceContext = context.mFaces[f];
    if (!faceContext) {
        faceContext = std::make_unique<LookupContext>();
    }
    const DeepShadowMap& face = *mFaces[f];
    const RasterPoint r = face.worldToRasterInImage(p);
    if (!r.valid) {
        std::fill(out, out + mChannels, 1.0f);
        return;
    }
    // The point is at least the overlap inside its face's image; a wider filter is narrowed
    // to its distance to the edge, which is continuous across the edge (both faces' images
    // reach equally far past it), so the narrowing leaves no seam.
    const double room = std::min({r.x, r.y, face.mWidth - r.x, face.mHeight - r.y});
    if (options.filter.radius() <= room) {
        face.lookupWorld(p, r, options, *faceContext, out);
        return;
    }
    LookupOptions narrowed = options;
    narrowed.filter = PixelFilter(options.filter.type(), std::max(1e-3, 2.0 * room), options.filter.gaussianAlpha());
    face.lookupWorld(p, r, narrowed, *faceContext, out);
}

RasterPoint DeepShadowMap::worldToRaster(const Vec3& p) const
{
    if (!mFaces.empty()) {
        const int f = cubeFaceOf(p);
        RasterPoint r = cubeFace(f).worldToRasterInImage(p);
        r.face = f;
        return r;
    }
    return worldToRasterInImage(p);
}

RasterPoint DeepShadowMap::worldToRasterInImage(const Vec3& p) const
{
    RasterPoint r;
    const Vec3 cam = worldToLight().transformPoint(p);
    const auto& m = lightToRaster().m;
    const double hx = m[0][0] * cam.x + m[0][1] * cam.y + m[0][2] * cam.z + m[0][3];
    const double hy = m[1][0] * cam.x + m[1][1] * cam.y + m[1][2] * cam.z + m[1][3];
    const double hw = m[3][0] * cam.x + m[3][1] * cam.y + m[3][2] * cam.z + m[3][3];
    r.depth = cam.z;
    // hw <= 0 is behind a perspective light: the projection would mirror it into the image.
    if (!(hw > 0.0) || !std::isfinite(cam.z)) {
        return r;
    }
    r.x = hx / hw;
    r.y = hy / hw;
    r.valid = std::isfinite(r.x) && std::isfinite(r.y);
    return r;
}

double DeepShadowMap::selfShadowBias(const Vec3& p, const Vec3* normal, const PixelFilter& lookupFilter) const
{
    if (!mFaces.empty()) {
        return cubeFace(cubeFaceOf(p)).selfShadowBias(p, normal, lookupFilter);
    }
    // Gradients of raster x, raster y and depth with respect to the world point, by central
    // differences (exact for a directional light's affine map, and to O(h^2) for a spot's).
    const RasterPoint r = worldToRasterInImage(p);
    if (!r.valid) {
        return 0.0;
    }
    const double scale = std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z), 1.0});
    const double h = std::max(1e-4 * (std::abs(r.depth) + 1e-3), 1e-9 * scale);
    Vec3 gx, gy, gz;
    for (int a = 0; a < 3; ++a) {
        const Vec3 e(a == 0 ? h : 0.0, a == 1 ? h : 0.0, a == 2 ? h : 0.0);
        const RasterPoint hi = worldToRasterInImage(p + e), lo = worldToRasterInImage(p - e);
        if (!hi.valid || !lo.valid) {
            return 0.0;
        }
        const double dx = (hi.x - lo.x) / (2 * h), dy = (hi.y - lo.y) / (2 * h), dz = (hi.depth - lo.depth) / (2 * h);
        (a == 0 ? gx.x : a == 1 ? gx.y : gx.z) = dx;
        (a == 0 ? gy.x : a == 1 ? gy.y : gy.z) = dy;
        (a == 0 ? gz.x : a == 1 ? gz.y : gz.z) = dz;
    }
    const double reach = mBakeFilterRadius + lookupFilter.radius(); // pixels the step spreads over
    // Depth per raster pixel of a surface at 45 degrees: the pixel's world size, in depth.
    const double perPixel = length(gz) / std::max(length(gx), length(gy));
    double slope = 1.0; // |dz/dx| + |dz/dy| in units of perPixel
    if (normal && dot(*normal, *normal) > 0.0) {
        // On the tangent plane (n . v = 0) a raster offset (dx, dy) moves depth by
        // a dx + b dy, where gz = a gx + b gy + c n: solve the 3x3 system by Cramer's rule.
        const Vec3 n = normalize(*normal);
        const double det = dot(gx, cross(gy, n));
        double a = dot(gz, cross(gy, n)), b = dot(gx, cross(gz, n));
        if (mRadialTaps && std::abs(det) > 0.0) {
            // A cube map's footprint is read on the sphere through the point (lookupRaster):
            // what matters is the surface's depth off the sphere's, whose depth per pixel is
            // d(R / g)/dx = -z u / (g^2 du/dx), g = sqrt(1 + u^2 + v^2).
            const double u = radialU(r.x), v = radialV(r.y), g2 = 1.0 + u * u + v * v;
            const double camZ = r.depth + mRadialOrigin;
            a -= det * (-camZ * u / (g2 * mRadialRaster[1]));
            b -= det * (-camZ * v / (g2 * mRadialRaster[3]));
        }
        slope = std::abs(det) > 0.0 ? (std::abs(a) + std::abs(b)) / std::abs(det) / perPixel : INFINITY;
        slope = std::min(slope, 4.0);
    }
    const double ulps = 8.0 * std::abs(r.depth) * std::numeric_limits<float>::epsilon();
    return reach * slope * perPixel + ulps;
}

const DeepTile* DeepShadowMap::tileFor(int tileIndex, LookupContext& context) const
{
    const LookupContext::TileSlot& slot =
        context.mTiles[static_cast<std::size_t>(tileIndex) & (LookupContext::TILE_SLOTS - 1)];
    if (slot.index == tileIndex) {
        return slot.tile; // the warm path: nothing shared is read or written
    }
    return fetchTile(tileIndex, context);
}

const DeepTile* DeepShadowMap::fetchTile(int tileIndex, LookupContext& context) const
{
    const std::uint64_t epoch = mCache->dropEpoch(); // read first: later drops show next time
    if (epoch != context.mSweptEpoch) {
        // Let go of the tiles the cache has dropped, so the context does not keep them alive.
        context.mSweptEpoch = epoch;
        for (std::size_t k = 0; k < LookupContext::TILE_SLOTS; ++k) {
            LookupContext::TileSlot& held = context.mTiles[k];
            if (held.index >= 0 && mCache->generation(held.index) != held.generation) {
                held = LookupContext::TileSlot();
                context.mRetired.push_back(std::move(context.mHeld[k]));
            }
        }
    }
    const std::size_t k = static_cast<std::size_t>(tileIndex) & (LookupContext::TILE_SLOTS - 1);
    std::uint32_t generation = 0;
    std::shared_ptr<const DeepTile> tile = mCache->tile(tileIndex, generation); // may throw: slot unchanged
    LookupContext::TileSlot& slot = context.mTiles[k];
    slot.index = tileIndex;
    slot.generation = generation;
    slot.tile = tile.get();
    if (context.mHeld[k]) {
        context.mRetired.push_back(std::move(context.mHeld[k])); // this lookup may still read it
    }
    context.mHeld[k] = std::move(tile);
    return slot.tile;
}

void DeepShadowMap::evaluatePixelInImage(int i, int j, double z, float* out, LookupContext& context) const
{
    const int tx = tileOf(i, mTileWidth, mTileShiftX);
    const int ty = tileOf(j, mTileHeight, mTileShiftY);
    const int tileIndex = ty * mTilesX + tx;
    if (mEmptyTile[static_cast<std::size_t>(tileIndex)]) {
        std::fill(out, out + mChannels, 1.0f);
        return;
    }
    const DeepTile* tile = tileFor(tileIndex, context);
    const PixelNodes nodes = tile->pixel(i - tx * mTileWidth, j - ty * mTileHeight);
    LookupContext::CursorSlot& slot = context.mCursors[static_cast<std::size_t>((i & 15) | ((j & 15) << 4))];
    const std::int64_t key = static_cast<std::int64_t>(j) * mWidth + i;
    if (slot.pixel != key) {
        slot.pixel = key;
        slot.node = nodes.count / 2; // no history: start in the middle, i.e. plain bisection
    }
    // The values' cache line is fetched while the depths are searched, not after.
    __builtin_prefetch(nodes.values + static_cast<std::size_t>(slot.node) * static_cast<std::size_t>(mChannels));
    EvaluationCursor cursor;
    cursor.node = slot.node;
    evaluatePixel(nodes, z, out, cursor, mInterpretation);
    slot.node = static_cast<std::uint32_t>(cursor.node);
}

void DeepShadowMap::pixelVisibility(int i, int j, double z, float* out, LookupContext& context) const
{
    if (i < 0 || j < 0 || i >= mWidth || j >= mHeight) {
        std::fill(out, out + mChannels, 1.0f);
        return;
    }
    bindContext(context);
    evaluatePixelInImage(i, j, z, out, context);
}

float DeepShadowMap::pixelVisibility(int i, int j, double z) const
{
    float v[MAX_CHANNELS];
    pixelVisibility(i, j, z, v, threadContext());
    return mChannels == 1 ? v[0] : (v[0] + v[1] + v[2]) / 3.0f;
}

void DeepShadowMap::lookupRaster(double x, double y, double depth, const LookupOptions& options, LookupContext& context,
                                 float* out) const
{
    const PixelFilter& filter = options.filter;
    const double r = filter.radius();
    // Entirely outside the image (or NaN): lit. This also keeps the casts below in range.
    if (!(x > -r - 1.0 && x < mWidth + r + 1.0 && y > -r - 1.0 && y < mHeight + r + 1.0)) {
        std::fill(out, out + mChannels, 1.0f);
        return;
    }
    bindContext(context);
    const double z = depth - options.bias;
    // Pixels whose centres (i + 0.5, j + 0.5) lie within [x - r, x + r] x [y - r, y + r].
    const int i0 = static_cast<int>(std::ceil(x - r - 0.5));
    const int i1 = static_cast<int>(std::floor(x + r - 0.5));
    const int j0 = static_cast<int>(std::ceil(y - r - 0.5));
    const int j1 = static_cast<int>(std::floor(y + r - 0.5));
    const int nx = std::max(0, i1 - i0 + 1);
    const int ny = std::max(0, j1 - j0 + 1);
    double stackX[STACK_FOOTPRINT], stackY[STACK_FOOTPRINT];
    std::vector<double> heapX, heapY;
    double* wx = stackX;
    double* wy = stackY;
    if (nx > STACK_FOOTPRINT || ny > STACK_FOOTPRINT) {
        heapX.resize(static_cast<std::size_t>(nx));
        heapY.resize(static_cast<std::size_t>(ny));
        wx = heapX.data();
        wy = heapY.data();
    }
    for (int k = 0; k < nx; ++k) {
        wx[k] = filter.weight1d(i0 + k + 0.5 - x);
    }
    for (int k = 0; k < ny; ++k) {
        wy[k] = filter.weight1d(j0 + k + 0.5 - y);
    }
    // A cube map's face reads each pixel of a footprint at the depth where that pixel's ray
    // meets the sphere around the light through the point, not at the face's depth plane:
    // the sphere is the same for the two faces at an edge, so wide filters leave no seam.
    double radial = 0.0;
    if (mRadialTaps) {
        radial = (depth + mRadialOrigin) * std::sqrt(1.0 + square(radialU(x)) + square(radialV(y)));
    }
    auto depthAt = [&](int i, int j) {
        return radial / std::sqrt(1.0 + square(radialU(i + 0.5)) + square(radialV(j + 0.5))) - mRadialOrigin -
               options.bias;
    };
    double sum[MAX_CHANNELS] = {0.0, 0.0, 0.0};
    double weightSum = 0.0;
    float v[MAX_CHANNELS];
    if (nx == 1 && ny == 1 && wx[0] * wy[0] != 0.0) {
        // One pixel (a point lookup): the same arithmetic as the general sum below.
        const double w = wx[0] * wy[0];
        if (j0 >= 0 && j0 < mHeight && i0 >= 0 && i0 < mWidth) {
            evaluatePixelInImage(i0, j0, z, v, context);
            for (int c = 0; c < mChannels; ++c) {
                out[c] = static_cast<float>(std::clamp((w * v[c]) / w, 0.0, 1.0));
            }
        } else {
            std::fill(out, out + mChannels, 1.0f); // (w / w, and never above 1)
        }
        return;
    }
    if (nx * ny <= MAX_TAPS) {
        // Three passes, so that the memory misses of a footprint's pixels overlap instead of
        // queueing: (1) find each pixel's nodes (the pixel index loads, independent of each
        // other), (2) prefetch the depths and values where each search will start, (3)
        // evaluate and sum, in the same order as the plain loop below (the same result).
        Tap taps[MAX_TAPS];
        int count = 0;
        for (int b = 0; b < ny; ++b) {
            if (wy[b] == 0.0) {
                continue;
            }
            const int j = j0 + b;
            const bool rowInside = j >= 0 && j < mHeight;
            const int ty = rowInside ? tileOf(j, mTileHeight, mTileShiftY) : 0;
            for (int a = 0; a < nx; ++a) {
                const double w = wx[a] * wy[b];
                if (w == 0.0) {
                    continue;
                }
                const int i = i0 + a;
                Tap& tap = taps[count++];
                tap.weight = w;
                tap.depth = mRadialTaps ? depthAt(i, j) : z;
                tap.cursor = -1; // lit: outside the image or an empty tile
                if (rowInside && i >= 0 && i < mWidth) {
                    const int tx = tileOf(i, mTileWidth, mTileShiftX);
                    const int tileIndex = ty * mTilesX + tx;
                    if (!mEmptyTile[static_cast<std::size_t>(tileIndex)]) {
                        const PixelNodes nodes =
                            tileFor(tileIndex, context)->pixel(i - tx * mTileWidth, j - ty * mTileHeight);
                        tap.depths = nodes.depths;
                        tap.values = nodes.values;
                        tap.count = nodes.count;
                        tap.cursor = (i & 15) | ((j & 15) << 4);
                        tap.key = static_cast<std::int64_t>(j) * mWidth + i;
                    }
                }
            }
        }
        // A footprint of at most 8x8 pixels never maps two pixels to one cursor slot (16x16).
        for (int t = 0; t < count; ++t) {
            Tap& tap = taps[t];
            if (tap.cursor < 0) {
                continue;
            }
            LookupContext::CursorSlot& slot = context.mCursors[static_cast<std::size_t>(tap.cursor)];
            if (slot.pixel != tap.key) {
                slot.pixel = tap.key;
                slot.node = tap.count / 2; // no history: start in the middle, i.e. plain bisection
            }
            __builtin_prefetch(tap.depths + slot.node);
            __builtin_prefetch(tap.values + static_cast<std::size_t>(slot.node) * static_cast<std::size_t>(mChannels));
        }
        for (int t = 0; t < count; ++t) {
            const Tap& tap = taps[t];
            weightSum += tap.weight;
            if (tap.cursor >= 0) {
                LookupContext::CursorSlot& slot = context.mCursors[static_cast<std::size_t>(tap.cursor)];
                EvaluationCursor cursor;
                cursor.node = slot.node;
                evaluateNodes(tap.depths, tap.values, tap.count, mChannels, tap.depth, v, cursor, mInterpretation);
                slot.node = static_cast<std::uint32_t>(cursor.node);
                for (int c = 0; c < mChannels; ++c) {
                    sum[c] += tap.weight * v[c];
                }
            } else {
                for (int c = 0; c < mChannels; ++c) {
                    sum[c] += tap.weight;
                }
            }
        }
    } else {
        for (int b = 0; b < ny; ++b) {
            if (wy[b] == 0.0) {
                continue;
            }
            const int j = j0 + b;
            const bool rowInside = j >= 0 && j < mHeight;
            for (int a = 0; a < nx; ++a) {
                const double w = wx[a] * wy[b];
                if (w == 0.0) {
                    continue;
                }
                const int i = i0 + a;
                weightSum += w;
                if (rowInside && i >= 0 && i < mWidth) {
                    evaluatePixelInImage(i, j, mRadialTaps ? depthAt(i, j) : z, v, context);
                    for (int c = 0; c < mChannels; ++c) {
                        sum[c] += w * v[c];
                    }
                } else {
                    for (int c = 0; c < mChannels; ++c) {
                        sum[c] += w;
                    }
                }
            }
        }
    }
    if (weightSum > 0.0) {
        for (int c = 0; c < mChannels; ++c) {
            out[c] = static_cast<float>(std::clamp(sum[c] / weightSum, 0.0, 1.0)); // no -1e-18 noise
        }
        return;
    }
    // A footprint that catches no pixel centre with non-zero weight (a narrow tent exactly
    // between centres): fall back to the pixel containing the point.
    pixelVisibility(static_cast<int>(std::floor(x)), static_cast<int>(std::floor(y)), z, out, context);
}

void DeepShadowMap::lookupWorld(const Vec3& worldPoint, const RasterPoint& rp, const LookupOptions& options,
                                LookupContext& context, float* out) const
{
    if (options.footprint > 0.0 && !mLevels.empty()) {
        // The footprint in this map's pixels, across the light's x axis at the point.
        const auto& m = worldToLight().m;
        const Vec3 across = normalize(Vec3(m[0][0], m[0][1], m[0][2]));
        const RasterPoint side = worldToRasterInImage(worldPoint + across * options.footprint);
        const double pixels = side.valid ? std::hypot(side.x - rp.x, side.y - rp.y) : 0.0;
        // Level L's filter covers 2^L times the base pixels: the level whose filter fits.
        const double level =
            std::min(double(mLevels.size()), std::log2(pixels / std::max(0.5, options.filter.radius())));
        if (level > 0.0) {
            LookupOptions plain = options;
            plain.footprint = 0.0;
            const int below = static_cast<int>(std::floor(level));
            const double above = level - below;
            float lower[MAX_CHANNELS], upper[MAX_CHANNELS] = {};
            auto levelLookup = [&](int l, float* v) {
                if (l == 0) {
                    lookupWorld(worldPoint, rp, plain, context, v);
                    return;
                }
                if (context.mLevels.size() < mLevels.size()) {
                    context.mLevels.resize(mLevels.size());
                }
                std::unique_ptr<LookupContext>& c = context.mLevels[static_cast<std::size_t>(l - 1)];
                if (!c) {
                    c = std::make_unique<LookupContext>();
                }
                const DeepShadowMap& map = *mLevels[static_cast<std::size_t>(l - 1)];
                map.lookupWorld(worldPoint, map.worldToRasterInImage(worldPoint), plain, *c, v);
            };
            levelLookup(below, lower);
            if (above > 0.0) {
                levelLookup(below + 1, upper);
            }
            for (int c = 0; c < mChannels; ++c) {
                out[c] = static_cast<float>((1.0 - above) * lower[c] + above * upper[c]);
            }
            return;
        }
    }
    if (!options.autoBias) {
        lookupRaster(rp.x, rp.y, rp.depth, options, context, out);
        return;
    }
    LookupOptions biased = options;
    biased.bias = selfShadowBias(worldPoint, &options.normal, options.filter);
    lookupRaster(rp.x, rp.y, rp.depth, biased, context, out);
}

void DeepShadowMap::lookupWorldPoint(const Vec3& worldPoint, const LookupOptions& options, LookupContext& context,
                                     float* out) const
{
    const RasterPoint rp = worldToRasterInImage(worldPoint);
    if (!rp.valid) {
        std::fill(out, out + mChannels, 1.0f);
        return;
    }
    lookupWorld(worldPoint, rp, options, context, out);
}

float DeepShadowMap::visibility(const Vec3& worldPoint, const LookupOptions& options, LookupContext& context) const
{
    float v[MAX_CHANNELS];
    if (mFaces.empty()) {
        lookupWorldPoint(worldPoint, options, context, v);
    } else {
        lookupCube(worldPoint, options, context, v);
    }
    return mChannels == 1 ? v[0] : (v[0] + v[1] + v[2]) / 3.0f;
}

float DeepShadowMap::visibility(const Vec3& worldPoint, const LookupOptions& options) const
{
    return visibility(worldPoint, options, threadContext());
}

std::array<float, 3> DeepShadowMap::visibilityRgb(const Vec3& worldPoint, const LookupOptions& options,
                                                  LookupContext& context) const
{
    std::array<float, 3> rgb = {1.0f, 1.0f, 1.0f};
    if (mFaces.empty()) {
        lookupWorldPoint(worldPoint, options, context, rgb.data());
    } else {
        lookupCube(worldPoint, options, context, rgb.data());
    }
    if (mChannels == 1) {
        rgb[1] = rgb[2] = rgb[0];
    }
    return rgb;
}

std::array<float, 3> DeepShadowMap::visibilityRgb(const Vec3& worldPoint, const LookupOptions& options) const
{
    return visibilityRgb(worldPoint, options, threadContext());
}

DepthRange DeepShadowMap::depthRange(int i, int j) const
{
    if (i < 0 || j < 0 || i >= mWidth || j >= mHeight) {
        DSM_THROW(ValueError, path() << ": pixel (" << i << ", " << j << ") is outside the " << mWidth << "x" << mHeight
                                     << " map");
    }
    DepthRange range;
    const int tx = i / mTileWidth;
    const int ty = j / mTileHeight;
    const int tileIndex = ty * mTilesX + tx;
    if (mEmptyTile[static_cast<std::size_t>(tileIndex)]) {
        return range;
    }
    const std::shared_ptr<const DeepTile> tile = mCache->tile(tileIndex);
    const PixelNodes nodes = tile->pixel(i - tx * mTileWidth, j - ty * mTileHeight);
    if (nodes.count > 0) {
        range.nearest = nodes.depths[0];
        range.farthest = nodes.depths[nodes.count - 1];
    }
    return range;
}

VisibilityFunction DeepShadowMap::pixelFunction(int i, int j) const
{
    if (i < 0 || j < 0 || i >= mWidth || j >= mHeight) {
        DSM_THROW(ValueError, path() << ": pixel (" << i << ", " << j << ") is outside the " << mWidth << "x" << mHeight
                                     << " map");
    }
    const int tx = i / mTileWidth;
    const int ty = j / mTileHeight;
    const int tileIndex = ty * mTilesX + tx;
    if (mEmptyTile[static_cast<std::size_t>(tileIndex)]) {
        return VisibilityFunction(mChannels);
    }
    return mCache->tile(tileIndex)->function(i - tx * mTileWidth, j - ty * mTileHeight);
}

void DeepShadowMap::validateAllTiles() const
{
    for (int t = 0; t < mSource->tileCount(); ++t) {
        if (!mEmptyTile[static_cast<std::size_t>(t)]) {
            mSource->loadTile(t);
        }
    }
}

} // namespace dsm
