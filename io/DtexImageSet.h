#pragma once
/// @file DtexImageSet.h
/// @brief Several deep shadow maps in one file (DTEX 1.1): an image table in front of
/// complete DTEX images, as Pixar's dtex API holds several images per file (the six faces
/// of a point light, the shadows of several lights). docs/FORMAT.md, "Image sets".

#include <cstdint>
#include <string>
#include <vector>

namespace dsm {

/// Required feature bit 2: the file starts with an image table, not an image. A 1.0 reader
/// refuses the file (an unknown required bit) instead of misreading it.
constexpr std::uint32_t DTEX_FEATURE_IMAGE_TABLE = 1u << 2;
constexpr std::uint16_t DTEX_IMAGE_SET_VERSION_MINOR = 1;
constexpr std::uint32_t DTEX_IMAGE_SET_HEADER_SIZE = 64; ///< the fixed part, before the entries
constexpr std::uint32_t DTEX_IMAGE_ENTRY_SIZE = 96;
constexpr std::uint32_t DTEX_IMAGE_NAME_BYTES = 64; ///< NUL-padded; names hold at most 63 bytes
constexpr std::uint32_t DTEX_MAX_IMAGES = 4096;

/// Byte offsets of the image set header's fields.
namespace dtexsetoffset {
constexpr std::size_t MAGIC = 0, VERSION_MAJOR = 8, VERSION_MINOR = 10, FEATURE_FLAGS = 12, HEADER_SIZE = 16,
                      IMAGE_ENTRY_SIZE = 20, FILE_SIZE = 24, IMAGE_COUNT = 32, HEADER_CRC = 36;
// Within an entry.
constexpr std::size_t ENTRY_OFFSET = 0, ENTRY_SIZE = 8, ENTRY_NAME = 16;
} // namespace dtexsetoffset

/// One image of a file: a complete DTEX image of @c size bytes at byte @c offset.
struct DtexImageEntry
{
    std::string name;
    std::uint64_t offset = 0;
    std::uint64_t size = 0;
};

/// @brief The images of the file at @a path: its image table, or for a single-image (1.0)
/// file one unnamed image spanning the whole file. The table is checked in full (magic,
/// version, feature bits, sizes, checksum, every entry inside the file, in order, not
/// overlapping, names terminated and unique) before anything it sizes is allocated.
/// @throw IoError if the file cannot be read; FormatError naming the field and byte offset
std::vector<DtexImageEntry> readDtexImages(const std::string& path);

/// A point light's map: six images named by the cube faces ("+x", "-x", "+y", "-y", "+z",
/// "-z", core/LightProjection.h's cubeFaceName), in that order.
bool isCubeMap(const std::vector<DtexImageEntry>& images);

/// @brief Which image of @a images @a selector names: its index ("2") or its name ("+x").
/// An empty selector is image 0.
/// @throw ValueError naming the images there are
std::size_t findDtexImage(const std::vector<DtexImageEntry>& images, const std::string& selector,
                          const std::string& path);

/// @brief Writes @a images (each a name and the path of a complete single-image DTEX file)
/// as one image set at @a output: the table, then each file's bytes unchanged, 8-byte
/// aligned. Written to a temporary file and renamed into place (io/TemporaryFile.h).
/// @throw ValueError for no images, too many, a name that is empty, longer than 63 bytes or
///        repeated, or an input that is not a single-image DTEX file; IoError on I/O failure
void writeDtexImageSet(const std::string& output, const std::vector<std::pair<std::string, std::string>>& images,
                       bool durable = true);

} // namespace dsm
