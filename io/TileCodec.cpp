#include "io/TileCodec.h"

#include "core/Error.h"

#include <zlib.h>
#include <zstd.h>

#include <limits>
#include <memory>

namespace dsm {
namespace detail {

namespace {

// One zstd context per thread, reused: ZSTD_compress and ZSTD_decompress allocate and clear
// a fresh workspace (hundreds of KiB at level 3) on every tile. Same bytes out either way.
struct CCtxDeleter
{
    void operator()(ZSTD_CCtx* c) const { ZSTD_freeCCtx(c); }
};
struct DCtxDeleter
{
    void operator()(ZSTD_DCtx* c) const { ZSTD_freeDCtx(c); }
};

ZSTD_CCtx* threadCompressionContext()
{
    thread_local std::unique_ptr<ZSTD_CCtx, CCtxDeleter> context(ZSTD_createCCtx());
    if (!context) {
        DSM_THROW(IoError, "could not create a zstd compression context (out of memory)");
    }
    return context.get();
}

ZSTD_DCtx* threadDecompressionContext()
{
    thread_local std::unique_ptr<ZSTD_DCtx, DCtxDeleter> context(ZSTD_createDCtx());
    return context.get();
}

// zstd's level when none is asked for: 1, not the library's 3. Measured on the example's
// hair at 256^2 (bench/BenchBake.cpp, 5 rounds): the bake takes 7% less CPU (1.33 s against
// 1.23 s; zstd was 6% of it) for files 0.8% larger. `compression_level` chooses another.
constexpr int ZSTD_DEFAULT_LEVEL = 1;
constexpr int Z_DEFAULT_COMPRESSION_LEVEL = 6; // what zlib's Z_DEFAULT_COMPRESSION means

} // namespace

int defaultCompressionLevel(TileCompression compression)
{
    return compression == TileCompression::Zstd ? ZSTD_DEFAULT_LEVEL
           : compression == TileCompression::Zlib ? Z_DEFAULT_COMPRESSION_LEVEL
                                                  : 0;
}

bool compressionSupported(TileCompression compression)
{
    return compression == TileCompression::None || compression == TileCompression::Zlib ||
           compression == TileCompression::Zstd;
}

std::vector<std::uint8_t> compressBytes(TileCompression compression, int level, const std::uint8_t* data,
                                        std::size_t size)
{
    std::vector<std::uint8_t> out;
    if (compression == TileCompression::Zlib) {
        // Tiles are capped at 1 GiB, well inside uLong.
        uLongf bound = compressBound(static_cast<uLong>(size));
        out.resize(bound);
        const int rc = compress2(out.data(), &bound, data, static_cast<uLong>(size),
                                 level == 0 ? Z_DEFAULT_COMPRESSION_LEVEL : level);
        if (rc != Z_OK) {
            DSM_THROW(IoError, "zlib compression of a " << size << "-byte tile failed (code " << rc << ")");
        }
        out.resize(bound);
    } else if (compression == TileCompression::Zstd) {
        out.resize(ZSTD_compressBound(size));
        const std::size_t n =
            ZSTD_compressCCtx(threadCompressionContext(), out.data(), out.size(), data, size, level == 0 ? ZSTD_DEFAULT_LEVEL : level);
        if (ZSTD_isError(n)) {
            DSM_THROW(IoError, "zstd compression of a " << size << "-byte tile failed: " << ZSTD_getErrorName(n));
        }
        out.resize(n);
    } else {
        out.assign(data, data + size);
    }
    return out;
}

bool decompressBytes(TileCompression compression, const std::uint8_t* data, std::size_t size, std::uint8_t* out,
                     std::size_t expectedSize)
{
    if (compression == TileCompression::Zlib) {
        if (size > std::numeric_limits<uLong>::max() || expectedSize > std::numeric_limits<uLong>::max()) {
            return false;
        }
        uLongf produced = static_cast<uLongf>(expectedSize);
        uLong consumed = static_cast<uLong>(size);
        // uncompress2 reports how much input was used: trailing bytes mean a corrupt tile.
        const int rc = uncompress2(out, &produced, data, &consumed);
        return rc == Z_OK && produced == expectedSize && consumed == size;
    }
    if (compression == TileCompression::Zstd) {
        ZSTD_DCtx* context = threadDecompressionContext();
        const std::size_t n =
            context ? ZSTD_decompressDCtx(context, out, expectedSize, data, size) : ZSTD_decompress(out, expectedSize, data, size);
        return !ZSTD_isError(n) && n == expectedSize;
    }
    return false;
}

} // namespace detail
} // namespace dsm
