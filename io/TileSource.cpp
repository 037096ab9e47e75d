#include "io/TileSource.h"

#include "core/ByteOrder.h"
#include "core/Error.h"
#include "io/Crc32.h"
#include "io/Half.h"
#include "io/TileCodec.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <iomanip>
#include <limits>

namespace {
// A fuzzing build (libFuzzer's convention) skips the three checksums, so that mutated inputs
// reach the parsing they protect instead of all failing at the first CRC.
#ifdef FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION
constexpr bool SKIP_CHECKSUMS = true;
#else
constexpr bool SKIP_CHECKSUMS = false;
#endif
} // namespace

namespace dsm {

using namespace detail;

namespace {

const char* const REBAKE = "; the file is truncated or corrupt; re-bake it";

std::string hexBytes(const std::uint8_t* p, std::size_t n)
{
    std::ostringstream os;
    for (std::size_t i = 0; i < n; ++i) {
        os << (i ? " " : "") << std::hex << std::setw(2) << std::setfill('0') << static_cast<int>(p[i]);
    }
    return os.str();
}

bool matrixFinite(const Matrix4& m)
{
    for (const auto& row : m.m) {
        for (double v : row) {
            if (!std::isfinite(v)) {
                return false;
            }
        }
    }
    return true;
}

} // namespace

TileSource::TileSource(const std::string& path, const DtexImageEntry* image)
    : mPath(path), mLabel(image && !image->name.empty() ? path + " image '" + image->name + "'" : path),
      mBase(image ? image->offset : 0)
{
    mFd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (mFd < 0) {
        const int error = errno;
        DSM_THROW(IoError, path << ": cannot open the deep shadow map: " << std::strerror(error));
    }
    try {
        struct stat st;
        if (::fstat(mFd, &st) != 0 || !S_ISREG(st.st_mode)) {
            DSM_THROW(IoError, path << ": not a regular file");
        }
        mActualSize = static_cast<std::uint64_t>(st.st_size);
        if (image) { // an image of an image set: its bytes are the image's own file
            if (image->offset > mActualSize || image->size > mActualSize - image->offset) {
                DSM_THROW(FormatError, mLabel << ": bytes [" << image->offset << ", +" << image->size
                                              << ") are outside the file (" << mActualSize << " bytes)" << REBAKE);
            }
            mActualSize = image->size;
        }
        readHeader();
        readTable();
    } catch (...) {
        ::close(mFd);
        mFd = -1;
        throw;
    }
}

TileSource::~TileSource()
{
    if (mFd >= 0) {
        ::close(mFd);
    }
}

void TileSource::readAt(std::uint64_t offset, std::uint8_t* out, std::size_t size, const char* what) const
{
    while (size > 0) {
        const ssize_t n = ::pread(mFd, out, size, static_cast<off_t>(mBase + offset));
        if (n < 0) {
            if (errno == EINTR) {
                continue;
            }
            const int error = errno;
            DSM_THROW(IoError, mLabel << ": reading " << what << " at byte " << offset << " failed: " << std::strerror(error));
        }
        if (n == 0) { // the file shrank after it was opened
            DSM_THROW(FormatError, mLabel << ": " << what << " at byte " << offset << " ends early: expected " << size
                                         << " more bytes" << REBAKE);
        }
        out += n;
        size -= static_cast<std::size_t>(n);
        offset += static_cast<std::uint64_t>(n);
    }
}

void TileSource::readHeader()
{
    const std::string& f = mLabel;
    DtexHeader& h = mHeader;
    // 1. Magic: first, so a file of another type gets the clearest message.
    std::uint8_t fixed[DTEX_FIXED_HEADER_SIZE];
    const std::size_t magicBytes = static_cast<std::size_t>(std::min<std::uint64_t>(mActualSize, 8));
    readAt(0, fixed, magicBytes, "the magic number");
    if (magicBytes < 8 || !std::equal(DTEX_MAGIC.begin(), DTEX_MAGIC.end(), fixed)) {
        // "DSM" intact but the CR/LF/^Z bytes changed: the classic text-mode transfer damage.
        const bool mangled = magicBytes >= 4 && std::equal(DTEX_MAGIC.begin(), DTEX_MAGIC.begin() + 4, fixed);
        DSM_THROW(FormatError, f << ": not a DTEX deep shadow map: expected the magic bytes "
                                 << hexBytes(DTEX_MAGIC.data(), 8) << " at byte 0, found "
                                 << (magicBytes ? hexBytes(fixed, magicBytes) : std::string("an empty file"))
                                 << (mangled ? "; its line-ending bytes were altered by a text-mode transfer: copy the "
                                               "file again in binary mode"
                                             : ""));
    }
    if (mActualSize < DTEX_FIXED_HEADER_SIZE) {
        DSM_THROW(FormatError, f << ": the file has " << mActualSize << " bytes, fewer than the " << DTEX_FIXED_HEADER_SIZE
                                 << "-byte DTEX header" << REBAKE);
    }
    readAt(8, fixed + 8, DTEX_FIXED_HEADER_SIZE - 8, "the file header");

    // 2. Version and required features: refuse what this reader does not understand.
    h.versionMajor = getU16(fixed + dtexoffset::VERSION_MAJOR);
    h.versionMinor = getU16(fixed + dtexoffset::VERSION_MINOR);
    if (h.versionMajor != DTEX_VERSION_MAJOR) {
        DSM_THROW(FormatError, f << ": DTEX version " << h.versionMajor << "." << h.versionMinor << " at byte "
                                 << dtexoffset::VERSION_MAJOR << ", this reader reads version " << DTEX_VERSION_MAJOR
                                 << ".x" << (h.versionMajor > DTEX_VERSION_MAJOR ? "; update the software" : REBAKE));
    }
    h.featureFlags = getU32(fixed + dtexoffset::FEATURE_FLAGS);
    if (h.featureFlags & DTEX_FEATURE_IMAGE_TABLE) {
        DSM_THROW(FormatError, f << ": an image set (DTEX 1.1, several images in one file) where one map is "
                                    "expected: use one of its images (dsm info lists them)");
    }
    const std::uint32_t unknown = h.featureFlags & DTEX_REQUIRED_FEATURES_MASK & ~DTEX_KNOWN_REQUIRED_FEATURES;
    if (unknown != 0) {
        DSM_THROW(FormatError, f << ": feature flags 0x" << std::hex << h.featureFlags << " at byte " << std::dec
                                 << dtexoffset::FEATURE_FLAGS << " require unknown features (bits 0x" << std::hex << unknown
                                 << "); update the software");
    }

    // 3. Sizes of the header and the file, then the header checksum over all of it.
    h.headerSize = getU32(fixed + dtexoffset::HEADER_SIZE);
    h.fileSize = getU64(fixed + dtexoffset::FILE_SIZE);
    if (h.headerSize < DTEX_FIXED_HEADER_SIZE || h.headerSize > DTEX_MAX_HEADER_SIZE) {
        DSM_THROW(FormatError, f << ": header size " << h.headerSize << " at byte " << dtexoffset::HEADER_SIZE
                                 << ", expected " << DTEX_FIXED_HEADER_SIZE << " to " << DTEX_MAX_HEADER_SIZE << REBAKE);
    }
    if (h.fileSize != mActualSize) {
        DSM_THROW(FormatError, f << ": the header (byte " << dtexoffset::FILE_SIZE << ") says the file has " << h.fileSize
                                 << " bytes but it has " << mActualSize << REBAKE);
    }
    if (h.headerSize > mActualSize) {
        DSM_THROW(FormatError, f << ": header size " << h.headerSize << " exceeds the file size " << mActualSize << REBAKE);
    }
    std::vector<std::uint8_t> bytes(h.headerSize);
    std::copy(fixed, fixed + DTEX_FIXED_HEADER_SIZE, bytes.begin());
    if (h.headerSize > DTEX_FIXED_HEADER_SIZE) {
        readAt(DTEX_FIXED_HEADER_SIZE, bytes.data() + DTEX_FIXED_HEADER_SIZE, h.headerSize - DTEX_FIXED_HEADER_SIZE,
               "the header metadata");
    }
    const std::uint8_t* p = bytes.data();
    h.headerCrc = getU32(p + dtexoffset::HEADER_CRC);
    const std::uint32_t crc = headerChecksum(p, bytes.size());
    if (crc != h.headerCrc && !SKIP_CHECKSUMS) {
        DSM_THROW(FormatError, f << ": header checksum mismatch: byte " << dtexoffset::HEADER_CRC << " holds 0x" << std::hex
                                 << h.headerCrc << ", the header's bytes give 0x" << crc << REBAKE);
    }

    // 4. The fields, each against its limits.
    h.tableEntrySize = getU32(p + dtexoffset::TABLE_ENTRY_SIZE);
    h.dataSize = getU64(p + dtexoffset::DATA_SIZE);
    h.tableOffset = getU64(p + dtexoffset::TABLE_OFFSET);
    h.dataOffset = getU64(p + dtexoffset::DATA_OFFSET);
    h.width = getU32(p + dtexoffset::WIDTH);
    h.height = getU32(p + dtexoffset::HEIGHT);
    h.tileWidth = getU32(p + dtexoffset::TILE_WIDTH);
    h.tileHeight = getU32(p + dtexoffset::TILE_HEIGHT);
    h.tilesX = getU32(p + dtexoffset::TILES_X);
    h.tilesY = getU32(p + dtexoffset::TILES_Y);
    h.tileCount = getU32(p + dtexoffset::TILE_COUNT);
    h.channels = getU8(p + dtexoffset::CHANNELS);
    h.depthEncoding = getU8(p + dtexoffset::DEPTH_ENCODING);
    const std::uint8_t valueEncoding = getU8(p + dtexoffset::VALUE_ENCODING);
    const std::uint8_t interpretation = getU8(p + dtexoffset::INTERPRETATION);
    h.epsilon = getF32(p + dtexoffset::EPSILON);
    const std::uint32_t metadataCount = getU32(p + dtexoffset::METADATA_COUNT);
    for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) {
            h.worldToLight.m[r][c] = getF64(p + dtexoffset::WORLD_TO_LIGHT + 8 * (4 * r + c));
            h.lightToRaster.m[r][c] = getF64(p + dtexoffset::LIGHT_TO_RASTER + 8 * (4 * r + c));
        }
    }
    h.tableCrc = getU32(p + dtexoffset::TABLE_CRC);

    if (h.tableEntrySize < DTEX_TABLE_ENTRY_SIZE || h.tableEntrySize > DTEX_MAX_TABLE_ENTRY_SIZE) {
        DSM_THROW(FormatError, f << ": tile table entry size " << h.tableEntrySize << " at byte "
                                 << dtexoffset::TABLE_ENTRY_SIZE << ", expected " << DTEX_TABLE_ENTRY_SIZE << " to "
                                 << DTEX_MAX_TABLE_ENTRY_SIZE << REBAKE);
    }
    if (h.width < 1 || h.width > DTEX_MAX_IMAGE_SIDE || h.height < 1 || h.height > DTEX_MAX_IMAGE_SIDE) {
        DSM_THROW(FormatError, f << ": image size " << h.width << "x" << h.height << " at byte " << dtexoffset::WIDTH
                                 << ", expected each side in [1, " << DTEX_MAX_IMAGE_SIDE << "]" << REBAKE);
    }
    if (h.tileWidth < 1 || h.tileWidth > DTEX_MAX_TILE_SIDE || h.tileHeight < 1 || h.tileHeight > DTEX_MAX_TILE_SIDE ||
        static_cast<std::uint64_t>(h.tileWidth) * h.tileHeight > DTEX_MAX_TILE_PIXELS) {
        DSM_THROW(FormatError, f << ": tile size " << h.tileWidth << "x" << h.tileHeight << " at byte "
                                 << dtexoffset::TILE_WIDTH << ", expected sides in [1, " << DTEX_MAX_TILE_SIDE
                                 << "] and at most " << DTEX_MAX_TILE_PIXELS << " pixels" << REBAKE);
    }
    const std::uint64_t tilesX = (static_cast<std::uint64_t>(h.width) + h.tileWidth - 1) / h.tileWidth;
    const std::uint64_t tilesY = (static_cast<std::uint64_t>(h.height) + h.tileHeight - 1) / h.tileHeight;
    if (h.tilesX != tilesX || h.tilesY != tilesY || h.tileCount != tilesX * tilesY) {
        DSM_THROW(FormatError, f << ": tile grid " << h.tilesX << "x" << h.tilesY << " (" << h.tileCount
                                 << " tiles) at byte " << dtexoffset::TILES_X << ", expected " << tilesX << "x" << tilesY
                                 << " (" << tilesX * tilesY << ") for a " << h.width << "x" << h.height << " image in "
                                 << h.tileWidth << "x" << h.tileHeight << " tiles" << REBAKE);
    }
    if (h.tileCount > DTEX_MAX_TILE_COUNT) {
        DSM_THROW(FormatError, f << ": " << h.tileCount << " tiles exceed the limit of " << DTEX_MAX_TILE_COUNT << REBAKE);
    }
    if (h.channels != 1 && h.channels != 3) {
        DSM_THROW(FormatError, f << ": channel count " << static_cast<int>(h.channels) << " at byte "
                                 << dtexoffset::CHANNELS << ", expected 1 or 3" << REBAKE);
    }
    if (h.depthEncoding != 0) {
        DSM_THROW(FormatError, f << ": depth encoding " << static_cast<int>(h.depthEncoding) << " at byte "
                                 << dtexoffset::DEPTH_ENCODING << ", expected 0 (float32)" << REBAKE);
    }
    if (valueEncoding > 1) {
        DSM_THROW(FormatError, f << ": value encoding " << static_cast<int>(valueEncoding) << " at byte "
                                 << dtexoffset::VALUE_ENCODING << ", expected 0 (float32) or 1 (float16)" << REBAKE);
    }
    h.valueEncoding = static_cast<ValueEncoding>(valueEncoding);
    if (interpretation > 1) {
        DSM_THROW(FormatError, f << ": interpretation " << static_cast<int>(interpretation) << " at byte "
                                 << dtexoffset::INTERPRETATION << ", expected 0 (continuous) or 1 (discrete)" << REBAKE);
    }
    h.interpretation = interpretation == 1 ? Interpretation::Discrete : Interpretation::Continuous;
    if (!(std::isfinite(h.epsilon) && h.epsilon >= 0.0f)) {
        DSM_THROW(FormatError, f << ": compression tolerance " << h.epsilon << " at byte " << dtexoffset::EPSILON
                                 << ", expected a finite value >= 0" << REBAKE);
    }
    if (!matrixFinite(h.worldToLight) || !matrixFinite(h.lightToRaster)) {
        DSM_THROW(FormatError, f << ": the light matrices at bytes " << dtexoffset::WORLD_TO_LIGHT << "-"
                                 << dtexoffset::HEADER_CRC - 1 << " are not finite" << REBAKE);
    }

    // 5. Metadata records fill the rest of the header exactly.
    if (metadataCount > DTEX_MAX_METADATA_ENTRIES) {
        DSM_THROW(FormatError, f << ": " << metadataCount << " metadata entries at byte " << dtexoffset::METADATA_COUNT
                                 << ", expected at most " << DTEX_MAX_METADATA_ENTRIES << REBAKE);
    }
    std::size_t pos = DTEX_FIXED_HEADER_SIZE;
    for (std::uint32_t k = 0; k < metadataCount; ++k) {
        if (bytes.size() - pos < 8) {
            DSM_THROW(FormatError, f << ": metadata entry " << k << " at byte " << pos << " runs past the header end at "
                                     << bytes.size() << REBAKE);
        }
        const std::uint32_t keySize = getU32(p + pos);
        const std::uint32_t valueSize = getU32(p + pos + 4);
        if (keySize < 1 || keySize > DTEX_MAX_METADATA_KEY_BYTES || valueSize > DTEX_MAX_METADATA_VALUE_BYTES ||
            static_cast<std::uint64_t>(keySize) + valueSize > bytes.size() - pos - 8) {
            DSM_THROW(FormatError, f << ": metadata entry " << k << " at byte " << pos << " claims a " << keySize
                                     << "-byte key and a " << valueSize << "-byte value but the header has "
                                     << bytes.size() - pos - 8 << " bytes left" << REBAKE);
        }
        pos += 8;
        std::string key(reinterpret_cast<const char*>(p + pos), keySize);
        pos += keySize;
        std::string value(reinterpret_cast<const char*>(p + pos), valueSize);
        pos += valueSize;
        h.metadata.emplace_back(std::move(key), std::move(value));
    }
    if (pos != bytes.size()) {
        DSM_THROW(FormatError, f << ": the metadata ends at byte " << pos << " but the header size is " << bytes.size()
                                 << REBAKE);
    }

    // 6. Table and data region inside the file (tileCount and entry size are capped, so no overflow).
    const std::uint64_t tableBytes = static_cast<std::uint64_t>(h.tileCount) * h.tableEntrySize;
    if (h.tableOffset < h.headerSize || h.tableOffset > mActualSize || tableBytes > mActualSize - h.tableOffset) {
        DSM_THROW(FormatError, f << ": the tile table (" << h.tileCount << " entries, " << tableBytes << " bytes at byte "
                                 << h.tableOffset << ") does not fit between the header end " << h.headerSize
                                 << " and the file end " << mActualSize << REBAKE);
    }
    if (h.dataOffset < h.tableOffset + tableBytes || h.dataOffset > mActualSize) {
        DSM_THROW(FormatError, f << ": data offset " << h.dataOffset << " at byte " << dtexoffset::DATA_OFFSET
                                 << ", expected between the table end " << h.tableOffset + tableBytes << " and the file end "
                                 << mActualSize << REBAKE);
    }
    if (h.dataSize > mActualSize - h.dataOffset) {
        DSM_THROW(FormatError, f << ": data size " << h.dataSize << " at byte " << dtexoffset::DATA_SIZE << " exceeds the "
                                 << mActualSize - h.dataOffset << " bytes after the data offset" << REBAKE);
    }
}

void TileSource::readTable()
{
    const std::string& f = mLabel;
    const DtexHeader& h = mHeader;
    // Bounded by the file size (checked in readHeader) and by DTEX_MAX_TILE_COUNT entries.
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(h.tileCount) * h.tableEntrySize);
    readAt(h.tableOffset, bytes.data(), bytes.size(), "the tile table");
    const std::uint32_t crc = crc32(bytes.data(), bytes.size());
    if (crc != h.tableCrc && !SKIP_CHECKSUMS) {
        DSM_THROW(FormatError, f << ": tile table checksum mismatch: the header (byte " << dtexoffset::TABLE_CRC
                                 << ") holds 0x" << std::hex << h.tableCrc << ", the table at byte " << std::dec
                                 << h.tableOffset << " gives 0x" << std::hex << crc << REBAKE);
    }
    const std::uint32_t channels = h.channels;
    const std::uint64_t nodeBytes = 4u + channels * valueBytes(h.valueEncoding);
    mTable.resize(h.tileCount);
    std::uint64_t storedTotal = 0;
    std::vector<std::uint32_t> stored; // indices of non-empty tiles, for the overlap check
    for (std::uint32_t i = 0; i < h.tileCount; ++i) {
        const std::uint64_t entryAt = h.tableOffset + static_cast<std::uint64_t>(i) * h.tableEntrySize;
        std::uint8_t compression = 0;
        TileTableEntry e = decodeTableEntry(bytes.data() + static_cast<std::size_t>(i) * h.tableEntrySize, compression);
        const std::uint32_t tx = i % h.tilesX;
        const std::uint32_t ty = i / h.tilesX;
        if (e.tileX != tx || e.tileY != ty) {
            DSM_THROW(FormatError, f << ": tile table entry " << i << " at byte " << entryAt << " is for tile (" << e.tileX
                                     << ", " << e.tileY << "), expected (" << tx << ", " << ty << ")" << REBAKE);
        }
        const std::uint64_t w = std::min<std::uint64_t>(h.tileWidth, h.width - tx * h.tileWidth);
        const std::uint64_t ht = std::min<std::uint64_t>(h.tileHeight, h.height - ty * h.tileHeight);
        const std::uint64_t pixels = w * ht;
        // Built only on error: formatting a stream per entry would dominate opening big maps.
        auto where = [&]() {
            std::ostringstream os;
            os << f << ": tile (" << tx << ", " << ty << ") (table entry at byte " << entryAt << ")";
            return os.str();
        };
        if (compression > 2) {
            DSM_THROW(FormatError, where() << " has compression " << static_cast<int>(compression)
                                               << ", expected 0 (none), 1 (zlib) or 2 (zstd)" << REBAKE);
        }
        if (e.empty()) {
            if (e.storedSize != 0 || e.uncompressedSize != 0 || e.nodeCount != 0) {
                DSM_THROW(FormatError, where() << " is empty (offset 0) but claims " << e.storedSize << " bytes and "
                                                   << e.nodeCount << " nodes" << REBAKE);
            }
            mTable[i] = e;
            continue;
        }
        if (e.offset < h.dataOffset || e.offset > mActualSize || e.storedSize == 0 ||
            e.storedSize > mActualSize - e.offset) {
            DSM_THROW(FormatError, where() << " at byte " << e.offset << " with " << e.storedSize
                                               << " bytes lies outside the data region [" << h.dataOffset << ", "
                                               << mActualSize << ")" << REBAKE);
        }
        if ((e.compression == TileCompression::Zlib && !(h.featureFlags & DTEX_FEATURE_ZLIB_TILES)) ||
            (e.compression == TileCompression::Zstd && !(h.featureFlags & DTEX_FEATURE_ZSTD_TILES))) {
            DSM_THROW(FormatError, where() << " is " << toString(e.compression)
                                               << "-compressed but the header's feature flags do not say so" << REBAKE);
        }
        // Node counts against bytes before anything is sized from them.
        const std::uint64_t sizeCap = e.compression == TileCompression::None
                                          ? e.storedSize
                                          : std::min(DTEX_MAX_TILE_BYTES, e.storedSize * DTEX_MAX_COMPRESSION_RATIO);
        const std::uint64_t fixedBytes = tileBytes(pixels, 0, channels, h.valueEncoding);
        const std::uint64_t maxNodes = sizeCap > fixedBytes ? (sizeCap - fixedBytes) / nodeBytes : 0;
        if (e.nodeCount > maxNodes) {
            DSM_THROW(FormatError, where() << " at byte " << e.offset << " claims " << e.nodeCount << " nodes but its "
                                               << e.storedSize << " bytes hold at most " << maxNodes << REBAKE);
        }
        const std::uint64_t expected = tileBytes(pixels, e.nodeCount, channels, h.valueEncoding);
        if (e.uncompressedSize != expected || expected > DTEX_MAX_TILE_BYTES ||
            (e.compression == TileCompression::None && e.storedSize != expected)) {
            DSM_THROW(FormatError, where() << " claims " << e.uncompressedSize << " uncompressed bytes ("
                                               << e.storedSize << " stored), expected " << expected << " for " << pixels
                                               << " pixels and " << e.nodeCount << " nodes" << REBAKE);
        }
        storedTotal += e.storedSize;
        mTable[i] = e;
        stored.push_back(i);
    }
    std::sort(stored.begin(), stored.end(),
              [this](std::uint32_t a, std::uint32_t b) { return mTable[a].offset < mTable[b].offset; });
    for (std::size_t k = 1; k < stored.size(); ++k) {
        const TileTableEntry& a = mTable[stored[k - 1]];
        const TileTableEntry& b = mTable[stored[k]];
        if (a.offset + a.storedSize > b.offset) {
            DSM_THROW(FormatError, f << ": tiles (" << a.tileX << ", " << a.tileY << ") at bytes [" << a.offset << ", "
                                     << a.offset + a.storedSize << ") and (" << b.tileX << ", " << b.tileY << ") at byte "
                                     << b.offset << " overlap" << REBAKE);
        }
    }
    if (storedTotal != h.dataSize) {
        DSM_THROW(FormatError, f << ": the tiles store " << storedTotal << " bytes but the header (byte "
                                 << dtexoffset::DATA_SIZE << ") says " << h.dataSize << REBAKE);
    }
}

namespace {

// A per-thread byte buffer that only grows and is never zero-filled or copied when it does:
// its bytes are always overwritten (by a read or a decompression) before they are read. A
// std::vector would zero-fill and copy each growth, on fresh pages that are slow to touch
// the first time (a few percent of an epsilon-0 render).
class ScratchBytes
{
public:
    /// At least @a size bytes, uninitialised; earlier contents are lost.
    std::uint8_t* reserve(std::size_t size)
    {
        if (size > mCapacity) {
            const std::size_t grown = std::max(size, mCapacity + mCapacity / 2);
            mBytes.reset(); // before the new block: never both at once
            mBytes.reset(new std::uint8_t[grown]);
            mCapacity = grown;
        }
        return mBytes.get();
    }
    /// Frees the buffer if it has grown beyond @a limit bytes.
    void releaseAbove(std::size_t limit)
    {
        if (mCapacity > limit) {
            mBytes.reset();
            mCapacity = 0;
        }
    }

private:
    std::unique_ptr<std::uint8_t[]> mBytes;
    std::size_t mCapacity = 0;
};

// The checks of loadTile's fast pass, one node at a time, throwing at the first failure with
// its byte offset: run only for a pixel the fast pass found bad.
template <class Where>
[[noreturn]] void reportPixel(const std::uint8_t* p, std::uint64_t pos, std::uint32_t n, int channels,
                              std::uint32_t vb, int x, int y, const Where& where)
{
    float prev = 0.0f;
    for (std::uint32_t k = 0; k < n; ++k) {
        const float d = getF32(p + pos + 4u * k);
        if (!std::isfinite(d) || (k > 0 && d < prev)) {
            DSM_THROW(FormatError, where() << ": pixel (" << x << ", " << y << ") node " << k << " at tile byte "
                                           << pos + 4u * k << " has depth " << d
                                           << ", expected finite depths in non-decreasing order" << REBAKE);
        }
        prev = d;
    }
    pos += 4u * n;
    const std::size_t count = static_cast<std::size_t>(n) * static_cast<std::size_t>(channels);
    for (std::size_t k = 0; k < count; ++k) {
        const float v = vb == 2 ? halfToFloat(getU16(p + pos + 2u * k)) : getF32(p + pos + 4u * k);
        if (!(v >= 0.0f && v <= 1.0f)) {
            DSM_THROW(FormatError, where() << ": pixel (" << x << ", " << y << ") node "
                                           << k / static_cast<std::size_t>(channels) << " at tile byte " << pos + vb * k
                                           << " has value " << v << ", expected a value in [0, 1]" << REBAKE);
        }
    }
    DSM_THROW(FormatError, where() << ": pixel (" << x << ", " << y << ") failed a check that its nodes pass one by one"
                                   << REBAKE); // unreachable: the two passes test the same things
}

} // namespace

std::shared_ptr<const DeepTile> TileSource::loadTile(int tileX, int tileY) const
{
    return loadTile(tileX, tileY, nullptr);
}

std::shared_ptr<const DeepTile> TileSource::loadTile(int tileX, int tileY, std::vector<std::uint8_t>* storedOut) const
{
    if (tileX < 0 || tileY < 0 || tileX >= tilesX() || tileY >= tilesY()) {
        DSM_THROW(ValueError, mLabel << ": tile (" << tileX << ", " << tileY << ") is outside the " << tilesX() << "x"
                                    << tilesY() << " tile grid");
    }
    const DtexHeader& h = mHeader;
    const std::size_t index = static_cast<std::size_t>(tileY) * h.tilesX + static_cast<std::size_t>(tileX);
    const TileTableEntry& e = mTable[index];
    const int x0 = tileX * tileWidth();
    const int y0 = tileY * tileHeight();
    const int w = std::min(tileWidth(), width() - x0);
    const int ht = std::min(tileHeight(), height() - y0);
    const int channels = h.channels;
    if (e.empty()) {
        if (storedOut) {
            storedOut->clear();
        }
        return std::make_shared<const DeepTile>(DeepTile::emptyTile(x0, y0, w, ht, channels));
    }
    auto where = [&]() {
        std::ostringstream os;
        os << mLabel << ": tile (" << tileX << ", " << tileY << ") at byte " << e.offset;
        return os.str();
    };

    // 1. Stored bytes and their checksum (sizes were bounded when the table was read). Both
    //    buffers are per-thread scratch that only grows: a fresh multi-megabyte buffer per
    //    tile would be zero-filled and page-faulted in on every load, which cost more than
    //    the decompression itself on the epsilon-0 example map. A caller that keeps the
    //    stored bytes gets them in its own buffer, of exactly their size.
    static thread_local ScratchBytes storedScratch, rawScratch;
    std::uint8_t* storedBytes;
    if (storedOut) {
        storedOut->resize(static_cast<std::size_t>(e.storedSize));
        storedBytes = storedOut->data();
    } else {
        storedBytes = storedScratch.reserve(static_cast<std::size_t>(e.storedSize));
    }
    readAt(e.offset, storedBytes, static_cast<std::size_t>(e.storedSize), "a tile");
    const std::uint32_t crc = crc32(storedBytes, static_cast<std::size_t>(e.storedSize));
    if (crc != e.crc && !SKIP_CHECKSUMS) {
        DSM_THROW(FormatError, where() << ": checksum mismatch: the table holds 0x" << std::hex << e.crc
                                       << ", the tile's " << std::dec << e.storedSize << " bytes give 0x" << std::hex << crc
                                       << REBAKE);
    }
    // 2. Decompression into exactly the size the table promised.
    const std::uint8_t* p = storedBytes;
    std::uint64_t size = e.storedSize;
    if (e.compression != TileCompression::None) {
        std::uint8_t* raw = rawScratch.reserve(static_cast<std::size_t>(e.uncompressedSize));
        if (!decompressBytes(e.compression, storedBytes, static_cast<std::size_t>(e.storedSize), raw,
                             static_cast<std::size_t>(e.uncompressedSize))) {
            DSM_THROW(FormatError, where() << ": the " << toString(e.compression) << " stream of " << e.storedSize
                                           << " bytes does not decompress to the expected " << e.uncompressedSize
                                           << " bytes" << REBAKE);
        }
        p = raw;
        size = e.uncompressedSize;
    }
    // Scratch beyond 64 MiB is given back after this tile rather than kept per thread.
    struct Trim
    {
        ~Trim()
        {
            storedScratch.releaseAbove(std::size_t(64) << 20);
            rawScratch.releaseAbove(std::size_t(64) << 20);
        }
    } trim;
    // 3. Tile header.
    const std::uint64_t nodes = getU64(p);
    const std::uint32_t storedW = getU32(p + 8);
    const std::uint32_t storedH = getU32(p + 12);
    if (nodes != e.nodeCount || storedW != static_cast<std::uint32_t>(w) || storedH != static_cast<std::uint32_t>(ht)) {
        DSM_THROW(FormatError, where() << ": the tile header says " << storedW << "x" << storedH << " pixels and " << nodes
                                       << " nodes, expected " << w << "x" << ht << " and " << e.nodeCount
                                       << " (from the table)" << REBAKE);
    }
    // 4. Pixels: each offset must be where the previous record ended, so records neither
    //    overlap nor leave gaps, and every count is bounded by the bytes left.
    const std::size_t pixels = static_cast<std::size_t>(w) * static_cast<std::size_t>(ht);
    const std::uint32_t vb = valueBytes(h.valueEncoding);
    const std::uint64_t nodeBytes = 4u + static_cast<std::uint64_t>(channels) * vb;
    // Not zero-filled: every element is written below, or the tile is dropped.
    TileBuffer buffer(pixels, static_cast<std::size_t>(nodes), channels);
    std::uint32_t* starts = buffer.pixelStarts();
    float* depths = buffer.depths();
    float* values = buffer.values();
    std::uint64_t pos = DTEX_TILE_HEADER_SIZE + 8u * pixels;
    std::uint64_t nodeIndex = 0;
    for (std::size_t px = 0; px < pixels; ++px) {
        const std::uint64_t offset = getU64(p + DTEX_TILE_HEADER_SIZE + 8u * px);
        const int lx = static_cast<int>(px % static_cast<std::size_t>(w));
        const int ly = static_cast<int>(px / static_cast<std::size_t>(w));
        if (offset != pos || size - pos < 4) {
            DSM_THROW(FormatError, where() << ": pixel (" << x0 + lx << ", " << y0 + ly << ") starts at tile byte " << offset
                                           << ", expected " << pos << " (right after the previous pixel)" << REBAKE);
        }
        const std::uint32_t n = getU32(p + pos);
        pos += 4;
        if (n > nodes - nodeIndex || n * nodeBytes > size - pos) {
            DSM_THROW(FormatError, where() << ": pixel (" << x0 + lx << ", " << y0 + ly << ") at tile byte " << pos - 4
                                           << " claims " << n << " nodes but the tile has " << nodes - nodeIndex
                                           << " nodes and " << size - pos << " bytes left" << REBAKE);
        }
        starts[px] = static_cast<std::uint32_t>(nodeIndex);
        float* d = depths + nodeIndex;
        float* v = values + nodeIndex * static_cast<std::uint64_t>(channels);
        const std::size_t count = static_cast<std::size_t>(n) * static_cast<std::size_t>(channels);
        // Fast pass: decode, then check with branch-free loops the compiler vectorises; only
        // a tile that fails goes through the reporting loops below, which find the culprit.
        bool bad = false;
        for (std::uint32_t k = 0; k < n; ++k) {
            d[k] = getF32(p + pos + 4u * k);
        }
        for (std::uint32_t k = 0; k < n; ++k) {
            bad |= !(std::fabs(d[k]) <= std::numeric_limits<float>::max());
        }
        for (std::uint32_t k = 1; k < n; ++k) {
            bad |= d[k] < d[k - 1];
        }
        const std::uint64_t valuesPos = pos + 4u * n;
        if (vb == 2) {
            for (std::size_t k = 0; k < count; ++k) {
                v[k] = halfToFloat(getU16(p + valuesPos + 2u * k));
            }
        } else {
            for (std::size_t k = 0; k < count; ++k) {
                v[k] = getF32(p + valuesPos + 4u * k);
            }
        }
        for (std::size_t k = 0; k < count; ++k) {
            bad |= !(v[k] >= 0.0f && v[k] <= 1.0f);
        }
        if (bad) {
            reportPixel(p, pos, n, channels, vb, x0 + lx, y0 + ly, where);
        }
        pos += 4u * n;
        pos += vb * count;
        nodeIndex += n;
    }
    starts[pixels] = static_cast<std::uint32_t>(nodeIndex);
    // The table's uncompressed size was checked against the node count, so these hold for
    // any tile whose counts add up; they guard against counts that do not.
    if (nodeIndex != nodes || pos != size) {
        DSM_THROW(FormatError, where() << ": the pixels hold " << nodeIndex << " nodes in " << pos
                                       << " bytes, but the tile header says " << nodes << " nodes in " << size << " bytes"
                                       << REBAKE);
    }
    return std::make_shared<const DeepTile>(x0, y0, w, ht, std::move(buffer));
}

std::shared_ptr<const DeepTile> TileSource::loadTile(int index) const
{
    if (index < 0 || index >= tileCount()) {
        DSM_THROW(ValueError, mLabel << ": tile index " << index << " is outside [0, " << tileCount() << ")");
    }
    return loadTile(index % tilesX(), index / tilesX());
}

std::shared_ptr<const DeepTile> TileSource::loadTile(int index, std::vector<std::uint8_t>& stored) const
{
    if (index < 0 || index >= tileCount()) {
        DSM_THROW(ValueError, mLabel << ": tile index " << index << " is outside [0, " << tileCount() << ")");
    }
    return loadTile(index % tilesX(), index / tilesX(), &stored);
}

} // namespace dsm
