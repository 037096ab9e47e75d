#include "tune/Probes.h"

#include "render/Renderer.h"
#include "render/TracedLight.h"
#include "core/Error.h"
#include "core/ProductMerge.h"
#include "core/SceneBounds.h"
#include "core/SurfaceTransmittance.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

namespace dsm {

ErrorStats ErrorStats::of(std::vector<double> errors)
{
    ErrorStats s;
    if (errors.empty()) {
        return s;
    }
    double sum = 0.0;
    for (const double e : errors) {
        sum += e;
        s.max = std::max(s.max, e);
    }
    s.mean = sum / double(errors.size());
    // The nearest-rank 99th percentile: the smallest error at least 99% of the points reach.
    const std::size_t rank = static_cast<std::size_t>(std::ceil(0.99 * double(errors.size())));
    const std::size_t k = std::max<std::size_t>(rank, 1) - 1;
    std::nth_element(errors.begin(), errors.begin() + static_cast<std::ptrdiff_t>(k), errors.end());
    s.p99 = errors[k];
    return s;
}

namespace {

double largestDifference(const std::array<float, 3>& a, const float* b)
{
    double d = 0.0;
    for (int c = 0; c < 3; ++c) {
        d = std::max(d, std::abs(double(a[c]) - double(b[c])));
    }
    return d;
}

double grey(const TransmittanceFunction& f, std::size_t i)
{
    double sum = 0.0;
    for (int c = 0; c < f.channels(); ++c) {
        sum += f.value(i, c);
    }
    return sum / f.channels();
}

// Finds the probe points (makeProbes).
class ProbeMaker
{
public:
    // Probes inside the raster rectangles @a rects only (equally many in each, for rects of
    // one size), or anywhere in the map when there are none.
    ProbeMaker(const Scene& scene, const DeepShadowMap& reference, const PixelFilter& lookupFilter,
               std::uint32_t seed, double fineStep, std::vector<BakeSettings::Region> rects)
        : mScene(scene), mReference(reference), mTraced(scene, reference.width(), reference.height()), mRng(seed),
          mRects(std::move(rects))
    {
        if (mRects.empty()) {
            mRects.push_back({0, 0, reference.width(), reference.height()});
        }
        mLookup.filter = lookupFilter;
        if (scene.surfaces) {
            mTracer = scene.surfaces->makeSurfaceTracer();
            SurfaceTraceSettings camera;
            camera.receivers = true; // the camera sees the receivers the map leaves out
            mCameraTracer = scene.surfaces->makeSurfaceTracer(camera);
        }
        if (scene.volumes) {
            mMarcher = scene.volumes->makeMarcher(fineStep);
        }
        mClip = rayStartBounds(scene.surfaces.get(), scene.volumes.get(), mClipLo, mClipHi);
    }

    // @a cameraWanted points the camera sees and up to @a lightWanted in the light's view
    // where the reference is partly shadowed, in tile order.
    std::vector<Probe> make(std::size_t cameraWanted, std::size_t lightWanted, std::size_t& cameraCount)
    {
        std::vector<Candidate> candidates;
        cameraPoints(cameraWanted, candidates);
        lightPoints(20 * lightWanted, candidates);
        const LightProjection& light = mTraced.light();
        const int tw = static_cast<int>(mReference.header().tileWidth);
        const int th = static_cast<int>(mReference.header().tileHeight);
        for (Candidate& c : candidates) {
            const auto r = light.project(c.point);
            c.inside = false;
            for (const BakeSettings::Region& rect : mRects) {
                c.inside = c.inside || (r.valid && r.x >= rect.x0 && r.y >= rect.y0 && r.x < rect.x1 && r.y < rect.y1);
            }
            const std::uint64_t row = static_cast<std::uint64_t>(r.y) / th, column = static_cast<std::uint64_t>(r.x) / tw;
            c.tile = c.inside ? row << 32 | column : 0;
        }
        std::stable_sort(candidates.begin(), candidates.end(),
                         [](const Candidate& a, const Candidate& b) { return a.tile < b.tile; });
        for (Candidate& c : candidates) {
            if (c.inside) {
                c.reference = mReference.visibilityRgb(c.point, mLookup, mContext);
            }
        }
        // The first lightWanted partly shadowed light points in the order they were drawn.
        std::vector<Candidate*> partial;
        for (Candidate& c : candidates) {
            const double v = (c.reference[0] + c.reference[1] + c.reference[2]) / 3.0;
            if (c.inside && !c.fromCamera && v >= 0.01 && v <= 0.99) {
                partial.push_back(&c);
            }
        }
        std::sort(partial.begin(), partial.end(),
                  [](const Candidate* a, const Candidate* b) { return a->order < b->order; });
        for (std::size_t i = 0; i < partial.size() && i < lightWanted; ++i) {
            partial[i]->keep = true;
        }
        std::vector<Probe> probes;
        cameraCount = 0;
        for (Candidate& c : candidates) {
            if (!(c.inside && (c.fromCamera || c.keep))) {
                continue;
            }
            Probe p;
            p.point = c.point;
            p.fromCamera = c.fromCamera;
            p.reference = c.reference;
            const auto r = light.project(c.point);
            mTraced.visibility(r.x, r.y, r.depth, 0.0, mTracer.get(), mMarcher.get(), mBuilder, mScratch, p.traced);
            cameraCount += c.fromCamera;
            probes.push_back(p);
        }
        return probes;
    }

private:
    struct Candidate
    {
        Vec3 point;
        bool fromCamera = false, inside = false, keep = false;
        std::size_t order = 0;
        std::uint64_t tile = 0;
        std::array<float, 3> reference{};
    };

    // Points the camera sees, drawn in proportion to what they add to its image: a depth
    // where the camera ray's transmittance crosses a uniform level between 1 and its end
    // value, on a surface (moved two map pixels towards the light, off the surface's own
    // step) or inside a volume.
    void cameraPoints(std::size_t wanted, std::vector<Candidate>& out)
    {
        if (!mScene.camera || wanted == 0) {
            return;
        }
        const PinholeCamera camera(*mScene.camera);
        std::uniform_real_distribution<double> unit(0.0, 1.0);
        std::vector<SurfaceHit> hits;
        std::size_t found = 0;
        for (std::size_t attempt = 0; attempt < 50 * wanted && found < wanted; ++attempt) {
            const Ray ray = camera.ray(unit(mRng) * camera.width, unit(mRng) * camera.height);
            TransmittanceFunction seen(3);
            if (mCameraTracer) {
                mCameraTracer->trace(&ray, 1, &hits);
                seen = surfaceTransmittance(hits, 3);
            }
            if (mMarcher) {
                mMarcher->march(ray, mBuilder);
                seen = multiply(seen, mBuilder.finish());
            }
            const double level = unit(mRng);
            if (seen.empty() || 1.0 - grey(seen, seen.size() - 1) < 1e-3) {
                continue; // the ray sees (almost) nothing
            }
            const double end = grey(seen, seen.size() - 1);
            const double u = end + (1.0 - end) * level;
            for (std::size_t i = 1; i < seen.size(); ++i) {
                const double g0 = grey(seen, i - 1), g1 = grey(seen, i);
                if (g1 > u) {
                    continue;
                }
                const double z0 = seen.depth(i - 1), z1 = seen.depth(i);
                Candidate c;
                c.fromCamera = true;
                c.order = out.size();
                if (z0 == z1) {
                    c.point = offTheSurface(ray.at(z1));
                } else {
                    const double f = g0 > g1 ? (g0 - u) / (g0 - g1) : 0.0;
                    c.point = ray.at(z0 + f * (z1 - z0));
                }
                out.push_back(c);
                ++found;
                break;
            }
        }
    }

    // Candidates in the light's view: uniform along random light rays through the scene's
    // bounds (make() keeps those the reference shows partly shadowed), but none within two
    // map pixels in depth of a surface the ray hits: there V is the surface's own step
    // spread over the filter footprint (self-shadowing, which renderers step over with a
    // bias), the band camera points are moved out of.
    void lightPoints(std::size_t count, std::vector<Candidate>& out)
    {
        const LightProjection& light = mTraced.light();
        std::uniform_real_distribution<double> unit(0.0, 1.0);
        std::vector<SurfaceHit> hits;
        for (std::size_t attempt = 0, found = 0; attempt < 10 * count && found < count; ++attempt) {
            const BakeSettings::Region& rect = mRects[attempt % mRects.size()];
            Ray ray = light.ray(rect.x0 + unit(mRng) * (rect.x1 - rect.x0), rect.y0 + unit(mRng) * (rect.y1 - rect.y0));
            if (mClip && !ray.clipToBox(mClipLo, mClipHi)) {
                continue;
            }
            if (!(ray.tMax > ray.tMin) || !std::isfinite(ray.tMax - ray.tMin)) {
                continue;
            }
            Candidate c;
            const double t = ray.tMin + unit(mRng) * (ray.tMax - ray.tMin);
            c.point = ray.at(t);
            if (mTracer && onSurfaceStep(ray, t, hits)) {
                continue;
            }
            c.order = out.size();
            out.push_back(c);
            ++found;
        }
    }

    // Whether the point at t on the light ray lies within two map pixels (world size at its
    // depth) of one of the ray's surface hits, in depth.
    bool onSurfaceStep(const Ray& ray, double t, std::vector<SurfaceHit>& hits)
    {
        mTracer->trace(&ray, 1, &hits);
        if (hits.empty()) {
            return false;
        }
        const Vec3 p = ray.at(t);
        const double band = 2.0 * pixelSize(p) * ray.depthScale;
        const double depth = ray.depth(t);
        for (const SurfaceHit& h : hits) {
            if (std::abs(double(h.z) - depth) <= band) {
                return true;
            }
        }
        return false;
    }

    // A map pixel's world size at p's depth.
    double pixelSize(const Vec3& p) const
    {
        const LightProjection& light = mTraced.light();
        const auto r = light.project(p);
        if (!r.valid) {
            return 0.0;
        }
        const Ray a = light.ray(r.x, r.y), b = light.ray(r.x + 1.0, r.y);
        return length(a.at(a.tAtDepth(r.depth)) - b.at(b.tAtDepth(r.depth)));
    }

    Vec3 offTheSurface(const Vec3& p) const
    {
        const LightProjection& light = mTraced.light();
        const auto r = light.project(p);
        if (!r.valid) {
            return p;
        }
        return p - normalize(light.ray(r.x, r.y).direction) * (2.0 * pixelSize(p));
    }

    const Scene& mScene;
    const DeepShadowMap& mReference;
    TracedLight mTraced;
    std::mt19937_64 mRng;
    LookupOptions mLookup;
    LookupContext mContext;
    std::unique_ptr<SurfaceTracer> mTracer;       // light rays: the shadow casters
    std::unique_ptr<SurfaceTracer> mCameraTracer; // camera rays: receivers too
    std::unique_ptr<VolumeMarcher> mMarcher;
    VolumeTransmittanceBuilder mBuilder{3};
    TransmittanceFunction mScratch{3};
    std::vector<BakeSettings::Region> mRects;
    Vec3 mClipLo, mClipHi;
    bool mClip = false;
};

} // namespace

std::vector<Probe> makeProbes(const Scene& scene, const DeepShadowMap& reference, const ProbeRequest& request,
                              std::size_t& cameraCount)
{
    ProbeMaker maker(scene, reference, request.lookupFilter, request.seed, request.fineStep, request.rects);
    return maker.make(request.cameraWanted, request.lightWanted, cameraCount);
}

std::vector<std::array<float, 3>> lookUp(const DeepShadowMap& map, const std::vector<Probe>& probes,
                                         const LookupOptions& lookup, double* nsPerLookup)
{
    LookupContext context;
    std::vector<std::array<float, 3>> values(probes.size());
    for (std::size_t i = 0; i < probes.size(); ++i) {
        values[i] = map.visibilityRgb(probes[i].point, lookup, context);
    }
    if (nsPerLookup && !probes.empty()) {
        // Warm: the pass above loaded the tiles. Passes until 50 ms have gone by.
        const auto start = std::chrono::steady_clock::now();
        std::size_t passes = 0;
        double seconds = 0.0;
        float sink = 0.0f;
        do {
            for (const Probe& p : probes) {
                sink += map.visibilityRgb(p.point, lookup, context)[0];
            }
            ++passes;
            seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        } while (seconds < 0.05);
        *nsPerLookup = 1e9 * seconds / double(passes * probes.size());
        volatile float keep = sink; // the lookups are not dead code
        (void)keep;
    }
    return values;
}

ErrorStats errorsAgainst(const std::vector<std::array<float, 3>>& values, const std::vector<Probe>& probes,
                         bool againstTraced)
{
    std::vector<double> e(values.size());
    for (std::size_t i = 0; i < values.size(); ++i) {
        e[i] = largestDifference(values[i], againstTraced ? probes[i].traced : probes[i].reference.data());
    }
    return ErrorStats::of(std::move(e));
}

ErrorStats errorsBetween(const std::vector<std::array<float, 3>>& a, const std::vector<std::array<float, 3>>& b)
{
    if (a.size() != b.size()) {
        DSM_THROW(ValueError, "errorsBetween: " << a.size() << " values against " << b.size());
    }
    std::vector<double> e(a.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
        e[i] = largestDifference(a[i], b[i].data());
    }
    return ErrorStats::of(std::move(e));
}

} // namespace dsm
