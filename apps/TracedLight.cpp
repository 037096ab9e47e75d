#include "apps/TracedLight.h"

#include "core/ProductMerge.h"
#include "core/SceneBounds.h"

#include <algorithm>

namespace dsm {

TracedLight::TracedLight(const Scene& scene, int width, int height)
{
    mClip = rayStartBounds(scene.surfaces.get(), scene.volumes.get(), mClipLo, mClipHi);
    const LightDesc light = scene.lightFor(width, height);
    mLight = LightProjection(light, width, height, LightProjection::chooseDepthOrigin(light, mClipLo, mClipHi));
}

void TracedLight::visibility(double rx, double ry, double depth, double bias, SurfaceHitTracer* tracer,
                             VolumeMarcher* marcher, VolumeTransmittanceBuilder& builder,
                             TransmittanceFunction& scratch, float* out) const
{
    Ray ray = mLight.ray(rx, ry);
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
