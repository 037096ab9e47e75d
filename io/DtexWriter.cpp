#include "io/DtexWriter.h"

#include "io/TemporaryFile.h"

#include "core/ByteOrder.h"
#include "core/Error.h"
#include "io/Crc32.h"
#include "io/Half.h"
#include "io/TileCodec.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>

#ifndef DSM_VERSION_STRING
#define DSM_VERSION_STRING "unknown"
#endif

namespace dsm {

using namespace detail;

namespace {

std::string errnoText(int error) { return std::strerror(error); }


} // namespace

int compressionLevelUsed(TileCompression compression, int level)
{
    return compression == TileCompression::None ? 0 : level != 0 ? level : defaultCompressionLevel(compression);
}

DtexWriter::DtexWriter(const std::string& path, const DtexWriterSettings& settings)
    : mPath(path), mSettings(settings)
{
    const DtexWriterSettings& s = mSettings;
    auto inRange = [](long long v, long long lo, long long hi) { return v >= lo && v <= hi; };
    // 1. Settings, against the same limits the reader enforces: what we write, we can read.
    if (!inRange(s.width, 1, DTEX_MAX_IMAGE_SIDE) || !inRange(s.height, 1, DTEX_MAX_IMAGE_SIDE)) {
        DSM_THROW(ValueError, path << ": image size " << s.width << "x" << s.height
                                   << " is invalid: each side must be in [1, " << DTEX_MAX_IMAGE_SIDE << "]");
    }
    if (!inRange(s.tileWidth, 1, DTEX_MAX_TILE_SIDE) || !inRange(s.tileHeight, 1, DTEX_MAX_TILE_SIDE) ||
        static_cast<long long>(s.tileWidth) * s.tileHeight > DTEX_MAX_TILE_PIXELS) {
        DSM_THROW(ValueError, path << ": tile size " << s.tileWidth << "x" << s.tileHeight << " is invalid: each side in [1, "
                                   << DTEX_MAX_TILE_SIDE << "] and at most " << DTEX_MAX_TILE_PIXELS << " pixels a tile");
    }
    if (s.channels != 1 && s.channels != 3) {
        DSM_THROW(ValueError, path << ": " << s.channels << " channels requested; a DTEX map has 1 or 3");
    }
    if (s.valueEncoding != ValueEncoding::Float32 && s.valueEncoding != ValueEncoding::Float16) {
        DSM_THROW(ValueError, path << ": unknown value encoding " << static_cast<int>(s.valueEncoding));
    }
    if (!compressionSupported(s.compression)) {
        DSM_THROW(ValueError, path << ": unknown tile compression " << static_cast<int>(s.compression));
    }
    if (s.interpretation != Interpretation::Continuous && s.interpretation != Interpretation::Discrete) {
        DSM_THROW(ValueError, path << ": unknown interpretation " << static_cast<int>(s.interpretation));
    }
    if (!s.worldToLight.isFinite() || !s.lightToRaster.isFinite()) {
        DSM_THROW(ValueError, path << ": the light matrices must be finite; worldToLight " << s.worldToLight
                                   << ", lightToRaster " << s.lightToRaster);
    }
    if (!(std::isfinite(s.epsilon) && s.epsilon >= 0.0f)) {
        DSM_THROW(ValueError, path << ": compression tolerance " << s.epsilon << " is invalid: expected a finite value >= 0");
    }
    if (s.sparseGapBytes > (1ull << 48)) {
        DSM_THROW(ValueError, path << ": sparseGapBytes " << s.sparseGapBytes << " is beyond the 2^48 a test needs");
    }
    mTilesX = (s.width + s.tileWidth - 1) / s.tileWidth;
    mTilesY = (s.height + s.tileHeight - 1) / s.tileHeight;
    const long long tileCount = static_cast<long long>(mTilesX) * mTilesY;
    if (tileCount > DTEX_MAX_TILE_COUNT) {
        DSM_THROW(ValueError, path << ": " << tileCount << " tiles of " << s.tileWidth << "x" << s.tileHeight
                                   << " exceed the format's limit of " << DTEX_MAX_TILE_COUNT << "; use larger tiles");
    }
    bool hasSoftware = false;
    for (const auto& kv : s.metadata) {
        if (kv.first.empty() || kv.first.size() > DTEX_MAX_METADATA_KEY_BYTES ||
            kv.second.size() > DTEX_MAX_METADATA_VALUE_BYTES) {
            DSM_THROW(ValueError, path << ": metadata key \"" << kv.first.substr(0, 64) << "\" (" << kv.first.size()
                                       << " bytes, value " << kv.second.size() << " bytes) is invalid: keys need 1 to "
                                       << DTEX_MAX_METADATA_KEY_BYTES << " bytes, values at most "
                                       << DTEX_MAX_METADATA_VALUE_BYTES);
        }
        hasSoftware = hasSoftware || kv.first == "software";
    }
    if (!hasSoftware) {
        mSettings.metadata.emplace_back("software", std::string("dsm ") + DSM_VERSION_STRING);
    }
    const std::uint64_t headerSize = DTEX_FIXED_HEADER_SIZE + metadataBytes(mSettings.metadata);
    if (mSettings.metadata.size() > DTEX_MAX_METADATA_ENTRIES || headerSize > DTEX_MAX_HEADER_SIZE) {
        DSM_THROW(ValueError, path << ": " << mSettings.metadata.size() << " metadata entries (" << headerSize
                                   << " header bytes) exceed the limits of " << DTEX_MAX_METADATA_ENTRIES << " entries and "
                                   << DTEX_MAX_HEADER_SIZE << " bytes");
    }
    mDataOffset = headerSize + static_cast<std::uint64_t>(tileCount) * DTEX_TABLE_ENTRY_SIZE;
    mNextOffset = mDataOffset + s.sparseGapBytes;
    const PixelRect& r = s.region;
    if (!r.empty() && (r.x0 < 0 || r.y0 < 0 || r.x1 > s.width || r.y1 > s.height)) {
        DSM_THROW(ValueError, path << ": region [" << r.x0 << ", " << r.x1 << ") x [" << r.y0 << ", " << r.y1
                                   << ") is not inside the " << s.width << "x" << s.height << " image");
    }
    mStates.assign(static_cast<std::size_t>(tileCount), TileState::Untouched);
    mTable.resize(static_cast<std::size_t>(tileCount));

    // 2. The temporary file, beside the destination so the final rename stays on one file
    //    system (and is atomic). O_EXCL with a per-process counter avoids clobbering another
    //    writer's file; 0666 lets the umask decide permissions as for any new file.
    mRemovedStale = removeStaleTemporaries(path); // a killed writer's, before adding ours
    for (int attempt = 0; attempt < 100 && mFd < 0; ++attempt) {
        mTempPath = temporaryPathFor(path);
        mFd = ::open(mTempPath.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
        if (mFd < 0 && errno != EEXIST) {
            break;
        }
    }
    if (mFd < 0) {
        const int error = errno;
        DSM_THROW(IoError, mTempPath << ": cannot create the temporary file for " << path << ": " << errnoText(error)
                                     << "; check that the directory exists and is writable");
    }
    // Tiles the region leaves out are complete (and empty) already; flushReadyTiles stores them.
    if (!r.empty()) {
        for (int i = 0; i < static_cast<int>(tileCount); ++i) {
            if (pixelsToWrite(i) == 0) {
                mStates[static_cast<std::size_t>(i)] = TileState::Done;
            }
        }
        flushReadyTiles();
    }
}

PixelRect DtexWriter::tileRect(int tileIndex) const
{
    const int x0 = tileIndex % mTilesX * mSettings.tileWidth, y0 = tileIndex / mTilesX * mSettings.tileHeight;
    return {x0, y0, std::min(mSettings.width, x0 + mSettings.tileWidth), std::min(mSettings.height, y0 + mSettings.tileHeight)};
}

std::size_t DtexWriter::pixelsToWrite(int tileIndex) const
{
    const PixelRect tile = tileRect(tileIndex);
    return static_cast<std::size_t>(mSettings.region.empty() ? tile.area() : tile.intersect(mSettings.region).area());
}

DtexWriter::~DtexWriter()
{
    if (!mFinished) {
        removeTemporary();
    }
}

void DtexWriter::removeTemporary() noexcept
{
    if (mFd >= 0) {
        ::close(mFd);
        mFd = -1;
    }
    if (!mTempPath.empty()) {
        ::unlink(mTempPath.c_str());
        mTempPath.clear();
    }
}

void DtexWriter::failIfBroken() const
{
    if (mBroken) {
        DSM_THROW(IoError, mPath << ": the writer failed earlier (" << mBrokenReason << ") and cannot continue");
    }
    if (mFinished) {
        DSM_THROW(ValueError, mPath << ": pixels written after finish()");
    }
}

void DtexWriter::checkFunction(int x, int y, const VisibilityFunction& f) const
{
    if (x < 0 || y < 0 || x >= mSettings.width || y >= mSettings.height) {
        DSM_THROW(ValueError, mPath << ": pixel (" << x << ", " << y << ") is outside the " << mSettings.width << "x"
                                    << mSettings.height << " image");
    }
    if (!mSettings.region.empty() && !mSettings.region.contains(x, y)) {
        const PixelRect& r = mSettings.region;
        DSM_THROW(ValueError, mPath << ": pixel (" << x << ", " << y << ") is outside the region [" << r.x0 << ", "
                                    << r.x1 << ") x [" << r.y0 << ", " << r.y1 << ") this writer stores");
    }
    if (f.channels() > mSettings.channels) {
        DSM_THROW(ValueError, mPath << ": pixel (" << x << ", " << y << ") has " << f.channels()
                                    << " channels but the map has " << mSettings.channels);
    }
    // The reader rejects exactly these, so never write them.
    const std::vector<float>& depths = f.depths();
    const std::vector<float>& values = f.valueData();
    for (std::size_t i = 0; i < depths.size(); ++i) {
        if (!std::isfinite(depths[i]) || (i > 0 && depths[i] < depths[i - 1])) {
            DSM_THROW(ValueError, mPath << ": pixel (" << x << ", " << y << ") node " << i << " has depth " << depths[i]
                                        << (i > 0 ? " after " : "") << (i > 0 ? std::to_string(depths[i - 1]) : "")
                                        << ": expected finite, non-decreasing depths");
        }
    }
    for (std::size_t i = 0; i < values.size(); ++i) {
        if (!(values[i] >= 0.0f && values[i] <= 1.0f)) {
            DSM_THROW(ValueError, mPath << ": pixel (" << x << ", " << y << ") node " << i / f.channels() << " has value "
                                        << values[i] << ": expected a value in [0, 1]");
        }
    }
}

void DtexWriter::writePixel(int x, int y, const VisibilityFunction& function)
{
    checkFunction(x, y, function);
    if (function.channels() != mSettings.channels) {
        VisibilityFunction rgb(mSettings.channels);
        rgb.reserve(function.size());
        for (std::size_t i = 0; i < function.size(); ++i) {
            rgb.appendUniform(function.depth(i), function.value(i));
        }
        store(x, y, std::move(rgb));
    } else {
        store(x, y, function);
    }
}

void DtexWriter::writePixel(int x, int y, VisibilityFunction&& function)
{
    if (function.channels() != mSettings.channels) {
        writePixel(x, y, static_cast<const VisibilityFunction&>(function));
        return;
    }
    checkFunction(x, y, function);
    store(x, y, std::move(function));
}

void DtexWriter::writeBucket(int x0, int y0, int w, int h, const std::vector<VisibilityFunction>& functions)
{
    if (w < 0 || h < 0 || functions.size() != static_cast<std::size_t>(w) * static_cast<std::size_t>(h)) {
        DSM_THROW(ValueError, mPath << ": a " << w << "x" << h << " bucket needs " << static_cast<long long>(w) * h
                                    << " functions, got " << functions.size());
    }
    // A bucket that is exactly one untouched tile is encoded straight from the caller's
    // functions: nothing is copied or allocated per pixel.
    const int tx = w > 0 ? x0 / mSettings.tileWidth : 0, ty = h > 0 ? y0 / mSettings.tileHeight : 0;
    const bool wholeTile = w > 0 && h > 0 && x0 >= 0 && y0 >= 0 && x0 == tx * mSettings.tileWidth &&
                           y0 == ty * mSettings.tileHeight && tx < mTilesX && ty < mTilesY &&
                           w == std::min(mSettings.tileWidth, mSettings.width - x0) &&
                           h == std::min(mSettings.tileHeight, mSettings.height - y0);
    if (wholeTile) {
        for (int j = 0; j < h; ++j) {
            for (int i = 0; i < w; ++i) {
                checkFunction(x0 + i, y0 + j, functions[static_cast<std::size_t>(j) * static_cast<std::size_t>(w) + i]);
            }
        }
        const int tileIndex = ty * mTilesX + tx;
        std::unique_lock<std::mutex> lock(mMutex);
        failIfBroken();
        if (mStates[static_cast<std::size_t>(tileIndex)] == TileState::Untouched) {
            mStates[static_cast<std::size_t>(tileIndex)] = TileState::Encoding;
            ++mEncodingCount;
            mStats.peakBufferedTiles = std::max(mStats.peakBufferedTiles, mPending.size() + mReady.size() + mEncodingCount);
            encodeAndQueue(lock, tileIndex, functions.data());
            return;
        }
    }
    for (int j = 0; j < h; ++j) {
        for (int i = 0; i < w; ++i) {
            writePixel(x0 + i, y0 + j, functions[static_cast<std::size_t>(j) * static_cast<std::size_t>(w) + i]);
        }
    }
}

template <class Function> void DtexWriter::store(int x, int y, Function&& function)
{
    const int tx = x / mSettings.tileWidth;
    const int ty = y / mSettings.tileHeight;
    const int tileIndex = ty * mTilesX + tx;
    const int x0 = tx * mSettings.tileWidth;
    const int y0 = ty * mSettings.tileHeight;
    const int w = std::min(mSettings.tileWidth, mSettings.width - x0);
    const int h = std::min(mSettings.tileHeight, mSettings.height - y0);
    const std::size_t p = static_cast<std::size_t>(y - y0) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x - x0);

    std::unique_lock<std::mutex> lock(mMutex);
    failIfBroken();
    TileState& state = mStates[static_cast<std::size_t>(tileIndex)];
    if (state == TileState::Encoding || state == TileState::Done) {
        DSM_THROW(ValueError, mPath << ": pixel (" << x << ", " << y << ") written twice (its tile is already complete)");
    }
    if (state == TileState::Untouched) {
        auto tile = std::make_unique<PendingTile>();
        const std::size_t pixels = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
        tile->pixels.assign(pixels, VisibilityFunction(mSettings.channels));
        tile->written.assign(pixels, 0);
        tile->remaining = pixels;
        if (!mSettings.region.empty()) { // pixels outside the region are empty, and done
            for (int j = y0; j < y0 + h; ++j) {
                for (int i = x0; i < x0 + w; ++i) {
                    tile->written[static_cast<std::size_t>(j - y0) * w + (i - x0)] = !mSettings.region.contains(i, j);
                }
            }
            tile->remaining = pixelsToWrite(tileIndex);
        }
        mPending.emplace(tileIndex, std::move(tile));
        state = TileState::Filling;
        mStats.peakBufferedTiles = std::max(mStats.peakBufferedTiles, mPending.size() + mReady.size() + mEncodingCount);
    }
    PendingTile& tile = *mPending[tileIndex];
    if (tile.written[p]) {
        DSM_THROW(ValueError, mPath << ": pixel (" << x << ", " << y << ") written twice");
    }
    tile.pixels[p] = std::forward<Function>(function);
    tile.written[p] = 1;
    if (--tile.remaining == 0) {
        completeTile(lock, tileIndex);
    }
}

void DtexWriter::writeStoredTile(int tileIndex, const TileTableEntry& entry, std::vector<std::uint8_t> stored)
{
    if (tileIndex < 0 || tileIndex >= static_cast<int>(mStates.size())) {
        DSM_THROW(ValueError, mPath << ": tile " << tileIndex << " is outside the " << mTilesX << "x" << mTilesY
                                    << " tile grid");
    }
    const int tx = tileIndex % mTilesX, ty = tileIndex / mTilesX;
    if (pixelsToWrite(tileIndex) != static_cast<std::size_t>(tileRect(tileIndex).area())) {
        DSM_THROW(ValueError, mPath << ": tile (" << tx << ", " << ty << ") is not wholly inside the region this writer stores");
    }
    EncodedTile tile; // an empty tile: no bytes, offset 0
    if (!entry.empty()) {
        if (stored.size() != entry.storedSize || crc32(stored.data(), stored.size()) != entry.crc ||
            entry.uncompressedSize > DTEX_MAX_TILE_BYTES) {
            DSM_THROW(ValueError, mPath << ": tile (" << tx << ", " << ty << ")'s " << stored.size()
                                        << " stored bytes do not match their table entry (" << entry.storedSize
                                        << " bytes, checksum 0x" << std::hex << entry.crc << std::dec << ")");
        }
        tile.entry = entry;
        tile.rawBytes = entry.uncompressedSize;
        tile.bytes = std::move(stored);
        tile.entry.offset = 1; // placeholder: non-empty; the real offset is set when written
    }
    tile.entry.tileX = static_cast<std::uint32_t>(tx);
    tile.entry.tileY = static_cast<std::uint32_t>(ty);
    std::lock_guard<std::mutex> lock(mMutex);
    failIfBroken();
    if (mStates[static_cast<std::size_t>(tileIndex)] != TileState::Untouched) {
        DSM_THROW(ValueError, mPath << ": tile (" << tx << ", " << ty << ") written twice");
    }
    mStates[static_cast<std::size_t>(tileIndex)] = TileState::Done;
    mReady.emplace(tileIndex, std::move(tile));
    mStats.peakBufferedTiles = std::max(mStats.peakBufferedTiles, mPending.size() + mReady.size() + mEncodingCount);
    flushReadyTiles();
}

void DtexWriter::completeTile(std::unique_lock<std::mutex>& lock, int tileIndex)
{
    mStates[static_cast<std::size_t>(tileIndex)] = TileState::Encoding;
    std::unique_ptr<PendingTile> pending = std::move(mPending[tileIndex]);
    mPending.erase(tileIndex);
    ++mEncodingCount;
    encodeAndQueue(lock, tileIndex, pending->pixels.data());
}

void DtexWriter::encodeAndQueue(std::unique_lock<std::mutex>& lock, int tileIndex, const VisibilityFunction* pixels)
{
    // Encoding and compression run outside the lock, so bake threads compress in parallel.
    lock.unlock();
    EncodedTile encoded;
    try {
        encoded = encodeTile(tileIndex, pixels);
    } catch (const std::exception& e) {
        lock.lock();
        --mEncodingCount;
        mBroken = true;
        mBrokenReason = e.what();
        throw;
    }
    lock.lock();
    --mEncodingCount;
    mReady.emplace(tileIndex, std::move(encoded));
    mStates[static_cast<std::size_t>(tileIndex)] = TileState::Done;
    flushReadyTiles();
}

std::vector<std::uint8_t> encodeRawTile(const VisibilityFunction* pixelFunctions, std::uint32_t w, std::uint32_t h,
                                        int channelCount, ValueEncoding encoding)
{
    const std::size_t pixels = static_cast<std::size_t>(w) * h;
    std::uint64_t nodes = 0;
    for (std::size_t i = 0; i < pixels; ++i) {
        nodes += pixelFunctions[i].size();
    }
    const std::uint32_t channels = static_cast<std::uint32_t>(channelCount);
    std::vector<std::uint8_t> raw(tileBytes(pixels, nodes, channels, encoding));
    std::uint8_t* p = raw.data();
    putU64(p, nodes);
    putU32(p + 8, w);
    putU32(p + 12, h);
    std::uint64_t pos = DTEX_TILE_HEADER_SIZE + 8u * pixels;
    const bool half = encoding == ValueEncoding::Float16;
    for (std::size_t i = 0; i < pixels; ++i) {
        const VisibilityFunction& f = pixelFunctions[i];
        putU64(p + DTEX_TILE_HEADER_SIZE + 8u * i, pos);
        const std::size_t n = f.size();
        putU32(p + pos, static_cast<std::uint32_t>(n));
        pos += 4;
        for (float z : f.depths()) {
            putF32(p + pos, z);
            pos += 4;
        }
        // A grey function in an RGB file stores its value in every channel.
        const int copies = f.channels() == 1 ? static_cast<int>(channels) : 1;
        for (float v : f.valueData()) {
            for (int c = 0; c < copies; ++c) {
                if (half) {
                    putU16(p + pos, floatToHalf(v));
                    pos += 2;
                } else {
                    putF32(p + pos, v);
                    pos += 4;
                }
            }
        }
    }
    return raw;
}

DtexWriter::EncodedTile DtexWriter::encodeTile(int tileIndex, const VisibilityFunction* pixelFunctions) const
{
    const DtexWriterSettings& s = mSettings;
    const int tx = tileIndex % mTilesX;
    const int ty = tileIndex / mTilesX;
    const std::uint32_t w = static_cast<std::uint32_t>(std::min(s.tileWidth, s.width - tx * s.tileWidth));
    const std::uint32_t h = static_cast<std::uint32_t>(std::min(s.tileHeight, s.height - ty * s.tileHeight));
    const std::size_t pixels = static_cast<std::size_t>(w) * h;

    EncodedTile out;
    out.entry.tileX = static_cast<std::uint32_t>(tx);
    out.entry.tileY = static_cast<std::uint32_t>(ty);
    std::uint64_t nodes = 0;
    if (pixelFunctions) {
        for (std::size_t i = 0; i < pixels; ++i) {
            nodes += pixelFunctions[i].size();
        }
    }
    if (nodes == 0) { // all pixels empty: no bytes, offset 0
        return out;
    }
    const std::uint32_t channels = static_cast<std::uint32_t>(s.channels);
    const std::uint64_t rawSize = tileBytes(pixels, nodes, channels, s.valueEncoding);
    if (rawSize > DTEX_MAX_TILE_BYTES) {
        DSM_THROW(ValueError, mPath << ": tile (" << tx << ", " << ty << ") holds " << nodes << " nodes (" << rawSize
                                    << " bytes), more than the format's " << DTEX_MAX_TILE_BYTES
                                    << "-byte limit per tile; use smaller tiles or a larger compression tolerance");
    }
    std::vector<std::uint8_t> raw = encodeRawTile(pixelFunctions, w, h, s.channels, s.valueEncoding);
    out.rawBytes = rawSize;
    out.entry.nodeCount = nodes;
    out.entry.uncompressedSize = rawSize;
    if (s.compression != TileCompression::None) {
        std::vector<std::uint8_t> packed = compressBytes(s.compression, s.compressionLevel, raw.data(), raw.size());
        // Keep it only if it helps and stays within the ratio the reader accepts.
        if (packed.size() < raw.size() && raw.size() <= packed.size() * DTEX_MAX_COMPRESSION_RATIO) {
            out.bytes = std::move(packed);
            out.entry.compression = s.compression;
        }
    }
    if (out.bytes.empty()) {
        out.bytes = std::move(raw);
    }
    out.entry.storedSize = out.bytes.size();
    out.entry.crc = crc32(out.bytes.data(), out.bytes.size());
    out.entry.offset = 1; // placeholder: non-empty; the real offset is set when written
    return out;
}

void DtexWriter::writeAt(std::uint64_t offset, const std::uint8_t* data, std::size_t size)
{
    while (size > 0) {
        const ssize_t n = ::pwrite(mFd, data, size, static_cast<off_t>(offset));
        if (n < 0) {
            if (errno == EINTR) {
                continue;
            }
            const int error = errno;
            mBroken = true;
            mBrokenReason = errnoText(error);
            DSM_THROW(IoError, mTempPath << ": writing " << size << " bytes at offset " << offset
                                         << " failed: " << errnoText(error) << "; check free disk space");
        }
        data += n;
        size -= static_cast<std::size_t>(n);
        offset += static_cast<std::uint64_t>(n);
    }
}

void DtexWriter::flushReadyTiles()
{
    for (;;) {
        if (mNextTile < static_cast<int>(mTable.size()) && !mSettings.region.empty() && pixelsToWrite(mNextTile) == 0) {
            mTable[static_cast<std::size_t>(mNextTile)] = encodeTile(mNextTile, nullptr).entry; // outside the region
            ++mStats.emptyTiles;
            ++mNextTile;
            continue;
        }
        if (mReady.empty() || mReady.begin()->first != mNextTile) {
            break;
        }
        EncodedTile& tile = mReady.begin()->second;
        if (!tile.entry.empty()) {
            tile.entry.offset = mNextOffset;
            writeAt(mNextOffset, tile.bytes.data(), tile.bytes.size());
            mNextOffset += tile.bytes.size();
            ++mStats.tilesStored;
            mStats.nodes += tile.entry.nodeCount;
            mStats.tileBytes += tile.bytes.size();
            mStats.rawTileBytes += tile.rawBytes;
        } else {
            ++mStats.emptyTiles;
        }
        mTable[static_cast<std::size_t>(mNextTile)] = tile.entry;
        mReady.erase(mReady.begin());
        ++mNextTile;
    }
}

void DtexWriter::finish()
{
    std::unique_lock<std::mutex> lock(mMutex);
    if (mFinished) {
        DSM_THROW(ValueError, mPath << ": finish() called twice");
    }
    failIfBroken();
    if (mEncodingCount > 0) {
        DSM_THROW(ValueError, mPath << ": finish() called while other threads are still writing pixels");
    }
    try {
        // 1. Remaining tiles, in order (unwritten pixels are empty).
        for (std::size_t i = static_cast<std::size_t>(mNextTile); i < mStates.size(); ++i) {
            if (mStates[i] != TileState::Done) {
                const int index = static_cast<int>(i);
                auto it = mPending.find(index);
                mReady.emplace(index, encodeTile(index, it == mPending.end() ? nullptr : it->second->pixels.data()));
                if (it != mPending.end()) {
                    mPending.erase(it);
                }
                mStates[i] = TileState::Done;
            }
            flushReadyTiles();
        }
        // 2. Table and header.
        DtexHeader h;
        const DtexWriterSettings& s = mSettings;
        h.headerSize = static_cast<std::uint32_t>(DTEX_FIXED_HEADER_SIZE + metadataBytes(s.metadata));
        h.fileSize = mNextOffset;
        h.tableOffset = h.headerSize;
        h.dataOffset = mDataOffset;
        h.width = static_cast<std::uint32_t>(s.width);
        h.height = static_cast<std::uint32_t>(s.height);
        h.tileWidth = static_cast<std::uint32_t>(s.tileWidth);
        h.tileHeight = static_cast<std::uint32_t>(s.tileHeight);
        h.tilesX = static_cast<std::uint32_t>(mTilesX);
        h.tilesY = static_cast<std::uint32_t>(mTilesY);
        h.tileCount = static_cast<std::uint32_t>(mTable.size());
        h.channels = static_cast<std::uint8_t>(s.channels);
        h.valueEncoding = s.valueEncoding;
        h.interpretation = s.interpretation;
        h.epsilon = s.epsilon;
        h.worldToLight = s.worldToLight;
        h.lightToRaster = s.lightToRaster;
        h.metadata = s.metadata;
        std::vector<std::uint8_t> table(mTable.size() * DTEX_TABLE_ENTRY_SIZE);
        for (std::size_t i = 0; i < mTable.size(); ++i) {
            const TileTableEntry& e = mTable[i];
            h.dataSize += e.storedSize;
            if (e.compression == TileCompression::Zlib) {
                h.featureFlags |= DTEX_FEATURE_ZLIB_TILES;
            } else if (e.compression == TileCompression::Zstd) {
                h.featureFlags |= DTEX_FEATURE_ZSTD_TILES;
            }
            encodeTableEntry(e, table.data() + i * DTEX_TABLE_ENTRY_SIZE);
        }
        h.tableCrc = crc32(table.data(), table.size());
        const std::vector<std::uint8_t> header = encodeHeader(h);
        // ftruncate sets the final size even when the file ends in a (test-only) hole.
        if (::ftruncate(mFd, static_cast<off_t>(h.fileSize)) != 0) {
            const int error = errno;
            DSM_THROW(IoError, mTempPath << ": cannot set the file size to " << h.fileSize << ": " << errnoText(error));
        }
        writeAt(h.tableOffset, table.data(), table.size());
        writeAt(0, header.data(), header.size());
        // 3. Sync, close, rename: the final name only ever names a complete file.
        if (s.durable && ::fsync(mFd) != 0) {
            const int error = errno;
            DSM_THROW(IoError, mTempPath << ": fsync failed: " << errnoText(error));
        }
        const int fd = mFd;
        mFd = -1;
        if (::close(fd) != 0) {
            const int error = errno;
            DSM_THROW(IoError, mTempPath << ": closing failed: " << errnoText(error));
        }
        if (std::rename(mTempPath.c_str(), mPath.c_str()) != 0) {
            const int error = errno;
            DSM_THROW(IoError, "cannot rename " << mTempPath << " to " << mPath << ": " << errnoText(error));
        }
        mTempPath.clear();
        mFinished = true;
    } catch (const std::exception& e) {
        mBroken = true;
        mBrokenReason = e.what();
        removeTemporary();
        throw;
    }
}

DtexWriter::Stats DtexWriter::stats() const
{
    std::lock_guard<std::mutex> lock(mMutex);
    return mStats;
}

} // namespace dsm
