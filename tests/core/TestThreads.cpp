#include "core/Threads.h"

#include <catch2/catch.hpp>

#include <atomic>
#include <random>
#include <vector>

using namespace dsm;

TEST_CASE("BandedClaims: every item once, each worker's own band from its front first", "[threads]")
{
    std::mt19937 rng(11);
    for (int trial = 0; trial < 200; ++trial) {
        const int items = static_cast<int>(rng() % 300);
        const int workers = 1 + static_cast<int>(rng() % 6);
        BandedClaims claims(items, workers);
        std::vector<int> seen(static_cast<std::size_t>(items), 0);
        std::vector<bool> done(static_cast<std::size_t>(workers), false);
        std::vector<int> firstClaims(static_cast<std::size_t>(workers), -2);
        int remaining = workers;
        while (remaining > 0) { // workers claim in a random order, one item at a time
            const int w = static_cast<int>(rng() % static_cast<unsigned>(workers));
            if (done[static_cast<std::size_t>(w)]) {
                continue;
            }
            const int item = claims.claim(w);
            if (firstClaims[static_cast<std::size_t>(w)] == -2) {
                firstClaims[static_cast<std::size_t>(w)] = item;
            }
            if (item < 0) {
                done[static_cast<std::size_t>(w)] = true;
                --remaining;
                continue;
            }
            REQUIRE(item < items);
            ++seen[static_cast<std::size_t>(item)];
        }
        for (int k = 0; k < items; ++k) {
            REQUIRE(seen[static_cast<std::size_t>(k)] == 1);
        }
        // A worker's first claim is the front of its own band, when that band is not empty
        // and nobody has stolen all of it before the worker's first turn.
        for (int w = 0; w < workers; ++w) {
            const int front = static_cast<int>(static_cast<long long>(items) * w / workers);
            const int back = static_cast<int>(static_cast<long long>(items) * (w + 1) / workers);
            const int first = firstClaims[static_cast<std::size_t>(w)];
            if (first >= 0 && first >= front && first < back) {
                CHECK(first == front);
            }
        }
    }
}

TEST_CASE("BandedClaims: neighbouring items stay with one worker while it has its own", "[threads]")
{
    BandedClaims claims(100, 2);
    // Worker 0 takes 0, 1, 2, ...; worker 1 takes 50, 51, ...
    CHECK(claims.claim(0) == 0);
    CHECK(claims.claim(1) == 50);
    CHECK(claims.claim(0) == 1);
    CHECK(claims.claim(1) == 51);
    for (int k = 2; k < 50; ++k) {
        REQUIRE(claims.claim(0) == k);
    }
    // Worker 0's band is done: it takes from the back of worker 1's.
    CHECK(claims.claim(0) == 99);
    CHECK(claims.claim(1) == 52);
    claims.cancel();
    CHECK(claims.claim(0) == -1);
    CHECK(claims.claim(1) == -1);
}

TEST_CASE("BandedClaims: threads claiming at once share the items exactly", "[threads]")
{
    const int items = 20000;
    BandedClaims claims(items, 4);
    std::vector<std::atomic<int>> seen(static_cast<std::size_t>(items));
    std::atomic<int> nextWorker{0};
    runOnThreads(4, [&]() {
        const int worker = nextWorker++;
        for (int item; (item = claims.claim(worker)) >= 0;) {
            seen[static_cast<std::size_t>(item)].fetch_add(1);
        }
    });
    for (int k = 0; k < items; ++k) {
        REQUIRE(seen[static_cast<std::size_t>(k)].load() == 1);
    }
}
