#pragma once
/// @file LookupContext.h
/// @brief Per-thread lookup state: cursor hints for recent pixels and recent tiles.

#include "io/DeepTile.h"

#include <array>
#include <cstdint>
#include <memory>

namespace dsm {

class DeepShadowMap;

/// @brief What one thread remembers between lookups into a DeepShadowMap.
///
/// Shadow lookups are spatially coherent, so the context keeps, for the last pixels touched
/// (a direct-mapped table over 16x16-pixel neighbourhoods, so a 3x3 or 5x5 footprint never
/// collides with itself), the node used last: the seed's "pointer to the last referenced
/// z", from which the next search gallops. It also keeps the last few tiles used, so warm
/// lookups do not touch the shared cache's lock at all (OpenImageIO's per-thread
/// microcache). A context follows one map at a time; used with another map it resets.
///
/// Not thread-safe: each thread owns its contexts; never share one between threads. The
/// overloads of DeepShadowMap without a context use a thread_local one.
class LookupContext
{
public:
    LookupContext() = default;

    /// Forgets everything (tiles held are released).
    void reset();

private:
    friend class DeepShadowMap;
    static constexpr int CURSOR_SLOTS = 256; // 16 x 16 pixels
    static constexpr int TILE_SLOTS = 4;     // a footprint straddling a tile corner touches 4

    struct CursorSlot
    {
        std::int64_t pixel = -1;
        std::uint32_t node = 0;
    };
    struct TileSlot
    {
        int index = -1;
        std::shared_ptr<const DeepTile> tile;
    };

    std::uint64_t mMapId = 0;
    std::array<CursorSlot, CURSOR_SLOTS> mCursors{};
    std::array<TileSlot, TILE_SLOTS> mTiles{};
    unsigned mNextTileSlot = 0;
};

} // namespace dsm
