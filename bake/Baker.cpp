#include "bake/detail/Baker.h"

#include "core/SceneBounds.h"
#include "io/Half.h"

#include <algorithm>
#include <cmath>

namespace dsm {
namespace detail {

Worker::Worker(const BakeScene& scene, const BakeSettings& settings)
    : builder(scene.volumes ? scene.volumes->channels() : 1, settings.cutoff)
{
    if (scene.surfaces) {
        tracer = scene.surfaces->makeTracer(settings.trace);
    }
    if (scene.volumes) {
        marcher = settings.volumeSteps.empty() ? scene.volumes->makeMarcher(settings.volumeStep)
                                               : scene.volumes->makeMarcher(settings.volumeSteps);
    }
}

Baker::Baker(const BakeScene& scene, const BakeSettings& settings)
    : mSettings(settings), mPattern(settings.samples, settings.seed, settings.jitter),
      mCoarse(std::max(1, settings.minSamples), settings.seed, settings.jitter),
      mAdaptive(settings.minSamples >= 1 && settings.minSamples < settings.samples),
      mRefineThreshold(settings.refineThreshold > 0.0f ? double(settings.refineThreshold)
                                                       : std::max(1e-3, double(settings.epsilon)))
{
    // Rays start where they enter the scene's bounds, and depths count from just before
    // them when the light is far (LightProjection::chooseDepthOrigin), so that neither
    // float ray origins nor float depths lose the scene's own precision.
    mHaveBounds = rayStartBounds(scene.surfaces, scene.volumes, mBoundsLo, mBoundsHi);
    mLight = LightProjection(scene.light, settings.width, settings.height,
                             LightProjection::chooseDepthOrigin(scene.light, mBoundsLo, mBoundsHi));
    // Compressed in the map's interpretation and for the values the file stores, so the
    // bound and the measured error hold for what readers get.
    mCompression.epsilon = settings.epsilon;
    mCompression.interpretation = settings.interpretation;
    if (settings.valueEncoding == ValueEncoding::Float16) {
        mCompression.quantize = quantizeToHalf;
        mCompression.quantizationError = HALF_ROUNDING_IN_UNIT_INTERVAL;
    }
    mSurfaceChannels = scene.surfaces ? scene.surfaces->channels() : 1;
    mMoving = scene.surfaces && scene.surfaces->moving();
    // Nested coarse samples would take the full pattern's times, which are not stratified
    // over the m^2 of them (a pixel left coarse could miss a quarter of the shutter): a
    // moving scene's coarse pass has its own pattern, times and all.
    mNested = mAdaptive && settings.samples % settings.minSamples == 0 && !mMoving;
    mChannels = std::max(mSurfaceChannels, scene.volumes ? scene.volumes->channels() : 1);
    // Samples of pixels this far outside a bucket still reach its pixels through the filter.
    mMargin = BucketFilter::margin(settings.filter);
    // Adaptive sampling ignores differences in depth up to two map pixels' world size
    // (the offset off surfaces `dsm study` probes at): a + b z, z the light camera's depth.
    if (scene.light.type == LightType::Spot) {
        // The fov spans the shorter side's pixels.
        const double pixels = double(std::min(settings.width, settings.height));
        mShiftSlope = std::min(0.5, 2.0 * 2.0 * std::tan(scene.light.fov * M_PI / 360.0) / pixels);
        mShift = mShiftSlope * mLight.depthOrigin(); // stored depth + origin = camera z
    } else {
        mShift = 2.0 * std::max(scene.light.size[0] / settings.width, scene.light.size[1] / settings.height);
    }
}

} // namespace detail
} // namespace dsm
