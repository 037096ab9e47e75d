#include "core/SurfaceSource.h"

namespace dsm {

void SurfaceHitTracer::traceTransmittance(const Ray* rays, int count, int channels, float cutoff,
                                          TransmittanceFunction* out)
{
    std::vector<SurfaceHit> hits[PACKET_SIZE];
    trace(rays, count, hits);
    for (int k = 0; k < count; ++k) {
        surfaceTransmittanceOfSortedHits(hits[k], channels, cutoff, out[k]);
    }
}

} // namespace dsm
