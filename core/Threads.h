#pragma once
/// @file Threads.h
/// @brief Runs one work function on several threads at once: the caller's and threads - 1
/// more, joined before it returns.

#include <algorithm>
#include <mutex>
#include <thread>
#include <vector>

namespace dsm {

/// The thread count a setting of 0 or less means: every core (at least 1).
inline int threadsFor(int requested)
{
    return requested > 0 ? requested : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

/// @brief Calls @a work on max(1, threads) threads, this one among them, and waits for all.
/// @a work must not throw (catch inside it and hand the exception back to the caller): an
/// exception leaving a spawned thread ends the process.
template <class Work> void runOnThreads(int threads, const Work& work)
{
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) {
        pool.emplace_back(work);
    }
    work();
    for (std::thread& thread : pool) {
        thread.join();
    }
}

/// @brief Hands out work items 0 .. n-1 to a fixed set of workers, each starting at the front
/// of its own contiguous band and, once that is done, taking from the back of the band with
/// the most left. Neighbouring items go to one worker as long as it has work of its own: a
/// render's rows then reach different parts of a shadow map at the same time, instead of two
/// threads needing (and one waiting for the other to decode) the same tiles.
/// Thread-safe; claims are coarse (a row, a bucket), so one mutex serves.
class BandedClaims
{
public:
    BandedClaims(int items, int workers)
    {
        workers = std::max(1, workers);
        for (int w = 0; w < workers; ++w) {
            mBands.push_back({static_cast<int>(static_cast<long long>(items) * w / workers),
                              static_cast<int>(static_cast<long long>(items) * (w + 1) / workers)});
        }
    }
    /// The next item for worker @a worker (0 .. workers - 1), or -1 when every item is claimed.
    int claim(int worker)
    {
        std::lock_guard<std::mutex> lock(mMutex);
        Band& own = mBands[static_cast<std::size_t>(worker) % mBands.size()];
        if (own.front < own.back) {
            return own.front++;
        }
        Band* most = nullptr;
        for (Band& band : mBands) {
            if (band.back - band.front > (most ? most->back - most->front : 0)) {
                most = &band;
            }
        }
        return most ? --most->back : -1;
    }
    /// Claims nothing more: every later claim() returns -1 (after an error).
    void cancel()
    {
        std::lock_guard<std::mutex> lock(mMutex);
        for (Band& band : mBands) {
            band.back = band.front;
        }
    }

private:
    struct Band
    {
        int front, back; // unclaimed items [front, back)
    };
    std::mutex mMutex;
    std::vector<Band> mBands;
};

} // namespace dsm
