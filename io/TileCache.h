#pragma once
/// @file TileCache.h
/// @brief A byte-bounded, thread-safe cache of loaded tiles (CLOCK, a cheap LRU approximation).

#include "io/DeepTile.h"
#include "io/TileSource.h"

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <future>
#include <memory>
#include <mutex>
#include <unordered_map>
#include <vector>

namespace dsm {

/// @brief Keeps recently used tiles of one TileSource in memory, within a byte budget.
///
/// Policy: CLOCK (second chance), the usual approximation of least-recently-used. A hit
/// marks its tile as referenced (a new tile starts unmarked, so a tile used once goes
/// before one used again); when the decoded tiles exceed the budget, a hand sweeps
/// the ring of resident tiles (in load order, a new tile joining just behind the hand),
/// clearing marks and evicting the first unmarked tile, until the cache fits. Lookups
/// through a LookupContext mostly hit the context's own table and never reach the cache,
/// so for them the order is close to first-in first-out: what a coherent sweep wants, as
/// it finishes with tiles in the order it loaded them. The tile just loaded is always kept, even if it alone exceeds the budget.
///
/// Concurrency: hits take only one of 64 striped mutexes (tile index modulo 64), so
/// threads hitting different tiles do not contend; misses, loads and eviction take one
/// more mutex. Tiles are read and decoded outside every lock, and threads missing on the
/// same tile wait for a single load instead of reading it twice. A load that fails (a
/// corrupt tile) is not cached: the FormatError reaches every waiting caller, and the next
/// request tries again.
///
/// Tiles are handed out as shared_ptr, so an evicted tile stays alive while a caller (or a
/// LookupContext) still holds it; the budget bounds what the cache holds, not those. Each
/// tile has a generation that changes whenever the cache drops it (eviction, clear()), so a
/// holder can tell, with one relaxed atomic load and no lock, that its copy is no longer the
/// cache's and let it go (LookupContext does this, so contexts pin little beyond the budget).
///
/// @code
/// TileCache cache(source, 64 << 20);            // 64 MiB
/// std::shared_ptr<const DeepTile> t = cache.tile(5);
/// @endcode
class TileCache
{
public:
    /// The default budget: 256 MiB of decoded tiles.
    static constexpr std::size_t DEFAULT_BUDGET_BYTES = std::size_t(256) << 20;

    /// @throw ValueError if @a source is null
    explicit TileCache(std::shared_ptr<const TileSource> source, std::size_t budgetBytes = DEFAULT_BUDGET_BYTES);

    /// @brief Tile @a index (row-major), loading it on a miss. Thread-safe.
    /// @throw FormatError / IoError from the load, ValueError for an index outside the grid
    std::shared_ptr<const DeepTile> tile(int index);
    /// The same, also giving the tile's generation() as of the returned copy.
    std::shared_ptr<const DeepTile> tile(int index, std::uint32_t& generation);

    /// @brief Tile @a index's generation: it changes each time the cache drops the tile, so a
    /// copy obtained at generation g is still the cache's while generation(index) == g.
    /// Thread-safe and lock-free; no bounds check (hot path).
    std::uint32_t generation(int index) const
    {
        return mGenerations[static_cast<std::size_t>(index)].load(std::memory_order_relaxed);
    }
    /// @brief A counter that changes whenever the cache drops any tile: a holder of many
    /// tiles need only compare their generations when this has moved. Lock-free.
    std::uint64_t dropEpoch() const { return mDropEpoch.value.load(std::memory_order_relaxed); }

    /// Changes the budget, evicting at once if needed. Thread-safe.
    void setBudget(std::size_t budgetBytes);
    std::size_t budget() const;
    /// Drops every cached tile (a cold cache for benchmarks). Thread-safe.
    void clear();

    struct Stats
    {
        std::uint64_t hits = 0;
        std::uint64_t misses = 0; ///< requests that loaded (or waited for) a tile
        std::uint64_t loads = 0;  ///< tiles read and decoded (a miss that waited for another's load is not one)
        std::uint64_t evictions = 0;
        std::size_t bytes = 0; ///< decoded bytes held now
        std::size_t tiles = 0; ///< tiles held now
    };
    Stats stats() const;

    const TileSource& source() const { return *mSource; }

private:
    using TilePtr = std::shared_ptr<const DeepTile>;
    static constexpr std::size_t STRIPES = 64;

    struct Slot // guarded by its stripe's mutex (prev, next: by mMissMutex)
    {
        TilePtr tile;
        bool referenced = false;
        int prev = -1, next = -1; // the clock ring of cached tiles
    };
    struct alignas(64) Stripe // one cache line each: no false sharing between stripes
    {
        std::mutex mutex;
        std::uint64_t hits = 0;
        std::uint64_t misses = 0;
    };

    Stripe& stripeOf(int index) const { return mStripes[static_cast<std::size_t>(index) % STRIPES]; }
    // With mMissMutex held: evict until within budget, never @a keep.
    void evictLocked(int keep);

    std::shared_ptr<const TileSource> mSource;
    std::vector<Slot> mSlots; // one per tile of the source
    // One per tile; bumped under the tile's stripe lock whenever its slot is emptied.
    std::unique_ptr<std::atomic<std::uint32_t>[]> mGenerations;
    mutable std::array<Stripe, STRIPES> mStripes;

    mutable std::mutex mMissMutex; // guards everything below
    std::size_t mBudget;
    std::size_t mBytes = 0;
    // The cached tiles form a ring in load order; the hand walks it, and a new tile joins
    // just behind the hand, so it is the last the hand reaches (FIFO among unmarked tiles:
    // tiles a coherent sweep has finished with go first, not the one it just loaded).
    void linkBehindHand(int index);
    void unlink(int index);
    int mHand = -1;            // a tile of the ring, or -1 if the ring is empty
    std::size_t mResident = 0; // tiles in the ring
    std::unordered_map<int, std::shared_future<TilePtr>> mLoading;
    std::uint64_t mEvictions = 0;
    std::uint64_t mLoads = 0;
    struct alignas(64) Epoch // its own cache line: read by every context's table miss
    {
        std::atomic<std::uint64_t> value{0};
    };
    Epoch mDropEpoch;
};

} // namespace dsm
