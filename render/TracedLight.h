#pragma once
/// @file TracedLight.h
/// @brief The light's visibility at a world point, traced instead of looked up: the light's
/// own ray through the point's raster position, all its surface hits and its volume march,
/// read at the point's depth. What `dsm render --shadows raytrace` shows and what
/// `dsm study` measures maps against.

#include "scene/SceneFile.h"
#include "core/LightProjection.h"
#include "core/SurfaceSource.h"
#include "core/VolumeSource.h"

#include <vector>

namespace dsm {

class TracedLight
{
public:
    /// The scene's light over a @a width x @a height raster (a map's), with rays starting
    /// where they enter the scene and depths from its depth origin, as the bake's: a far
    /// light then keeps a surface's own depth to the precision the bake keeps it.
    TracedLight(const Scene& scene, int width, int height);

    /// The light's projection; a point light's face @a face (cubeFaceName order), whose
    /// raster the positions below are then in.
    const LightProjection& light(int face = 0) const { return mFaces.at(static_cast<std::size_t>(face)); }
    /// The face of a point light's cube a world point falls in (cubeFaceOf); 0 for other lights.
    int faceOf(const Vec3& p) const;

    /// @brief The visibility at light-raster position (@a rx, @a ry) and @a depth, less
    /// @a bias, into out[0..2]. @a tracer and @a marcher are the calling thread's (either may be
    /// null: no surfaces, or no volumes); @a builder and @a scratch are its scratch space.
    void visibility(double rx, double ry, double depth, double bias, SurfaceHitTracer* tracer, VolumeMarcher* marcher,
                    VolumeTransmittanceBuilder& builder, TransmittanceFunction& scratch, float* out,
                    int face = 0) const;

private:
    std::vector<LightProjection> mFaces; // one, or a point light's six
    Vec3 mFrom;
    bool mPoint = false;
    Vec3 mClipLo, mClipHi; // where rays start (rayStartBounds)
    bool mClip = false;
};

} // namespace dsm
