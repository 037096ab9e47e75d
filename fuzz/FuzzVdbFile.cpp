// libFuzzer target for OpenVDB files as a scene's volume: any bytes load (and march) or
// throw dsm::Error, never a crash, a hang or a huge allocation. OpenVDB parses the file;
// this target checks what the toolkit does around it (grid lookup, conversions, the marcher's
// bounds) and what reaches the toolkit from OpenVDB's reader.

#include "core/Error.h"
#include "core/Ray.h"
#include "core/VolumeTransmittance.h"
#include "volume/VdbVolumes.h"

#include "FuzzUtil.h"

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define DSM_FUZZ_ASAN 1
#endif
#endif

#include <algorithm>
#include <cmath>
#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    const std::string path = dsm::fuzz::writeScratchFile("vdb", ".vdb", data, size);
    if (path.empty()) {
        return 0;
    }
    try {
        dsm::VolumeScene scene;
        dsm::VdbVolumeDesc desc;
        desc.file = path;
        desc.levelSet = dsm::LevelSetPolicy::ConvertToFog; // exercise the conversion too
#if !defined(__SANITIZE_ADDRESS__) && !defined(DSM_FUZZ_ASAN)
        // As the scene loader does (the cap would break AddressSanitizer's own reservations).
        desc.readMemoryLimit = (std::uint64_t(1) << 30) + 64 * std::uint64_t(size);
#endif
        std::string note;
        scene.addVdb(desc, &note);
        dsm::Vec3 corners[8];
        if (!scene.densityCorners(0, corners)) {
            return 0;
        }
        // Rays across the density region, along each axis through its middle, at a step of
        // 1/64 of its extent (the bake's step is the user's; here it only bounds the work).
        dsm::Vec3 lo = corners[0], hi = corners[0];
        for (const dsm::Vec3& c : corners) {
            lo = dsm::Vec3(std::min(lo.x, c.x), std::min(lo.y, c.y), std::min(lo.z, c.z));
            hi = dsm::Vec3(std::max(hi.x, c.x), std::max(hi.y, c.y), std::max(hi.z, c.z));
        }
        const dsm::Vec3 extent = hi - lo;
        const double longest = std::max({extent.x, extent.y, extent.z});
        if (!(longest > 0.0) || !std::isfinite(longest)) {
            return 0;
        }
        auto marcher = scene.makeMarcher(longest / 64.0);
        const dsm::Vec3 mid = (lo + hi) * 0.5;
        for (int axis = 0; axis < 3; ++axis) {
            dsm::Ray ray;
            dsm::Vec3 dir(axis == 0, axis == 1, axis == 2);
            ray.origin = mid - dir * longest;
            ray.direction = dir;
            ray.tMax = 3.0 * longest;
            dsm::VolumeTransmittanceBuilder builder(scene.channels());
            marcher->march(ray, builder);
            (void)builder.finish();
        }
    } catch (const dsm::Error&) {
    }
    return 0;
}
