#include "io/TileCache.h"

#include "core/Error.h"

namespace dsm {

TileCache::TileCache(std::shared_ptr<const TileSource> source, std::size_t budgetBytes)
    : mSource(std::move(source)), mBudget(budgetBytes)
{
    if (!mSource) {
        DSM_THROW(ValueError, "TileCache needs a tile source, got null");
    }
    // The source's table already costs 48 bytes a tile; a slot is a fraction of that.
    const std::size_t tiles = static_cast<std::size_t>(mSource->tileCount());
    mSlots.resize(tiles);
    mGenerations = std::make_unique<std::atomic<std::uint32_t>[]>(tiles);
    for (std::size_t t = 0; t < tiles; ++t) {
        mGenerations[t].store(0, std::memory_order_relaxed);
    }
}

std::shared_ptr<const DeepTile> TileCache::tile(int index)
{
    std::uint32_t generation;
    return tile(index, generation);
}

std::shared_ptr<const DeepTile> TileCache::tile(int index, std::uint32_t& generation)
{
    if (index < 0 || index >= static_cast<int>(mSlots.size())) {
        DSM_THROW(ValueError, mSource->path() << ": tile index " << index << " is outside [0, " << mSlots.size() << ")");
    }
    Slot& slot = mSlots[static_cast<std::size_t>(index)];
    Stripe& stripe = stripeOf(index);
    {
        std::lock_guard<std::mutex> lock(stripe.mutex);
        if (slot.tile) {
            ++stripe.hits;
            slot.referenced = true;
            generation = this->generation(index);
            return slot.tile;
        }
        ++stripe.misses;
    }

    std::unique_lock<std::mutex> miss(mMissMutex);
    {
        // Another thread may have finished loading it while we took the miss lock.
        std::lock_guard<std::mutex> lock(stripe.mutex);
        if (slot.tile) {
            slot.referenced = true;
            generation = this->generation(index);
            return slot.tile;
        }
    }
    auto loading = mLoading.find(index);
    if (loading != mLoading.end()) {
        // Another thread is reading this tile: wait for its result rather than read twice.
        std::shared_future<TilePtr> pending = loading->second;
        miss.unlock();
        // Publishing a load does not change the generation (only dropping a tile does), so
        // this is the generation the copy we are about to receive will carry.
        generation = this->generation(index);
        return pending.get();
    }
    std::promise<TilePtr> promise;
    mLoading.emplace(index, promise.get_future().share());
    miss.unlock();

    TilePtr loaded;
    try {
        loaded = mSource->loadTile(index);
    } catch (...) {
        promise.set_exception(std::current_exception());
        miss.lock();
        mLoading.erase(index);
        throw;
    }
    promise.set_value(loaded);

    miss.lock();
    mLoading.erase(index);
    ++mLoads;
    {
        std::lock_guard<std::mutex> lock(stripe.mutex);
        slot.tile = loaded;
        generation = this->generation(index);
        // Unmarked until it is hit again: a tile used once (a scan) goes before one reused.
        slot.referenced = false;
    }
    linkBehindHand(index);
    mBytes += loaded->byteSize();
    evictLocked(index);
    return loaded;
}

void TileCache::linkBehindHand(int index)
{
    Slot& slot = mSlots[static_cast<std::size_t>(index)];
    if (mHand < 0) {
        slot.prev = slot.next = index;
        mHand = index;
    } else {
        Slot& hand = mSlots[static_cast<std::size_t>(mHand)];
        slot.next = mHand;
        slot.prev = hand.prev;
        mSlots[static_cast<std::size_t>(hand.prev)].next = index;
        hand.prev = index;
    }
    ++mResident;
}

void TileCache::unlink(int index)
{
    Slot& slot = mSlots[static_cast<std::size_t>(index)];
    if (slot.next == index) {
        mHand = -1;
    } else {
        mSlots[static_cast<std::size_t>(slot.prev)].next = slot.next;
        mSlots[static_cast<std::size_t>(slot.next)].prev = slot.prev;
        if (mHand == index) {
            mHand = slot.next;
        }
    }
    slot.prev = slot.next = -1;
    --mResident;
}

void TileCache::evictLocked(int keep)
{
    // Each pass over a tile either clears its mark or evicts it, so two full sweeps suffice.
    std::size_t steps = 2 * mResident + 2;
    while (mBytes > mBudget && mResident > 1 && steps-- > 0) {
        const int index = mHand;
        Slot& slot = mSlots[static_cast<std::size_t>(index)];
        if (index == keep) {
            mHand = slot.next;
            continue;
        }
        TilePtr victim;
        {
            std::lock_guard<std::mutex> lock(stripeOf(index).mutex);
            if (slot.referenced) {
                slot.referenced = false;
                mHand = slot.next;
                continue;
            }
            victim = std::move(slot.tile);
            slot.tile.reset();
            mGenerations[static_cast<std::size_t>(index)].fetch_add(1, std::memory_order_relaxed);
            mDropEpoch.value.fetch_add(1, std::memory_order_relaxed);
        }
        mBytes -= victim->byteSize();
        ++mEvictions;
        unlink(index); // the hand moves on to the next tile
        // victim is destroyed here, outside the stripe lock (if no caller still holds it).
    }
}

void TileCache::setBudget(std::size_t budgetBytes)
{
    std::lock_guard<std::mutex> miss(mMissMutex);
    mBudget = budgetBytes;
    evictLocked(-1);
}

std::size_t TileCache::budget() const
{
    std::lock_guard<std::mutex> miss(mMissMutex);
    return mBudget;
}

void TileCache::clear()
{
    std::lock_guard<std::mutex> miss(mMissMutex);
    while (mHand >= 0) {
        const int index = mHand;
        Slot& slot = mSlots[static_cast<std::size_t>(index)];
        unlink(index);
        TilePtr victim;
        std::lock_guard<std::mutex> lock(stripeOf(index).mutex);
        victim = std::move(slot.tile);
        slot.tile.reset();
        slot.referenced = false;
        mGenerations[static_cast<std::size_t>(index)].fetch_add(1, std::memory_order_relaxed);
            mDropEpoch.value.fetch_add(1, std::memory_order_relaxed);
    }
    mBytes = 0;
}

TileCache::Stats TileCache::stats() const
{
    Stats s;
    for (Stripe& stripe : mStripes) {
        std::lock_guard<std::mutex> lock(stripe.mutex);
        s.hits += stripe.hits;
        s.misses += stripe.misses;
    }
    std::lock_guard<std::mutex> miss(mMissMutex);
    s.evictions = mEvictions;
    s.loads = mLoads;
    s.bytes = mBytes;
    s.tiles = mResident;
    return s;
}

} // namespace dsm
