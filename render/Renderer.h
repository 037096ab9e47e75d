#pragma once
/// @file Renderer.h
/// @brief `dsm render`: a camera view of a scene lit by its light, shadowed either by deep
/// shadow map lookups or by tracing transmittance to the light from every shading point.

#include "scene/SceneFile.h"
#include "io/DeepShadowMap.h"

#include <string>
#include <vector>

namespace dsm {

enum class ShadowMode {
    Dsm,      ///< look the light's visibility up in a baked map
    Raytrace, ///< trace a light ray (all surface hits + volume march) for every shading point
};

/// The scene camera's rays: (x, y) in pixels, (0, 0) the top-left corner.
struct PinholeCamera
{
    explicit PinholeCamera(const CameraDesc& desc);
    Ray ray(double x, double y) const;

    Vec3 from, forward, right, up;
    double tanHalf, aspect;
    int width, height;
};

struct RenderSettings
{
    ShadowMode shadows = ShadowMode::Dsm;
    LookupOptions lookup;      ///< filter and depth bias of map lookups
    double raytraceBias = 1e-3; ///< depth bias of traced shadow rays (world units)
    double volumeStep = 0.05;  ///< camera and shadow ray marching step
    /// A mip-mapped map's lookups get the world radius of the camera pixel at the shading
    /// point as their footprint (LookupOptions::footprint): the pixel's angle times its
    /// distance, as ray differentials of a pinhole camera give it. Off: the base level only.
    bool mipFootprints = true;
    int threads = 0;
};

/// A linear RGB image, row-major, top row first.
struct Image
{
    int width = 0, height = 0;
    std::vector<float> rgb;
};

struct RenderStats
{
    double seconds = 0;
    std::uint64_t shadingPoints = 0; ///< points whose light visibility was asked
};

/// @brief Renders the scene's camera view. Surfaces are white Lambertian (opacity
/// composited front to back), volumes single-scatter the light with albedo 0.8, plus a little
/// ambient light; the light's visibility comes from @a map (ShadowMode::Dsm) or is traced.
/// @throw SceneError if the scene has no camera; ValueError if Dsm mode has no map
Image render(const Scene& scene, const DeepShadowMap* map, const RenderSettings& settings, RenderStats& stats);

/// Writes @a image as OpenEXR (.exr, half RGB, linear) or PNG (.png, 8-bit sRGB), by extension.
/// @throw IoError if it cannot be written; ValueError for another extension
void writeImage(const Image& image, const std::string& path);

/// Root mean square and largest absolute difference over all channels (same size images).
void compareImages(const Image& a, const Image& b, double& rms, double& maxAbs);

} // namespace dsm
