#include "render/Renderer.h"

#include "render/TracedLight.h"
#include "core/Error.h"
#include "core/Threads.h"
#include "io/TemporaryFile.h"
#include "core/ProductMerge.h"

#include <ImfRgbaFile.h>
#include <png.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <thread>
#include <unistd.h>

namespace dsm {

PinholeCamera::PinholeCamera(const CameraDesc& d)
    : from(d.from), tanHalf(std::tan(0.5 * d.fov * 3.14159265358979323846 / 180.0)),
      aspect(double(d.width) / d.height), width(d.width), height(d.height)
{
    forward = normalize(d.to - d.from);
    right = cross(forward, d.up);
    if (!(length(right) > 1e-12)) {
        DSM_THROW(SceneError, "the camera's up vector " << d.up << " is parallel to its view direction");
    }
    right = normalize(right);
    up = cross(right, forward);
}

Ray PinholeCamera::ray(double x, double y) const
{
    // fov spans the shorter side, as a spot light's (and RenderMan's and pbrt's).
    const double su = aspect >= 1.0 ? aspect : 1.0, sv = aspect >= 1.0 ? 1.0 : 1.0 / aspect;
    const double u = (2.0 * x / width - 1.0) * tanHalf * su;
    const double v = (1.0 - 2.0 * y / height) * tanHalf * sv;
    Ray r;
    r.origin = from;
    r.direction = normalize(forward + right * u + up * v);
    r.tMin = 1e-4;
    r.tMax = 1e6;
    return r;
}

namespace {

constexpr double SURFACE_ALBEDO = 0.8;
constexpr double VOLUME_ALBEDO = 0.8;
constexpr double AMBIENT = 0.06;
const double BACKGROUND[3] = {0.03, 0.035, 0.045};

// One thread's state: its own tracers, marchers and lookup context.
struct RenderWorker
{
    std::unique_ptr<SurfaceTracer> tracer;      // camera rays: every surface, receivers too
    std::unique_ptr<SurfaceTracer> lightTracer; // traced shadows: the shadow casters, as the map
    std::unique_ptr<VolumeMarcher> marcher;
    VolumeTransmittanceBuilder builder{3};
    LookupContext context;
    std::vector<SurfaceHit> hits[SurfaceHitTracer::PACKET_SIZE];
    std::vector<Vec3> normals[SurfaceHitTracer::PACKET_SIZE];
    TransmittanceFunction shadow{3}; // the traced shadow ray's; never the camera's hits
    std::uint64_t shadingPoints = 0;
};

class Renderer
{
public:
    Renderer(const Scene& scene, const DeepShadowMap* map, const RenderSettings& settings)
        : mScene(scene), mMap(map), mSettings(settings), mCamera(*scene.camera),
          mTraced(scene, map ? map->width() : scene.settings.width, map ? map->height() : scene.settings.height)
    {
        // Half a pixel's spacing at unit distance (PinholeCamera::ray: the fov spans the shorter side).
        mPixelRadiusPerDistance = mCamera.tanHalf / std::min(mCamera.width, mCamera.height);
    }

    // The light reaching world point p, per channel, and the unit direction towards it.
    // @a normal: the surface's at p, for the self-shadowing bias; null inside a volume, which
    // has no surface to shadow itself (no bias there unless one was given).
    void light(const Vec3& p, const Vec3* normal, RenderWorker& w, double* out, Vec3& towardsLight) const
    {
        ++w.shadingPoints;
        const LightDesc& d = mScene.light;
        towardsLight = d.type == LightType::Directional ? normalize(d.from - d.to) : normalize(d.from - p);
        // The map's own matrices decide where it covers; the scene's light when tracing.
        // A point light's map and traced light are in the face the point falls in.
        double rx, ry, depth;
        bool valid;
        int width, height, face;
        if (mSettings.shadows == ShadowMode::Dsm) {
            const RasterPoint r = mMap->worldToRaster(p);
            rx = r.x, ry = r.y, depth = r.depth, valid = r.valid, face = r.face;
            width = mMap->cubeFace(face).width(), height = mMap->cubeFace(face).height();
        } else {
            face = mTraced.faceOf(p);
            const LightProjection& lp = mTraced.light(face);
            const auto r = lp.project(p);
            rx = r.x, ry = r.y, depth = r.depth, valid = r.valid;
            width = lp.width(), height = lp.height();
        }
        const bool inside = valid && rx >= 0 && ry >= 0 && rx < width && ry < height;
        if (d.type == LightType::Spot && !inside) {
            std::fill(out, out + 3, 0.0); // outside the spot's cone
            return;
        }
        if (!inside) {
            std::fill(out, out + 3, 1.0); // beyond a directional light's window: unshadowed
            return;
        }
        if (mSettings.shadows == ShadowMode::Dsm) {
            LookupOptions lookup = mSettings.lookup;
            if (mSettings.mipFootprints && mMap->mipLevels() > 0) {
                lookup.footprint = mPixelRadiusPerDistance * length(p - mCamera.from);
            }
            if (lookup.autoBias) {
                if (normal) {
                    lookup.normal = *normal;
                } else {
                    lookup.autoBias = false;
                    lookup.bias = 0.0;
                }
            }
            const auto v = mMap->visibilityRgb(p, lookup, w.context);
            for (int c = 0; c < 3; ++c) {
                out[c] = v[c];
            }
            return;
        }
        float v[3];
        mTraced.visibility(rx, ry, depth, mSettings.raytraceBias, w.lightTracer.get(), w.marcher.get(), w.builder, w.shadow,
                           v, face);
        for (int c = 0; c < 3; ++c) {
            out[c] = v[c];
        }
    }

    void renderRow(int y, RenderWorker& w, float* row) const
    {
        const int width = mCamera.width;
        for (int x0 = 0; x0 < width; x0 += SurfaceHitTracer::PACKET_SIZE) {
            const int count = std::min(SurfaceHitTracer::PACKET_SIZE, width - x0);
            Ray rays[SurfaceHitTracer::PACKET_SIZE];
            for (int k = 0; k < count; ++k) {
                rays[k] = mCamera.ray(x0 + k + 0.5, y + 0.5);
            }
            if (w.tracer) {
                w.tracer->traceWithNormals(rays, count, w.hits, w.normals);
            }
            for (int k = 0; k < count; ++k) {
                shade(rays[k], w, k, row + 3 * (x0 + k));
            }
        }
    }

private:
    // Front-to-back compositing along one camera ray, from its transmittance function: a
    // step is a surface (it removes T_before * opacity, which is what it reflects), a sloped
    // segment is volume (it scatters T_i - T_i+1 of the light, exactly, for any extinction).
    void shade(const Ray& ray, RenderWorker& w, int lane, float* out) const
    {
        TransmittanceFunction camera(3);
        if (w.tracer) {
            camera = surfaceTransmittance(w.hits[lane], 3);
        }
        if (w.marcher) {
            w.marcher->march(ray, w.builder);
            camera = multiply(camera, w.builder.finish());
        }
        const std::vector<SurfaceHit>& hits = w.hits[lane];
        const std::vector<Vec3>& normals = w.normals[lane];
        double color[3] = {0, 0, 0};
        std::size_t h = 0;
        double lightRgb[3];
        Vec3 towards;
        for (std::size_t i = 0; i + 1 < camera.size(); ++i) {
            const double z0 = camera.depth(i), z1 = camera.depth(i + 1);
            double drop[3];
            bool any = false;
            for (int c = 0; c < 3; ++c) {
                drop[c] = double(camera.value(i, c)) - camera.value(i + 1, c);
                any = any || drop[c] > 1e-6;
            }
            if (!any) {
                continue;
            }
            if (z0 == z1) { // a surface
                while (h + 1 < hits.size() && hits[h].z < camera.depth(i)) {
                    ++h;
                }
                const Vec3 p = ray.at(z0);
                const Vec3* normal = h < normals.size() ? &normals[h] : nullptr;
                const Vec3 none(0, 0, 0); // a surface without a normal: the map's 45-degree bias
                light(p, normal ? normal : &none, w, lightRgb, towards);
                const double cosine = normal ? std::abs(dot(*normal, towards)) : 1.0;
                for (int c = 0; c < 3; ++c) {
                    color[c] += drop[c] * SURFACE_ALBEDO * (AMBIENT + lightRgb[c] * cosine);
                }
            } else { // a volume segment, lit at its middle
                const Vec3 p = ray.at(0.5 * (z0 + z1));
                light(p, nullptr, w, lightRgb, towards);
                for (int c = 0; c < 3; ++c) {
                    color[c] += drop[c] * VOLUME_ALBEDO * (AMBIENT + lightRgb[c]);
                }
            }
        }
        for (int c = 0; c < 3; ++c) {
            const double rest = camera.empty() ? 1.0 : camera.value(camera.size() - 1, c);
            out[c] = static_cast<float>(color[c] + rest * BACKGROUND[c]);
        }
    }

    const Scene& mScene;
    const DeepShadowMap* mMap;
    const RenderSettings& mSettings;
    PinholeCamera mCamera;
    double mPixelRadiusPerDistance = 0; // a camera pixel's world radius at unit distance
    TracedLight mTraced; // the light's rays, for traced shadows
};

} // namespace

Image render(const Scene& scene, const DeepShadowMap* map, const RenderSettings& settings, RenderStats& stats)
{
    const auto start = std::chrono::steady_clock::now();
    if (!scene.camera) {
        DSM_THROW(SceneError, scene.path << ": the scene has no \"camera\"; add one to render it");
    }
    if (settings.shadows == ShadowMode::Dsm && !map) {
        DSM_THROW(ValueError, "rendering with deep shadow map lookups needs a map");
    }
    const Renderer renderer(scene, map, settings);
    Image image;
    image.width = scene.camera->width;
    image.height = scene.camera->height;
    image.rgb.assign(std::size_t(image.width) * image.height * 3, 0.0f);

    // Rows in one band per thread: neighbouring rows need the same map tiles at once.
    const int threads = threadsFor(settings.threads);
    BandedClaims rows(image.height, threads);
    std::atomic<int> nextWorker{0};
    std::mutex mutex;
    std::exception_ptr error;
    auto work = [&]() {
        try {
            RenderWorker w;
            if (scene.surfaces) {
                SurfaceTraceSettings camera;
                camera.receivers = true;
                w.tracer = scene.surfaces->makeSurfaceTracer(camera);
                w.lightTracer = scene.surfaces->makeSurfaceTracer();
            }
            if (scene.volumes) {
                w.marcher = scene.volumes->makeMarcher(settings.volumeStep);
            }
            const int worker = nextWorker++;
            while (true) {
                const int y = rows.claim(worker);
                if (y < 0) {
                    break;
                }
                renderer.renderRow(y, w, &image.rgb[std::size_t(y) * image.width * 3]);
            }
            std::lock_guard<std::mutex> lock(mutex);
            stats.shadingPoints += w.shadingPoints;
        } catch (...) {
            std::lock_guard<std::mutex> lock(mutex);
            if (!error) {
                error = std::current_exception();
            }
            rows.cancel();
        }
    };
    runOnThreads(threads, work);
    if (error) {
        std::rethrow_exception(error);
    }
    stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return image;
}

namespace {

void writePng(const Image& image, const std::string& path)
{
    std::vector<unsigned char> bytes(image.rgb.size());
    for (std::size_t i = 0; i < bytes.size(); ++i) {
        const double v = std::clamp(double(image.rgb[i]), 0.0, 1.0);
        const double srgb = v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
        bytes[i] = static_cast<unsigned char>(std::lround(srgb * 255.0));
    }
    png_image png{};
    png.version = PNG_IMAGE_VERSION;
    png.width = static_cast<png_uint_32>(image.width);
    png.height = static_cast<png_uint_32>(image.height);
    png.format = PNG_FORMAT_RGB;
    if (!png_image_write_to_file(&png, path.c_str(), 0, bytes.data(), 0, nullptr)) {
        DSM_THROW(IoError, "cannot write PNG '" << path << "': " << png.message);
    }
}

void writeExr(const Image& image, const std::string& path)
{
    std::vector<Imf::Rgba> pixels(std::size_t(image.width) * image.height);
    for (std::size_t i = 0; i < pixels.size(); ++i) {
        pixels[i] = Imf::Rgba(image.rgb[3 * i], image.rgb[3 * i + 1], image.rgb[3 * i + 2], 1.0f);
    }
    try {
        Imf::RgbaOutputFile file(path.c_str(), image.width, image.height, Imf::WRITE_RGB);
        file.setFrameBuffer(pixels.data(), 1, static_cast<std::size_t>(image.width));
        file.writePixels(image.height);
    } catch (const std::exception& e) {
        DSM_THROW(IoError, "cannot write EXR '" << path << "': " << e.what());
    }
}

} // namespace

void writeImage(const Image& image, const std::string& path)
{
    const std::string ext = std::filesystem::path(path).extension().string();
    const bool png = ext == ".png" || ext == ".PNG";
    if (!png && ext != ".exr" && ext != ".EXR") {
        DSM_THROW(ValueError, "cannot write image '" << path << "': expected a .png or .exr file name");
    }
    // Written beside the destination and renamed into place: never a half-written image.
    const std::string temp = temporaryPathFor(path);
    try {
        png ? writePng(image, temp) : writeExr(image, temp);
    } catch (...) {
        std::remove(temp.c_str());
        throw;
    }
    renameIntoPlace(temp, path);
}

void compareImages(const Image& a, const Image& b, double& rms, double& maxAbs)
{
    double sum = 0.0;
    maxAbs = 0.0;
    const std::size_t n = std::min(a.rgb.size(), b.rgb.size());
    for (std::size_t i = 0; i < n; ++i) {
        const double d = double(a.rgb[i]) - b.rgb[i];
        sum += d * d;
        maxAbs = std::max(maxAbs, std::abs(d));
    }
    rms = n ? std::sqrt(sum / double(n)) : 0.0;
}

} // namespace dsm
