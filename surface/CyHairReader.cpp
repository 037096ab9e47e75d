#include "surface/CyHairReader.h"

#include "core/ByteOrder.h"
#include "core/Error.h"
#include "core/InputFile.h"

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace dsm {

namespace {

constexpr std::size_t HAIR_HEADER_SIZE = 128;
constexpr std::uint32_t HAIR_HAS_SEGMENTS = 1u << 0;
constexpr std::uint32_t HAIR_HAS_POINTS = 1u << 1;
constexpr std::uint32_t HAIR_HAS_THICKNESS = 1u << 2;
constexpr std::uint32_t HAIR_HAS_TRANSPARENCY = 1u << 3;
constexpr std::uint32_t HAIR_HAS_COLOR = 1u << 4;

std::vector<unsigned char> readWholeFile(const std::string& path, const char* what)
{
    checkInputFile(path, what);
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) {
        const int err = errno;
        DSM_THROW(IoError, "cannot open " << what << " '" << path << "': " << std::strerror(err));
    }
    // Read in chunks rather than trusting a size up front: the buffer never exceeds the data.
    std::vector<unsigned char> data;
    unsigned char buffer[1 << 16];
    for (;;) {
        const std::size_t got = std::fread(buffer, 1, sizeof buffer, f);
        data.insert(data.end(), buffer, buffer + got);
        if (got < sizeof buffer) {
            break;
        }
    }
    const bool failed = std::ferror(f) != 0;
    std::fclose(f);
    if (failed) {
        DSM_THROW(IoError, "cannot read " << what << " '" << path << "': read error");
    }
    return data;
}

} // namespace

CurveSet loadCyHair(const std::string& path, const Matrix4& transform, CurveShape shape, CurveBasis basis)
{
    const std::vector<unsigned char> data = readWholeFile(path, "hair file");
    const std::uint64_t fileSize = data.size();

    // 1. Header.
    if (fileSize < HAIR_HEADER_SIZE) {
        DSM_THROW(SceneError, "hair file '" << path << "' has " << fileSize << " bytes, less than the "
                                            << HAIR_HEADER_SIZE << "-byte header: truncated or not a .hair file");
    }
    const unsigned char* h = data.data();
    if (std::memcmp(h, "HAIR", 4) != 0) {
        DSM_THROW(SceneError, "hair file '" << path << "' does not start with \"HAIR\": not a Cem Yuksel .hair file");
    }
    const std::uint64_t strands = detail::getU32(h + 4);
    const std::uint64_t points = detail::getU32(h + 8);
    const std::uint32_t flags = detail::getU32(h + 12);
    const std::uint64_t defaultSegments = detail::getU32(h + 16);
    const float defaultThickness = detail::getF32(h + 20);
    const float defaultTransparency = detail::getF32(h + 24);
    if (!(flags & HAIR_HAS_POINTS)) {
        DSM_THROW(SceneError, "hair file '" << path << "' has no points array (flags " << flags << ")");
    }

    // 2. Array layout, checked against the file size before anything is allocated.
    std::uint64_t at = HAIR_HEADER_SIZE;
    const std::uint64_t segmentsAt = at;
    at += (flags & HAIR_HAS_SEGMENTS) ? 2 * strands : 0;
    const std::uint64_t pointsAt = at;
    at += 12 * points;
    const std::uint64_t thicknessAt = at;
    at += (flags & HAIR_HAS_THICKNESS) ? 4 * points : 0;
    const std::uint64_t transparencyAt = at;
    at += (flags & HAIR_HAS_TRANSPARENCY) ? 4 * points : 0;
    at += (flags & HAIR_HAS_COLOR) ? 12 * points : 0;
    if (at > fileSize) {
        DSM_THROW(SceneError, "hair file '" << path << "' claims " << strands << " strands and " << points
                                            << " points (flags " << flags << "), which need " << at
                                            << " bytes, but the file has " << fileSize
                                            << ": it is truncated or corrupt");
    }

    // 3. Strand lengths must account for every point exactly.
    std::uint64_t used = 0;
    std::uint64_t counted = 0; // stop early once past the point count: strands may be 2^32 - 1
    for (; counted < strands && used <= points; ++counted) {
        const std::uint64_t n =
            (flags & HAIR_HAS_SEGMENTS) ? detail::getU16(h + segmentsAt + 2 * counted) : defaultSegments;
        used += n + 1;
    }
    if (used != points) {
        DSM_THROW(SceneError, "hair file '" << path << "': its " << strands << " strands use "
                                            << (counted < strands ? "more than " : "") << used
                                            << " points but the header says " << points << "; the file is corrupt");
    }

    // 4. Strands -> control vertices and segments.
    CurveSet out;
    out.name = path;
    out.shape = shape;
    out.basis = basis;
    if (basis == CurveBasis::Bezier || basis == CurveBasis::Hermite) {
        DSM_THROW(ValueError, "hair file '" << path << "': its strands are polylines; read them as linear, B-spline "
                                            "or Catmull-Rom curves, not " << toString(basis));
    }
    const std::uint64_t span = curveSpan(basis);
    const bool hasTransparency = (flags & HAIR_HAS_TRANSPARENCY) != 0;
    out.vertices.reserve(std::size_t(points) * 4);
    out.segments.reserve(std::size_t(points));
    out.segmentStrand.reserve(std::size_t(points));
    if (hasTransparency) {
        out.vertexOpacity.reserve(std::size_t(points));
    }
    std::uint64_t first = 0;
    std::uint32_t strandIndex = 0;
    for (std::uint64_t s = 0; s < strands; ++s) {
        const std::uint64_t n = ((flags & HAIR_HAS_SEGMENTS) ? detail::getU16(h + segmentsAt + 2 * s) : defaultSegments) + 1;
        if (n >= span) {
            const std::size_t base = out.vertexCount();
            for (std::uint64_t i = first; i < first + n; ++i) {
                const unsigned char* p = h + pointsAt + 12 * i;
                const float thickness = (flags & HAIR_HAS_THICKNESS) ? detail::getF32(h + thicknessAt + 4 * i) : defaultThickness;
                out.vertices.insert(out.vertices.end(), {detail::getF32(p), detail::getF32(p + 4), detail::getF32(p + 8), 0.5f * thickness});
                if (hasTransparency) {
                    out.vertexOpacity.push_back(1.0f - detail::getF32(h + transparencyAt + 4 * i));
                }
            }
            for (std::uint64_t k = 0; k + span <= n; ++k) {
                out.segments.push_back(static_cast<std::uint32_t>(base + k));
                out.segmentStrand.push_back(strandIndex);
            }
            ++strandIndex;
        }
        first += n;
    }
    if (!hasTransparency) {
        const float o = 1.0f - defaultTransparency;
        out.opacity = {o, o, o};
    }
    if (out.segments.empty()) {
        DSM_THROW(SceneError, "hair file '" << path << "' has no strand with at least " << span
                                            << " points, so no curve segments");
    }
    transformCurves(out, transform);
    validate(out);
    return out;
}

} // namespace dsm
