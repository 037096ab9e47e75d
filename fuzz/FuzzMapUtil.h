#pragma once
// The map targets that take a whole map through a tool (export, merge, mip-map) start alike:
// the map must open and validate, and must be small enough to go through quickly.

#include "io/DeepShadowMap.h"

#include <cstdint>
#include <memory>
#include <string>

namespace dsm::fuzz {

/// @brief Opens the map at @a path and checks every tile (what the tools read), through a
/// small cache. Returns null for a valid map too large for a fuzz iteration (its pixels go
/// through the same code as a small one's).
/// @throw dsm::Error for any map the reader refuses
inline std::unique_ptr<DeepShadowMap> smallValidMap(const std::string& path)
{
    DeepShadowMapOptions options;
    options.cacheBytes = 1 << 20;
    auto map = std::make_unique<DeepShadowMap>(path, options);
    if (std::int64_t(map->width()) * map->height() > 64 * 64) {
        return nullptr;
    }
    map->validateAllTiles();
    return map;
}

} // namespace dsm::fuzz
