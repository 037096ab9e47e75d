#include "io/DtexImageSet.h"

#include "core/LightProjection.h"

#include "core/ByteOrder.h"
#include "core/Error.h"
#include "io/Crc32.h"
#include "io/DtexFormat.h"
#include "io/TemporaryFile.h"
#include "io/TileSource.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <memory>
#include <set>
#include <sstream>

namespace dsm {

using namespace detail;

namespace {

#ifdef FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION
constexpr bool SKIP_CHECKSUMS = true; // as TileSource: let the fuzzer past the checksum
#else
constexpr bool SKIP_CHECKSUMS = false;
#endif

const char* const CORRUPT = "; the file is truncated or corrupt";

// A file descriptor closed on every path out.
struct File
{
    int fd = -1;
    ~File()
    {
        if (fd >= 0) {
            ::close(fd);
        }
    }
};

void readFully(int fd, std::uint64_t offset, std::uint8_t* out, std::size_t size, const std::string& path,
               const char* what)
{
    while (size > 0) {
        const ssize_t n = ::pread(fd, out, size, static_cast<off_t>(offset));
        if (n < 0 && errno == EINTR) {
            continue;
        }
        if (n < 0) {
            DSM_THROW(IoError, path << ": reading " << what << " at byte " << offset << " failed: " << std::strerror(errno));
        }
        if (n == 0) {
            DSM_THROW(FormatError, path << ": " << what << " at byte " << offset << " ends early" << CORRUPT);
        }
        out += n;
        size -= static_cast<std::size_t>(n);
        offset += static_cast<std::uint64_t>(n);
    }
}

void writeFully(int fd, const std::uint8_t* data, std::size_t size, const std::string& path)
{
    while (size > 0) {
        const ssize_t n = ::write(fd, data, size);
        if (n < 0 && errno == EINTR) {
            continue;
        }
        if (n < 0) {
            DSM_THROW(IoError, path << ": writing failed: " << std::strerror(errno) << "; check free disk space");
        }
        data += n;
        size -= static_cast<std::size_t>(n);
    }
}

std::uint32_t setHeaderChecksum(std::vector<std::uint8_t> bytes)
{
    putU32(bytes.data() + dtexsetoffset::HEADER_CRC, 0);
    return crc32(bytes.data(), bytes.size());
}

} // namespace

std::vector<DtexImageEntry> readDtexImages(const std::string& path)
{
    File file;
    file.fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (file.fd < 0) {
        DSM_THROW(IoError, path << ": cannot open the deep shadow map: " << std::strerror(errno));
    }
    struct stat st;
    if (::fstat(file.fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        DSM_THROW(IoError, path << ": not a regular file");
    }
    const std::uint64_t actual = static_cast<std::uint64_t>(st.st_size);
    std::uint8_t fixed[DTEX_IMAGE_SET_HEADER_SIZE] = {};
    if (actual < 16) {
        return {{"", 0, actual}}; // too short for anything: the image reader says what is wrong
    }
    readFully(file.fd, 0, fixed, 16, path, "the file header");
    const std::uint32_t flags = getU32(fixed + dtexsetoffset::FEATURE_FLAGS);
    if (!std::equal(DTEX_MAGIC.begin(), DTEX_MAGIC.end(), fixed) || !(flags & DTEX_FEATURE_IMAGE_TABLE)) {
        return {{"", 0, actual}}; // one image (or not DTEX at all: the image reader says so)
    }
    const std::uint16_t major = getU16(fixed + dtexsetoffset::VERSION_MAJOR);
    if (major != DTEX_VERSION_MAJOR) {
        DSM_THROW(FormatError, path << ": DTEX version " << major << "." << getU16(fixed + dtexsetoffset::VERSION_MINOR)
                                    << " is not supported (this reader knows " << DTEX_VERSION_MAJOR
                                    << ".x); update the software");
    }
    const std::uint32_t unknown =
        flags & DTEX_REQUIRED_FEATURES_MASK & ~(DTEX_KNOWN_REQUIRED_FEATURES | DTEX_FEATURE_IMAGE_TABLE);
    if (unknown != 0) {
        DSM_THROW(FormatError, path << ": byte " << dtexsetoffset::FEATURE_FLAGS << ": required feature bits 0x"
                                    << std::hex << unknown << std::dec << " are unknown; update the software");
    }
    if (actual < DTEX_IMAGE_SET_HEADER_SIZE) {
        DSM_THROW(FormatError, path << ": the file has " << actual << " bytes, fewer than the image table's "
                                    << DTEX_IMAGE_SET_HEADER_SIZE << CORRUPT);
    }
    readFully(file.fd, 16, fixed + 16, DTEX_IMAGE_SET_HEADER_SIZE - 16, path, "the image table");
    const std::uint32_t headerSize = getU32(fixed + dtexsetoffset::HEADER_SIZE);
    const std::uint32_t entrySize = getU32(fixed + dtexsetoffset::IMAGE_ENTRY_SIZE);
    const std::uint64_t fileSize = getU64(fixed + dtexsetoffset::FILE_SIZE);
    const std::uint32_t count = getU32(fixed + dtexsetoffset::IMAGE_COUNT);
    if (fileSize != actual) {
        DSM_THROW(FormatError, path << ": byte " << dtexsetoffset::FILE_SIZE << ": the image table says the file has "
                                    << fileSize << " bytes but it has " << actual << CORRUPT);
    }
    if (count < 1 || count > DTEX_MAX_IMAGES) {
        DSM_THROW(FormatError, path << ": byte " << dtexsetoffset::IMAGE_COUNT << ": " << count
                                    << " images; expected 1 to " << DTEX_MAX_IMAGES << CORRUPT);
    }
    if (entrySize < DTEX_IMAGE_ENTRY_SIZE || entrySize > DTEX_MAX_TABLE_ENTRY_SIZE) {
        DSM_THROW(FormatError, path << ": byte " << dtexsetoffset::IMAGE_ENTRY_SIZE << ": image entries of "
                                    << entrySize << " bytes; expected " << DTEX_IMAGE_ENTRY_SIZE << " to "
                                    << DTEX_MAX_TABLE_ENTRY_SIZE << CORRUPT);
    }
    const std::uint64_t expectedHeader = DTEX_IMAGE_SET_HEADER_SIZE + std::uint64_t(count) * entrySize;
    if (headerSize != expectedHeader || headerSize > actual) {
        DSM_THROW(FormatError, path << ": byte " << dtexsetoffset::HEADER_SIZE << ": the image table is " << headerSize
                                    << " bytes; " << count << " entries of " << entrySize << " make "
                                    << expectedHeader << ", in a file of " << actual << CORRUPT);
    }
    // The whole table is now known to fit in the file: read and check it.
    std::vector<std::uint8_t> bytes(headerSize);
    std::copy(fixed, fixed + DTEX_IMAGE_SET_HEADER_SIZE, bytes.begin());
    readFully(file.fd, DTEX_IMAGE_SET_HEADER_SIZE, bytes.data() + DTEX_IMAGE_SET_HEADER_SIZE,
              headerSize - DTEX_IMAGE_SET_HEADER_SIZE, path, "the image entries");
    const std::uint32_t storedCrc = getU32(bytes.data() + dtexsetoffset::HEADER_CRC);
    const std::uint32_t crc = setHeaderChecksum(bytes);
    if (crc != storedCrc && !SKIP_CHECKSUMS) {
        DSM_THROW(FormatError, path << ": image table checksum mismatch: byte " << dtexsetoffset::HEADER_CRC
                                    << " holds 0x" << std::hex << storedCrc << ", the table's bytes give 0x" << crc
                                    << std::dec << CORRUPT);
    }
    std::vector<DtexImageEntry> images;
    std::set<std::string> names;
    std::uint64_t end = headerSize; // images are in order and do not overlap
    for (std::uint32_t k = 0; k < count; ++k) {
        const std::size_t at = DTEX_IMAGE_SET_HEADER_SIZE + std::size_t(k) * entrySize;
        const std::uint8_t* e = bytes.data() + at;
        DtexImageEntry image;
        image.offset = getU64(e + dtexsetoffset::ENTRY_OFFSET);
        image.size = getU64(e + dtexsetoffset::ENTRY_SIZE);
        const char* name = reinterpret_cast<const char*>(e + dtexsetoffset::ENTRY_NAME);
        const std::size_t length = strnlen(name, DTEX_IMAGE_NAME_BYTES);
        if (length == DTEX_IMAGE_NAME_BYTES || length == 0) {
            DSM_THROW(FormatError, path << ": image " << k << " (byte " << at + dtexsetoffset::ENTRY_NAME
                                        << "): its name is " << (length ? "not terminated" : "empty")
                                        << "; expected 1 to " << DTEX_IMAGE_NAME_BYTES - 1 << " bytes" << CORRUPT);
        }
        image.name.assign(name, length);
        if (!names.insert(image.name).second) {
            DSM_THROW(FormatError, path << ": image " << k << " (byte " << at + dtexsetoffset::ENTRY_NAME
                                        << "): the name '" << image.name << "' is used twice" << CORRUPT);
        }
        if (image.offset < end || image.offset > actual || image.size < DTEX_FIXED_HEADER_SIZE ||
            image.size > actual - image.offset) {
            DSM_THROW(FormatError, path << ": image " << k << " '" << image.name << "' (byte " << at
                                        << "): bytes [" << image.offset << ", +" << image.size
                                        << ") are not after the previous image (which ends at " << end
                                        << ") and inside the file (" << actual << " bytes), at least "
                                        << DTEX_FIXED_HEADER_SIZE << " long" << CORRUPT);
        }
        end = image.offset + image.size;
        images.push_back(std::move(image));
    }
    return images;
}

bool isCubeMap(const std::vector<DtexImageEntry>& images)
{
    if (images.size() != CUBE_FACES) {
        return false;
    }
    for (int f = 0; f < CUBE_FACES; ++f) {
        if (images[static_cast<std::size_t>(f)].name != cubeFaceName(f)) {
            return false;
        }
    }
    return true;
}

std::size_t findDtexImage(const std::vector<DtexImageEntry>& images, const std::string& selector,
                          const std::string& path)
{
    if (selector.empty()) {
        return 0;
    }
    for (std::size_t k = 0; k < images.size(); ++k) {
        if (images[k].name == selector) {
            return k;
        }
    }
    const bool digits = std::all_of(selector.begin(), selector.end(), [](char c) { return c >= '0' && c <= '9'; });
    if (digits && selector.size() < 6) {
        const std::size_t k = std::stoul(selector);
        if (k < images.size()) {
            return k;
        }
    }
    std::ostringstream have;
    for (std::size_t k = 0; k < images.size(); ++k) {
        have << (k ? ", " : "") << k << (images[k].name.empty() ? "" : " '" + images[k].name + "'");
    }
    DSM_THROW(ValueError, path << " has no image '" << selector << "'; it has " << images.size()
                               << (images.size() == 1 ? " image: " : " images: ") << have.str());
}

void writeDtexImageSet(const std::string& output, const std::vector<std::pair<std::string, std::string>>& images,
                       bool durable)
{
    if (images.empty() || images.size() > DTEX_MAX_IMAGES) {
        DSM_THROW(ValueError, "an image set holds 1 to " << DTEX_MAX_IMAGES << " images; got " << images.size());
    }
    // Check every input, and lay the images out, before anything is written.
    std::set<std::string> names;
    std::vector<std::uint64_t> sizes, offsets;
    std::uint32_t flags = DTEX_FEATURE_IMAGE_TABLE;
    const std::uint32_t headerSize =
        DTEX_IMAGE_SET_HEADER_SIZE + static_cast<std::uint32_t>(images.size()) * DTEX_IMAGE_ENTRY_SIZE;
    std::uint64_t end = headerSize;
    for (const auto& [name, path] : images) {
        if (name.empty() || name.size() >= DTEX_IMAGE_NAME_BYTES || name.find('\0') != std::string::npos) {
            DSM_THROW(ValueError, "image name '" << name << "' for " << path << ": expected 1 to "
                                                 << DTEX_IMAGE_NAME_BYTES - 1 << " bytes");
        }
        if (!names.insert(name).second) {
            DSM_THROW(ValueError, "image name '" << name << "' is given twice");
        }
        const std::vector<DtexImageEntry> inside = readDtexImages(path);
        if (inside.size() != 1 || !inside[0].name.empty()) {
            DSM_THROW(ValueError, path << " is itself an image set; give its images as separate files");
        }
        const TileSource source(path); // a valid single-image map, checked in full
        flags |= source.header().featureFlags & DTEX_REQUIRED_FEATURES_MASK;
        end = (end + 7) / 8 * 8;
        offsets.push_back(end);
        sizes.push_back(source.header().fileSize);
        end += source.header().fileSize;
    }

    std::vector<std::uint8_t> header(headerSize, 0);
    std::copy(DTEX_MAGIC.begin(), DTEX_MAGIC.end(), header.begin());
    putU16(header.data() + dtexsetoffset::VERSION_MAJOR, DTEX_VERSION_MAJOR);
    putU16(header.data() + dtexsetoffset::VERSION_MINOR, DTEX_IMAGE_SET_VERSION_MINOR);
    putU32(header.data() + dtexsetoffset::FEATURE_FLAGS, flags);
    putU32(header.data() + dtexsetoffset::HEADER_SIZE, headerSize);
    putU32(header.data() + dtexsetoffset::IMAGE_ENTRY_SIZE, DTEX_IMAGE_ENTRY_SIZE);
    putU64(header.data() + dtexsetoffset::FILE_SIZE, end);
    putU32(header.data() + dtexsetoffset::IMAGE_COUNT, static_cast<std::uint32_t>(images.size()));
    for (std::size_t k = 0; k < images.size(); ++k) {
        std::uint8_t* e = header.data() + DTEX_IMAGE_SET_HEADER_SIZE + k * DTEX_IMAGE_ENTRY_SIZE;
        putU64(e + dtexsetoffset::ENTRY_OFFSET, offsets[k]);
        putU64(e + dtexsetoffset::ENTRY_SIZE, sizes[k]);
        std::memcpy(e + dtexsetoffset::ENTRY_NAME, images[k].first.data(), images[k].first.size());
    }
    putU32(header.data() + dtexsetoffset::HEADER_CRC, setHeaderChecksum(header));

    removeStaleTemporaries(output);
    const std::string temporary = temporaryPathFor(output);
    File out;
    out.fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (out.fd < 0) {
        DSM_THROW(IoError, temporary << ": cannot create the image set: " << std::strerror(errno));
    }
    try {
        writeFully(out.fd, header.data(), header.size(), temporary);
        std::uint64_t written = header.size();
        std::vector<std::uint8_t> chunk(1 << 20);
        for (std::size_t k = 0; k < images.size(); ++k) {
            const std::uint8_t zeros[8] = {};
            writeFully(out.fd, zeros, static_cast<std::size_t>(offsets[k] - written), temporary);
            File in;
            in.fd = ::open(images[k].second.c_str(), O_RDONLY | O_CLOEXEC);
            if (in.fd < 0) {
                DSM_THROW(IoError, images[k].second << ": cannot open: " << std::strerror(errno));
            }
            for (std::uint64_t done = 0; done < sizes[k];) {
                const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(chunk.size(), sizes[k] - done));
                readFully(in.fd, done, chunk.data(), n, images[k].second, "an image");
                writeFully(out.fd, chunk.data(), n, temporary);
                done += n;
            }
            written = offsets[k] + sizes[k];
        }
        if (durable && ::fsync(out.fd) != 0) {
            DSM_THROW(IoError, temporary << ": syncing failed: " << std::strerror(errno));
        }
        const int fd = out.fd;
        out.fd = -1;
        if (::close(fd) != 0) {
            DSM_THROW(IoError, temporary << ": closing failed: " << std::strerror(errno));
        }
    } catch (...) {
        ::unlink(temporary.c_str());
        throw;
    }
    renameIntoPlace(temporary, output);
}

} // namespace dsm
