#include "io/DeepTile.h"

#include "core/Error.h"

#include <algorithm>
#include <cstdint>
#include <new>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace dsm {

void evaluatePixel(const PixelNodes& pixel, double z, float* out, EvaluationCursor& cursor,
                   Interpretation interpretation)
{
    evaluateNodes(pixel.depths, pixel.values, pixel.count, pixel.channels, z, out, cursor, interpretation);
}

namespace {
constexpr std::size_t HUGE_PAGE = std::size_t(2) << 20;
constexpr std::size_t SMALL_PAGE = 4096;
// Blocks from this size on come from mmap. Smaller ones from operator new: a cache that
// evicts and reloads small tiles all the time (a cold benchmark: 5x slower through mmap)
// then reuses freed memory instead of faulting in fresh zeroed pages for every tile.
constexpr std::size_t MAP_DIRECT = HUGE_PAGE;
// Smaller blocks from this size on are populated in one call (see the constructor).
[[maybe_unused]] constexpr std::size_t POPULATE_FROM = std::size_t(256) << 10;
} // namespace

TileBuffer::TileBuffer(std::size_t pixels, std::size_t nodes, int channels)
    : mPixels(pixels), mNodes(nodes), mChannels(channels),
      mBytes(((pixels + 1) + nodes * (1 + static_cast<std::size_t>(channels))) * sizeof(std::uint32_t)),
      mWords(nullptr, Free{0})
{
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    if (mBytes >= MAP_DIRECT) {
        // Whole pages from the OS (freed at once, not kept by malloc), aligned to 2 MiB so
        // every full 2 MiB of the block can be one huge page; the tail stays in small pages,
        // so nothing is rounded up beyond 4 KiB. Then the pages are populated in one call:
        // the loader writes all of them at once anyway, and one page fault per 4 KiB is
        // expensive (under a hypervisor it was a third of an epsilon-0 render).
        const std::size_t mapped = (mBytes + SMALL_PAGE - 1) / SMALL_PAGE * SMALL_PAGE;
        void* raw = ::mmap(nullptr, mapped + HUGE_PAGE, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
        if (raw == MAP_FAILED) {
            throw std::bad_alloc();
        }
        const std::uintptr_t start = reinterpret_cast<std::uintptr_t>(raw);
        const std::uintptr_t aligned = (start + HUGE_PAGE - 1) / HUGE_PAGE * HUGE_PAGE;
        if (aligned > start) {
            ::munmap(raw, aligned - start);
        }
        const std::uintptr_t end = start + mapped + HUGE_PAGE;
        if (end > aligned + mapped) {
            ::munmap(reinterpret_cast<void*>(aligned + mapped), end - (aligned + mapped));
        }
        if (mapped >= HUGE_PAGE) {
            ::madvise(reinterpret_cast<void*>(aligned), mapped / HUGE_PAGE * HUGE_PAGE, MADV_HUGEPAGE); // advice only
        }
#if defined(MADV_POPULATE_WRITE)
        ::madvise(reinterpret_cast<void*>(aligned), mapped, MADV_POPULATE_WRITE); // else faulted in as written
#endif
        mBytes = mapped;
        mWords = std::unique_ptr<std::uint32_t[], Free>(reinterpret_cast<std::uint32_t*>(aligned), Free{mapped});
        return;
    }
#endif
    mWords = std::unique_ptr<std::uint32_t[], Free>(
        static_cast<std::uint32_t*>(::operator new(std::max<std::size_t>(mBytes, 4))), Free{0});
#if defined(__linux__) && defined(MADV_POPULATE_WRITE)
    if (mBytes >= POPULATE_FROM) {
        // malloc hands out blocks this large as fresh pages more often than not: fault them
        // in with one call rather than one fault per 4 KiB as the loader writes them (for
        // pages already in use this finds them present and does nothing).
        const std::uintptr_t start = reinterpret_cast<std::uintptr_t>(mWords.get());
        const std::uintptr_t first = (start + SMALL_PAGE - 1) / SMALL_PAGE * SMALL_PAGE;
        const std::uintptr_t last = (start + mBytes) / SMALL_PAGE * SMALL_PAGE;
        if (last > first) {
            ::madvise(reinterpret_cast<void*>(first), last - first, MADV_POPULATE_WRITE); // advice only
        }
    }
#endif
}

void TileBuffer::Free::operator()(std::uint32_t* p) const
{
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    if (bytes > 0) {
        ::munmap(p, bytes);
        return;
    }
#endif
    ::operator delete(p);
}

DeepTile::DeepTile(int x0, int y0, int width, int height, int channels, const std::vector<std::uint32_t>& pixelStarts,
                   const std::vector<float>& depths, const std::vector<float>& values)
    : mX0(x0), mY0(y0), mWidth(width), mHeight(height), mChannels(channels),
      mBuffer(pixelStarts.empty() ? 0 : pixelStarts.size() - 1, depths.size(), channels)
{
    const std::size_t pixels = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
    if (width <= 0 || height <= 0 || (channels != 1 && channels != 3) || pixelStarts.size() != pixels + 1 ||
        pixelStarts.front() != 0 || pixelStarts.back() != depths.size() ||
        values.size() != depths.size() * static_cast<std::size_t>(channels)) {
        DSM_THROW(ValueError, "DeepTile " << width << "x" << height << " with " << channels << " channels got "
                                          << pixelStarts.size() << " pixel starts, " << depths.size()
                                          << " depths and " << values.size() << " values: inconsistent sizes");
    }
    std::copy(pixelStarts.begin(), pixelStarts.end(), mBuffer.pixelStarts());
    std::copy(depths.begin(), depths.end(), mBuffer.depths());
    std::copy(values.begin(), values.end(), mBuffer.values());
    mPixelStarts = mBuffer.pixelStarts();
    mDepths = mBuffer.depths();
    mValues = mBuffer.values();
    mNodes = mBuffer.nodes();
}

DeepTile::DeepTile(int x0, int y0, int width, int height, TileBuffer buffer)
    : mX0(x0), mY0(y0), mWidth(width), mHeight(height), mChannels(buffer.channels()), mBuffer(std::move(buffer))
{
    mPixelStarts = mBuffer.pixelStarts();
    mDepths = mBuffer.depths();
    mValues = mBuffer.values();
    mNodes = mBuffer.nodes();
    const std::size_t pixels = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
    if (width <= 0 || height <= 0 || (mChannels != 1 && mChannels != 3) || mBuffer.pixels() != pixels ||
        mPixelStarts[0] != 0 || mPixelStarts[pixels] != mNodes) {
        DSM_THROW(ValueError, "DeepTile " << width << "x" << height << " with " << mChannels << " channels got a buffer of "
                                          << mBuffer.pixels() << " pixels and " << mNodes
                                          << " nodes: inconsistent sizes");
    }
}

DeepTile DeepTile::emptyTile(int x0, int y0, int width, int height, int channels)
{
    const std::size_t pixels = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
    TileBuffer buffer(pixels, 0, channels);
    std::fill(buffer.pixelStarts(), buffer.pixelStarts() + pixels + 1, 0u);
    return DeepTile(x0, y0, width, height, std::move(buffer));
}

std::size_t DeepTile::byteSize() const { return sizeof(DeepTile) + mBuffer.bytes(); }

std::size_t DeepTile::byteSizeFor(std::size_t pixels, std::size_t nodes, int channels)
{
    std::size_t bytes = ((pixels + 1) + nodes * (1 + static_cast<std::size_t>(channels))) * sizeof(std::uint32_t);
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    if (bytes >= MAP_DIRECT) {
        bytes = (bytes + SMALL_PAGE - 1) / SMALL_PAGE * SMALL_PAGE;
    }
#endif
    return sizeof(DeepTile) + bytes;
}

VisibilityFunction DeepTile::function(int lx, int ly) const
{
    if (lx < 0 || ly < 0 || lx >= mWidth || ly >= mHeight) {
        DSM_THROW(ValueError, "pixel (" << lx << ", " << ly << ") is outside the " << mWidth << "x" << mHeight
                                        << " tile at (" << mX0 << ", " << mY0 << ")");
    }
    return pixel(lx, ly).toFunction();
}

} // namespace dsm
