#pragma once
/// @file Threads.h
/// @brief Runs one work function on several threads at once: the caller's and threads - 1
/// more, joined before it returns.

#include <algorithm>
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

} // namespace dsm
