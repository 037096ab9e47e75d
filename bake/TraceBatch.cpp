// The trace loop: every sample ray of the bake (a bucket's rows, adaptive sampling's coarse
// pass) and of its cost probes goes through Baker::traceBatch, so the probes measure what
// the bake does.

#include "bake/detail/Baker.h"

#include "core/ProductMerge.h"

#include <algorithm>

namespace dsm {
namespace detail {

// A row's samples go in one batch, so that packets stay full where pixels have fewer samples
// than a packet (adaptive sampling's coarse pass, margin pixels): a packet costs Embree about
// the same with 1 ray as with 16.
void Baker::traceBatch(TransmittanceFunction* out, Worker& w, VolumeMarch march) const
{
    w.rays.resize(SurfaceHitTracer::PACKET_SIZE);
    w.surfaces.resize(SurfaceHitTracer::PACKET_SIZE, TransmittanceFunction(1));
    const int tracedCount = static_cast<int>(w.batch.size());
    // Traced in place when the slots are contiguous (no sample skipped).
    const bool inPlace = tracedCount == 0 || w.batch.back().slot - w.batch.front().slot == tracedCount - 1;
    const bool clip = march == VolumeMarch::UpToOpaqueSurface;
    for (int first = 0; first < tracedCount; first += SurfaceHitTracer::PACKET_SIZE) {
        const int count = std::min(SurfaceHitTracer::PACKET_SIZE, tracedCount - first);
        const BatchSample* packet = w.batch.data() + first;
        for (int k = 0; k < count; ++k) {
            w.rays[k] = lightRay(packet[k].x, packet[k].y);
            w.rays[k].time = packet[k].time;
        }
        // Without volumes the surface functions go straight into the samples' slots,
        // reusing their memory from the previous bucket.
        TransmittanceFunction* surfaces = w.marcher || !inPlace ? w.surfaces.data() : out + packet[0].slot;
        if (w.tracer) {
            w.tracer->traceTransmittance(w.rays.data(), count, mSurfaceChannels, mSettings.cutoff, surfaces);
        } else {
            for (int k = 0; k < count; ++k) {
                surfaces[k].reset(mSurfaceChannels);
            }
        }
        for (int k = 0; k < count; ++k) {
            TransmittanceFunction& result = out[packet[k].slot];
            TransmittanceFunction& surface = surfaces[k];
            w.surfaceNodes += surface.size();
            if (w.marcher) {
                Ray ray = w.rays[k];
                // Nothing behind the point where the surfaces block the light matters.
                if (clip && !surface.empty()) {
                    const float* last = surface.values(surface.size() - 1);
                    if (*std::max_element(last, last + mSurfaceChannels) <= mSettings.cutoff) {
                        ray.tMax = std::min(ray.tMax, ray.tAtDepth(surface.depth(surface.size() - 1)));
                    }
                }
                w.marcher->march(ray, w.builder);
                if (surface.empty()) { // smoke alone: no product, no allocation
                    w.builder.finish(result);
                    w.volumeNodes += result.size();
                } else {
                    w.builder.finish(w.volume);
                    w.volumeNodes += w.volume.size();
                    multiply(surface, w.volume, result); // in the slot's own memory
                }
            } else if (!inPlace) {
                std::swap(result, surface);
            }
            w.sampleNodes += result.size();
        }
        w.raysTraced += static_cast<std::uint64_t>(count);
    }
    w.batch.clear();
}

} // namespace detail
} // namespace dsm
