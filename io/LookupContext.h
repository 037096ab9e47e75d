#pragma once
/// @file LookupContext.h
/// @brief Per-thread lookup state: cursor hints for recent pixels and a table of recent tiles.

#include "io/DeepTile.h"

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

namespace dsm {

class DeepShadowMap;

/// @brief What one thread remembers between lookups into a DeepShadowMap.
///
/// Shadow lookups are spatially coherent, so the context keeps, for the last pixels touched
/// (a direct-mapped table over 16x16-pixel neighbourhoods, so a 3x3 or 5x5 footprint never
/// collides with itself), the node used last: the seed's "pointer to the last referenced
/// z", from which the next search gallops.
///
/// It also keeps a direct-mapped table of TILE_SLOTS tiles (slot = tile index modulo
/// TILE_SLOTS, so neighbouring tiles never collide and a map of up to TILE_SLOTS tiles fits
/// whole). A lookup whose tile is in the table touches no shared state at all: no lock, no
/// reference count, no shared cache line written (OpenImageIO's per-thread microcache, made
/// large). Only a table miss goes to the shared TileCache. The table holds its tiles
/// alive, so they stay valid while the cache evicts; to keep the memory pinned beyond the
/// cache's budget small, on a table miss after the cache has dropped tiles (its drop epoch
/// moved) the context lets go of the tiles the cache no longer keeps (one relaxed load of
/// each held tile's generation). So a context pins, beyond the budget, only tiles evicted
/// since its last table miss. A tile
/// displaced during a lookup is released when the next lookup starts, never in the middle
/// of one (a filtered lookup finds all its pixels first and reads them afterwards).
///
/// A context follows one map at a time; used with another map it resets.
///
/// Not thread-safe: each thread owns its contexts; never share one between threads. The
/// overloads of DeepShadowMap without a context use a thread_local one.
class LookupContext
{
public:
    LookupContext() = default;

    /// Forgets everything (tiles held are released).
    void reset();

    /// Tiles this context holds now (for tests and statistics).
    int heldTiles() const;

private:
    friend class DeepShadowMap;
    static constexpr int CURSOR_SLOTS = 256; // 16 x 16 pixels
    static constexpr int TILE_SLOTS = 256;   // direct-mapped by tile index; a power of two

    struct CursorSlot
    {
        std::int64_t pixel = -1;
        std::uint32_t node = 0;
    };
    // The hot part of a tile slot, 16 bytes: the whole table is 4 KiB.
    struct TileSlot
    {
        int index = -1;
        std::uint32_t generation = 0; // the cache's generation of the tile when fetched
        const DeepTile* tile = nullptr;
    };

    std::uint64_t mMapId = 0;
    std::array<CursorSlot, CURSOR_SLOTS> mCursors{};
    std::array<TileSlot, TILE_SLOTS> mTiles{};
    std::array<std::shared_ptr<const DeepTile>, TILE_SLOTS> mHeld{}; // owns mTiles[k].tile
    // Tiles displaced from the table (a colliding tile, or dropped by a sweep) during the
    // current lookup: a filtered lookup still reads them in its later passes, so they are
    // released only when the next lookup starts.
    std::vector<std::shared_ptr<const DeepTile>> mRetired;
    // A mip-mapped map's lookups into its levels, one context per level (created on use).
    std::vector<std::unique_ptr<LookupContext>> mLevels;
    // A cube map's lookups into its six faces, one context per face (created on use).
    std::array<std::unique_ptr<LookupContext>, 6> mFaces;
    std::uint64_t mSweptEpoch = 0; // the cache's dropEpoch() at the last sweep
};

} // namespace dsm
