#include "render/TracedLight.h"

#include "core/ProductMerge.h"
#include "core/SceneBounds.h"

#include <algorithm>

namespace dsm {

TracedLight::TracedLight(const Scene& scene, int width, int height)
{
    mClip = rayStartBounds(scene.surfaces.get(), scene.volumes.get(), mClipLo, mClipHi);
    const LightDesc light = scene.lightFor(width, height);
    mPoint = light.type == LightType::Point;
    mFrom = light.from;
    for (int f = 0; f < (mPoint ? CUBE_FACES : 1); ++f) {
        const LightDesc face = mPoint ? cubeFaceLight(light, f, width) : light;
        mFaces.emplace_back(face, width, height, LightProjection::chooseDepthOrigin(face, mClipLo, mClipHi));
    }
}

int TracedLight::faceOf(const Vec3& p) const
{
    return mPoint ? cubeFaceOf(p - mFrom) : 0;
}

void TracedLight::visibility(double rx, double ry, double depth, double bias, SurfaceHitTracer* tracer,
                             VolumeMarcher* marcher, VolumeTransmittanceBuilder& builder,
                             TransmittanceFunction& scratch, float* out, int face) const
{
    Ray ray = light(face).ray(rx, ry);
    if (mClip) {
        ray.clipToBox(mClipLo, mClipHi);
    }
    TransmittanceFunction& t = scratch;
    t.reset(3);
    if (tracer) {
        tracer->traceTransmittance(&ray, 1, 3, 0.0f, &t);
    }
    if (marcher) {
        ray.tMax = std::min(ray.tMax, ray.tAtDepth(depth));
        marcher->march(ray, builder);
        t = multiply(t, builder.finish());
    }
    EvaluationCursor cursor;
    t.evaluate(depth - bias, out, cursor);
}

} // namespace dsm
