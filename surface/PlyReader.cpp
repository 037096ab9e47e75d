#include "surface/PlyReader.h"

#include "core/Error.h"
#include "core/InputFile.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <string_view>
#include <vector>

namespace dsm {
namespace {

// A header line longer than this, or a header longer than MAX_HEADER, is not a PLY header.
constexpr std::size_t MAX_HEADER_LINE = 64 * 1024;
constexpr std::size_t MAX_HEADER = 1024 * 1024;
// An ascii number longer than this is refused (no PLY writer prints one).
constexpr std::size_t MAX_TOKEN = 256;
constexpr std::size_t BUFFER_BYTES = 1 << 20;

enum class Type : std::uint8_t { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

unsigned typeSize(Type t)
{
    static const unsigned SIZES[] = {1, 1, 2, 2, 4, 4, 4, 8};
    return SIZES[int(t)];
}

bool isInteger(Type t) { return t < Type::Float32; }

bool parseType(std::string_view s, Type& t)
{
    struct Name
    {
        const char* name;
        Type type;
    };
    static const Name NAMES[] = {{"char", Type::Int8},     {"int8", Type::Int8},       {"uchar", Type::UInt8},
                                 {"uint8", Type::UInt8},   {"short", Type::Int16},     {"int16", Type::Int16},
                                 {"ushort", Type::UInt16}, {"uint16", Type::UInt16},   {"int", Type::Int32},
                                 {"int32", Type::Int32},   {"uint", Type::UInt32},     {"uint32", Type::UInt32},
                                 {"float", Type::Float32}, {"float32", Type::Float32}, {"double", Type::Float64},
                                 {"float64", Type::Float64}};
    for (const Name& n : NAMES) {
        if (s == n.name) {
            t = n.type;
            return true;
        }
    }
    return false;
}

// The range of an integer type, for ascii values and for alpha normalisation.
void integerRange(Type t, std::int64_t& lo, std::int64_t& hi)
{
    switch (t) {
    case Type::Int8: lo = -128, hi = 127; break;
    case Type::UInt8: lo = 0, hi = 255; break;
    case Type::Int16: lo = -32768, hi = 32767; break;
    case Type::UInt16: lo = 0, hi = 65535; break;
    case Type::Int32: lo = -2147483648LL, hi = 2147483647LL; break;
    default: lo = 0, hi = 4294967295LL; break;
    }
}

enum class Role : std::uint8_t { Skip, X, Y, Z, Alpha, Radius, Indices };

struct Property
{
    std::string name;
    Type type = Type::Float32;
    bool isList = false;
    Type countType = Type::UInt8;
    Role role = Role::Skip;
};

struct Element
{
    std::string name;
    std::uint64_t count = 0;
    std::vector<Property> properties;
};

enum class Format { Ascii, BinaryLittleEndian, BinaryBigEndian };

// The separators of ascii PLY, looked up per character on the hot path.
struct SpaceTable
{
    bool space[256] = {};
    constexpr SpaceTable()
    {
        space[int(' ')] = space[int('\t')] = space[int('\r')] = space[int('\n')] = space[int('\v')] = space[int('\f')] = true;
    }
};
constexpr SpaceTable SPACES;

inline bool isSpace(char c) { return SPACES.space[static_cast<unsigned char>(c)]; }

std::vector<std::string_view> splitWords(std::string_view line)
{
    std::vector<std::string_view> words;
    std::size_t i = 0;
    while (i < line.size()) {
        while (i < line.size() && isSpace(line[i])) {
            ++i;
        }
        const std::size_t start = i;
        while (i < line.size() && !isSpace(line[i])) {
            ++i;
        }
        if (i > start) {
            words.push_back(line.substr(start, i - start));
        }
    }
    return words;
}

/// A window onto the file, refilled by fread: only BUFFER_BYTES of the file are in memory.
class Input
{
public:
    Input(const std::string& path, std::FILE* file) : mPath(path), mFile(file), mBuffer(new char[BUFFER_BYTES]) {}

    const char* data() const { return mBuffer.get() + mPos; }
    std::size_t available() const { return mEnd - mPos; }
    void advance(std::size_t n) { mPos += n; }
    std::uint64_t offset() const { return mBase + mPos; }

    /// Makes at least @a n (<= BUFFER_BYTES) bytes available, keeping the bytes from data() on;
    /// false if the file ends first.
    bool ensure(std::size_t n)
    {
        if (mEnd - mPos >= n) {
            return true;
        }
        if (mPos > 0) {
            std::memmove(mBuffer.get(), mBuffer.get() + mPos, mEnd - mPos);
            mBase += mPos;
            mEnd -= mPos;
            mPos = 0;
        }
        while (mEnd < n && !mEof) {
            const std::size_t got = std::fread(mBuffer.get() + mEnd, 1, BUFFER_BYTES - mEnd, mFile);
            if (got == 0) {
                if (std::ferror(mFile)) {
                    const int error = errno;
                    DSM_THROW(IoError, "cannot read mesh '" << mPath << "': " << std::strerror(error));
                }
                mEof = true;
            }
            mEnd += got;
        }
        return mEnd >= n;
    }

private:
    const std::string& mPath;
    std::FILE* mFile;
    std::unique_ptr<char[]> mBuffer;
    std::size_t mPos = 0, mEnd = 0;
    std::uint64_t mBase = 0; // file offset of mBuffer[0]
    bool mEof = false;
};

struct FileCloser
{
    void operator()(std::FILE* f) const { std::fclose(f); }
};

/// The parser: header, then the elements in file order, with the place of every value known
/// for messages.
class PlyParser
{
public:
    /// @param points read a point cloud (vertices with radius and opacity, faces ignored)
    PlyParser(const std::string& path, std::FILE* file, std::uint64_t fileSize, bool points = false)
        : mPath(path), mInput(path, file), mFileSize(fileSize), mPoints(points), mWhat(points ? "point cloud" : "mesh")
    {
    }

    TriangleMesh parse();
    PointSet parsePoints();

private:
    // 1. Header.
    void readHeader();
    bool headerLine(std::string_view& line);
    [[noreturn]] void headerError(const std::string& what) const;
    void assignRoles();
    void checkSizes() const;

    // 2. Body.
    void readElement(const Element& e);
    std::int64_t readInteger(Type t);
    double readReal(Type t);
    void skipValues(Type t, std::uint64_t n);
    std::uint64_t readListCount(Type t);
    std::string_view token();
    // The next ascii token as a number's text (a leading '+' dropped), and in @a whole as
    // written, for messages; a missing token is a truncated file.
    std::string_view numberToken(std::string_view& whole);
    const char* bytes(unsigned n);
    [[noreturn]] void bodyError(const std::string& what) const;
    std::uint64_t bytesLeft() const { return mFileSize > mInput.offset() ? mFileSize - mInput.offset() : 0; }

    // 3. Result.
    void dropUnusedVertices();

    const std::string& mPath;
    Input mInput;
    std::uint64_t mFileSize;
    Format mFormat = Format::Ascii;
    std::vector<Element> mElements;
    int mVertexElement = -1, mFaceElement = -1;
    std::uint64_t mLine = 0; // the current line (ascii, header)
    std::uint64_t mHeaderBytes = 0;

    // Where the parser is, for messages.
    const Element* mElement = nullptr;
    const Property* mProperty = nullptr;
    std::uint64_t mItem = 0;

    TriangleMesh mMesh;
    std::vector<float> mAlpha;
    bool mHasAlpha = false;
    // A point cloud's: x y z radius per vertex (radius 1 without the property).
    bool mPoints = false;
    const char* mWhat = "mesh"; // for messages
    std::vector<float> mPointData;
};

[[noreturn]] void PlyParser::headerError(const std::string& what) const
{
    DSM_THROW(SceneError, mWhat << " '" << mPath << "': PLY header line " << mLine << ": " << what);
}

// Reads one header line (without its line end) into @a line; false at the end of the file.
bool PlyParser::headerLine(std::string_view& line)
{
    std::size_t len = 0;
    for (;;) {
        const char* p = mInput.data();
        const std::size_t avail = mInput.available();
        const void* nl = std::memchr(p + len, '\n', avail - len);
        if (nl) {
            len = static_cast<const char*>(nl) - p;
            break;
        }
        len = avail;
        if (len > MAX_HEADER_LINE) {
            ++mLine;
            headerError("the line is longer than " + std::to_string(MAX_HEADER_LINE) +
                        " bytes: this is not a PLY header (binary data before 'end_header'?)");
        }
        if (!mInput.ensure(len + 1)) {
            if (len == 0) {
                return false;
            }
            break; // the last line has no line end
        }
    }
    ++mLine;
    line = std::string_view(mInput.data(), len);
    const std::size_t consumed = std::min(len + 1, mInput.available());
    mInput.advance(consumed);
    mHeaderBytes += consumed;
    if (mHeaderBytes > MAX_HEADER) {
        headerError("the header is longer than " + std::to_string(MAX_HEADER) + " bytes: not a PLY mesh header");
    }
    if (!line.empty() && line.back() == '\r') {
        line.remove_suffix(1);
    }
    return true;
}

void PlyParser::readHeader()
{
    // 1. The magic: "ply" on a line of its own.
    std::string_view line;
    if (!mInput.ensure(4) || std::memcmp(mInput.data(), "ply", 3) != 0 ||
        (mInput.data()[3] != '\n' && mInput.data()[3] != '\r')) {
        DSM_THROW(SceneError, mWhat << " '" << mPath << "': not a PLY file (it does not start with the line 'ply'"
                                       << (mFileSize == 0 ? "; it is empty" : "") << ")");
    }
    headerLine(line);

    // 2. format, comment, obj_info, element and property lines up to end_header.
    bool haveFormat = false;
    for (;;) {
        if (!headerLine(line)) {
            headerError("the file ends before 'end_header': it is truncated or not a PLY file");
        }
        const std::vector<std::string_view> w = splitWords(line);
        if (w.empty()) {
            continue; // blank lines are harmless
        }
        if (w[0] == "comment" || w[0] == "obj_info") {
            continue;
        }
        if (w[0] == "end_header") {
            break;
        }
        if (w[0] == "format") {
            if (w.size() != 3 || haveFormat) {
                headerError("expected one 'format ascii|binary_little_endian|binary_big_endian 1.0', got '" +
                            std::string(line) + "'");
            }
            if (w[1] == "ascii") {
                mFormat = Format::Ascii;
            } else if (w[1] == "binary_little_endian") {
                mFormat = Format::BinaryLittleEndian;
            } else if (w[1] == "binary_big_endian") {
                mFormat = Format::BinaryBigEndian;
            } else {
                headerError("unknown format '" + std::string(w[1]) +
                            "': expected ascii, binary_little_endian or binary_big_endian");
            }
            if (w[2] != "1.0" && w[2] != "1") {
                headerError("PLY version '" + std::string(w[2]) + "' is not supported: expected 1.0");
            }
            haveFormat = true;
        } else if (w[0] == "element") {
            if (w.size() != 3) {
                headerError("expected 'element NAME COUNT', got '" + std::string(line) + "'");
            }
            Element e;
            e.name = std::string(w[1]);
            const auto r = std::from_chars(w[2].data(), w[2].data() + w[2].size(), e.count);
            if (r.ec != std::errc() || r.ptr != w[2].data() + w[2].size()) {
                headerError("element '" + e.name + "' has count '" + std::string(w[2]) +
                            "': expected a non-negative integer below 2^64");
            }
            for (const Element& other : mElements) {
                if (other.name == e.name) {
                    headerError("element '" + e.name + "' is declared twice");
                }
            }
            mElements.push_back(std::move(e));
        } else if (w[0] == "property") {
            if (mElements.empty()) {
                headerError("'property' before any 'element'");
            }
            Element& e = mElements.back();
            Property p;
            if (w.size() >= 2 && w[1] == "list") {
                if (w.size() != 5) {
                    headerError("expected 'property list COUNT_TYPE VALUE_TYPE NAME', got '" + std::string(line) + "'");
                }
                p.isList = true;
                if (!parseType(w[2], p.countType) || !isInteger(p.countType)) {
                    headerError("list '" + std::string(w[4]) + "' has count type '" + std::string(w[2]) +
                                "': expected an integer type (uchar, int, ...)");
                }
                if (!parseType(w[3], p.type)) {
                    headerError("list '" + std::string(w[4]) + "' has unknown value type '" + std::string(w[3]) + "'");
                }
                p.name = std::string(w[4]);
            } else {
                if (w.size() != 3) {
                    headerError("expected 'property TYPE NAME', got '" + std::string(line) + "'");
                }
                if (!parseType(w[1], p.type)) {
                    headerError("property '" + std::string(w[2]) + "' has unknown type '" + std::string(w[1]) +
                                "': expected char, uchar, short, ushort, int, uint, float or double");
                }
                p.name = std::string(w[2]);
            }
            for (const Property& other : e.properties) {
                if (other.name == p.name) {
                    headerError("element '" + e.name + "' declares property '" + p.name + "' twice");
                }
            }
            e.properties.push_back(std::move(p));
        } else {
            headerError("unknown header line '" + std::string(line) +
                        "': expected format, element, property, comment, obj_info or end_header");
        }
    }
    if (!haveFormat) {
        headerError("the header has no 'format' line");
    }
}

void PlyParser::assignRoles()
{
    for (std::size_t i = 0; i < mElements.size(); ++i) {
        if (mElements[i].name == "vertex") {
            mVertexElement = int(i);
        } else if (mElements[i].name == "face") {
            mFaceElement = int(i);
        }
    }
    if (mVertexElement < 0) {
        DSM_THROW(SceneError, mWhat << " '" << mPath << "': the PLY header has no 'vertex' element");
    }
    if (mFaceElement < 0 && !mPoints) {
        DSM_THROW(SceneError, mWhat << " '" << mPath
                                       << "' contains no triangles: the PLY header has no 'face' element (a point cloud?)");
    }
    Element& v = mElements[std::size_t(mVertexElement)];
    if (v.count > std::numeric_limits<std::uint32_t>::max()) {
        DSM_THROW(SceneError, mWhat << " '" << mPath << "': PLY element 'vertex' has " << v.count
                                       << " items, more than the 2^32 - 1 vertices a mesh may have");
    }
    bool have[3] = {false, false, false};
    for (Property& p : v.properties) {
        const int axis = p.name == "x" ? 0 : p.name == "y" ? 1 : p.name == "z" ? 2 : -1;
        // A point cloud's radius: `radius`, or Houdini's `pscale`; its opacity `opacity` or `alpha`.
        const bool radius = mPoints && (p.name == "radius" || p.name == "pscale");
        const bool alpha = p.name == "alpha" || (mPoints && p.name == "opacity");
        if (radius) {
            if (p.isList) {
                DSM_THROW(SceneError, mWhat << " '" << mPath << "': PLY element 'vertex' property '" << p.name
                                            << "' is a list: expected a scalar");
            }
            p.role = Role::Radius;
            continue;
        }
        if (axis >= 0 || alpha) {
            if (p.isList) {
                DSM_THROW(SceneError, mWhat << " '" << mPath << "': PLY element 'vertex' property '" << p.name
                                               << "' is a list: expected a scalar");
            }
            if (axis >= 0) {
                p.role = Role(int(Role::X) + axis);
                have[axis] = true;
            } else {
                p.role = Role::Alpha;
                mHasAlpha = true;
            }
        }
    }
    if (!have[0] || !have[1] || !have[2]) {
        DSM_THROW(SceneError, mWhat << " '" << mPath << "': PLY element 'vertex' lacks property '"
                                       << (!have[0] ? "x" : !have[1] ? "y" : "z") << "': expected x, y and z");
    }
    if (mPoints) {
        return; // faces, if any, are skipped
    }
    Element& f = mElements[std::size_t(mFaceElement)];
    bool haveIndices = false;
    for (Property& p : f.properties) {
        if (p.name == "vertex_indices" || p.name == "vertex_index") {
            if (haveIndices) {
                DSM_THROW(SceneError, mWhat << " '" << mPath
                                               << "': PLY element 'face' has both 'vertex_indices' and 'vertex_index'");
            }
            if (!p.isList || !isInteger(p.type)) {
                DSM_THROW(SceneError, mWhat << " '" << mPath << "': PLY element 'face' property '" << p.name
                                               << "' must be a list of an integer type");
            }
            p.role = Role::Indices;
            haveIndices = true;
        }
    }
    if (!haveIndices) {
        DSM_THROW(SceneError, mWhat << " '" << mPath
                                       << "': PLY element 'face' has no 'vertex_indices' list: expected one");
    }
}

// Every item needs at least its fixed bytes (binary) or two bytes a value (ascii: a digit and a
// separator): checked for all elements before a byte is allocated for them.
void PlyParser::checkSizes() const
{
    const std::uint64_t left = mFileSize > mHeaderBytes ? mFileSize - mHeaderBytes : 0;
    const std::uint64_t budget = left + (mFormat == Format::Ascii ? 1 : 0); // the last value may end the file
    std::uint64_t need = 0; // <= budget
    for (const Element& e : mElements) {
        std::uint64_t itemBytes = 0;
        for (const Property& p : e.properties) {
            itemBytes += mFormat == Format::Ascii ? 2 : typeSize(p.isList ? p.countType : p.type);
        }
        if (itemBytes == 0) {
            continue; // an element without properties has no data, whatever its count
        }
        if (e.count > (budget - need) / itemBytes) {
            DSM_THROW(SceneError, mWhat << " '" << mPath << "': the PLY header declares " << e.count << " '" << e.name
                                           << "' items of at least " << itemBytes << " bytes each, but only " << left
                                           << " bytes follow the header: the file is truncated or its header is corrupt");
        }
        need += e.count * itemBytes;
    }
}

[[noreturn]] void PlyParser::bodyError(const std::string& what) const
{
    std::ostringstream where;
    where << mWhat << " '" << mPath << "': PLY element '" << mElement->name << "' item " << mItem;
    if (mProperty) {
        where << ", property '" << mProperty->name << "'";
    }
    if (mFormat == Format::Ascii) {
        where << " (line " << mLine << ")";
    } else {
        where << " (byte offset " << mInput.offset() << ")";
    }
    DSM_THROW(SceneError, where.str() << ": " << what);
}

// The next whitespace-separated word (ascii), or an empty view at the end of the file.
std::string_view PlyParser::token()
{
    for (;;) {
        if (mInput.available() == 0 && !mInput.ensure(1)) {
            return {};
        }
        const char* p = mInput.data();
        const std::size_t avail = mInput.available();
        std::size_t i = 0;
        while (i < avail && isSpace(p[i])) {
            mLine += p[i] == '\n';
            ++i;
        }
        mInput.advance(i);
        if (i < avail) {
            break;
        }
    }
    std::size_t len = 0;
    for (;;) {
        const char* p = mInput.data();
        const std::size_t avail = mInput.available();
        while (len < avail && !isSpace(p[len])) {
            ++len;
        }
        if (len < avail) {
            break;
        }
        if (len > MAX_TOKEN) {
            bodyError("a value of more than " + std::to_string(MAX_TOKEN) + " characters: expected a number");
        }
        if (!mInput.ensure(len + 1)) {
            break; // the last value ends the file
        }
    }
    if (len > MAX_TOKEN) {
        bodyError("a value of more than " + std::to_string(MAX_TOKEN) + " characters: expected a number");
    }
    const std::string_view t(mInput.data(), len);
    mInput.advance(len);
    return t;
}

// The next @a n bytes of a binary body.
const char* PlyParser::bytes(unsigned n)
{
    if (!mInput.ensure(n)) {
        bodyError("the file ends here: it is truncated");
    }
    const char* p = mInput.data();
    mInput.advance(n);
    return p;
}

std::string shown(std::string_view t)
{
    std::string s;
    for (char c : t.substr(0, 40)) {
        s += (c >= 32 && c < 127) ? c : '?';
    }
    return t.size() > 40 ? s + "..." : s;
}

std::uint64_t loadBits(const char* p, unsigned n, bool bigEndian)
{
    std::uint64_t v = 0;
    for (unsigned i = 0; i < n; ++i) {
        const std::uint64_t b = static_cast<unsigned char>(p[bigEndian ? i : n - 1 - i]);
        v = (v << 8) | b;
    }
    return v;
}

std::string_view PlyParser::numberToken(std::string_view& whole)
{
    std::string_view s = token();
    if (s.empty()) {
        bodyError("the file ends here: it is truncated");
    }
    whole = s;
    if (s.size() > 1 && s[0] == '+') {
        s.remove_prefix(1);
    }
    return s;
}

std::int64_t PlyParser::readInteger(Type t)
{
    if (mFormat == Format::Ascii) {
        std::string_view whole;
        const std::string_view s = numberToken(whole);
        std::int64_t v = 0;
        const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
        std::int64_t lo, hi;
        integerRange(t, lo, hi);
        if (r.ec != std::errc() || r.ptr != s.data() + s.size() || v < lo || v > hi) {
            bodyError("'" + shown(whole) + "' is not an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                      "]");
        }
        return v;
    }
    const unsigned n = typeSize(t);
    const std::uint64_t bits = loadBits(bytes(n), n, mFormat == Format::BinaryBigEndian);
    switch (t) {
    case Type::Int8: return static_cast<std::int8_t>(bits);
    case Type::Int16: return static_cast<std::int16_t>(bits);
    case Type::Int32: return static_cast<std::int32_t>(bits);
    default: return static_cast<std::int64_t>(bits);
    }
}

double PlyParser::readReal(Type t)
{
    if (isInteger(t)) {
        return double(readInteger(t));
    }
    if (mFormat == Format::Ascii) {
        std::string_view whole;
        const std::string_view s = numberToken(whole);
        // A float property is parsed as a float: correctly rounded once, not twice via double.
        double v = 0;
        float f = 0;
        const auto r = t == Type::Float32 ? std::from_chars(s.data(), s.data() + s.size(), f)
                                          : std::from_chars(s.data(), s.data() + s.size(), v);
        if (r.ec == std::errc::result_out_of_range && r.ptr == s.data() + s.size()) {
            bodyError("'" + shown(whole) + "' is out of the range of " + (t == Type::Float32 ? "float" : "double"));
        }
        if (r.ec != std::errc() || r.ptr != s.data() + s.size()) {
            bodyError("'" + shown(whole) + "' is not a number");
        }
        return t == Type::Float32 ? double(f) : v;
    }
    const unsigned n = typeSize(t);
    const std::uint64_t bits = loadBits(bytes(n), n, mFormat == Format::BinaryBigEndian);
    if (t == Type::Float32) {
        const std::uint32_t b32 = static_cast<std::uint32_t>(bits);
        float f;
        std::memcpy(&f, &b32, 4);
        return f;
    }
    double d;
    std::memcpy(&d, &bits, 8);
    return d;
}

void PlyParser::skipValues(Type t, std::uint64_t n)
{
    if (mFormat == Format::Ascii) {
        for (std::uint64_t i = 0; i < n; ++i) {
            if (token().empty()) {
                bodyError("the file ends here: it is truncated");
            }
        }
        return;
    }
    std::uint64_t total = n * typeSize(t); // n was checked against the bytes left
    while (total > 0) {
        const std::size_t step = std::size_t(std::min<std::uint64_t>(total, BUFFER_BYTES));
        bytes(unsigned(step));
        total -= step;
    }
}

std::uint64_t PlyParser::readListCount(Type t)
{
    const std::int64_t n = readInteger(t);
    if (n < 0) {
        bodyError("the list has " + std::to_string(n) + " values: expected a count >= 0");
    }
    // Each value takes its size in binary, and a digit and a separator in ascii (the file's
    // last value may lack its separator).
    const std::uint64_t room = mFormat == Format::Ascii ? (bytesLeft() + 1) / 2 : bytesLeft() / typeSize(mProperty->type);
    if (std::uint64_t(n) > room) {
        bodyError("the list claims " + std::to_string(n) + " values but only " + std::to_string(bytesLeft()) +
                  " bytes are left in the file: it is truncated or corrupt");
    }
    return std::uint64_t(n);
}

void PlyParser::readElement(const Element& e)
{
    mElement = &e;
    if (e.properties.empty()) {
        return; // its items have no data, however many the header claims
    }
    const std::uint64_t vertexCount = mElements[std::size_t(mVertexElement)].count;
    const bool isVertex = &e == &mElements[std::size_t(mVertexElement)];
    for (mItem = 0; mItem < e.count; ++mItem) {
        // A vertex is gathered here and appended to the reserved arrays (no zero-fill pass).
        float xyz[3] = {0, 0, 0};
        float alpha = 1.0f, radius = 1.0f;
        for (const Property& p : e.properties) {
            mProperty = &p;
            if (!p.isList) {
                if (p.role == Role::Skip) {
                    skipValues(p.type, 1);
                    continue;
                }
                const double v = readReal(p.type);
                if (p.role == Role::Radius) {
                    radius = float(v);
                    if (!(radius >= 0.0f) || !std::isfinite(radius)) {
                        std::ostringstream text;
                        text << "the radius " << v << " is not a finite number >= 0";
                        bodyError(text.str());
                    }
                    continue;
                }
                if (p.role == Role::Alpha) {
                    if (isInteger(p.type)) {
                        std::int64_t lo, hi;
                        integerRange(p.type, lo, hi);
                        alpha = float(v) / float(hi);
                    } else {
                        alpha = float(v);
                    }
                    if (mPoints && !(alpha >= 0.0f && alpha <= 1.0f)) {
                        std::ostringstream text;
                        text << "the opacity " << v << " is not in [0, 1]";
                        bodyError(text.str());
                    }
                    continue;
                }
                const float f = float(v);
                if (!std::isfinite(f)) {
                    std::ostringstream text;
                    text << "the coordinate " << v << " is not a finite float";
                    bodyError(text.str());
                }
                xyz[int(p.role) - int(Role::X)] = f;
                continue;
            }
            const std::uint64_t n = readListCount(p.countType);
            if (p.role != Role::Indices) {
                skipValues(p.type, n);
                continue;
            }
            if (n < 3) {
                bodyError("the face has " + std::to_string(n) + " vertices: expected at least 3");
            }
            // A polygon becomes the fan (v0, v[k-1], v[k]), as assimp triangulates it.
            std::uint32_t first = 0, previous = 0;
            for (std::uint64_t k = 0; k < n; ++k) {
                const std::int64_t index = readInteger(p.type);
                if (index < 0 || std::uint64_t(index) >= vertexCount) {
                    bodyError("vertex index " + std::to_string(index) + " (value " + std::to_string(k) +
                              " of the list) is out of range: the file has " + std::to_string(vertexCount) +
                              " vertices");
                }
                const std::uint32_t i = std::uint32_t(index);
                if (k == 0) {
                    first = i;
                } else if (k >= 2) {
                    mMesh.triangles.push_back(first);
                    mMesh.triangles.push_back(previous);
                    mMesh.triangles.push_back(i);
                }
                previous = i;
            }
        }
        mProperty = nullptr;
        if (isVertex && mPoints) {
            mPointData.insert(mPointData.end(), {xyz[0], xyz[1], xyz[2], radius});
            if (mHasAlpha) {
                mAlpha.push_back(alpha);
            }
        } else if (isVertex) {
            mMesh.positions.insert(mMesh.positions.end(), xyz, xyz + 3);
            if (mHasAlpha) {
                mAlpha.push_back(alpha);
            }
        }
    }
}

// assimp's importer keeps only the vertices faces use; so do we, in order and in place.
void PlyParser::dropUnusedVertices()
{
    const std::size_t n = mMesh.vertexCount();
    constexpr std::uint32_t UNUSED = std::numeric_limits<std::uint32_t>::max();
    std::vector<std::uint32_t> remap(n, UNUSED);
    for (std::uint32_t i : mMesh.triangles) {
        remap[i] = 0;
    }
    std::uint32_t used = 0;
    for (std::size_t v = 0; v < n; ++v) {
        if (remap[v] == UNUSED) {
            continue;
        }
        remap[v] = used;
        if (used != v) {
            std::memcpy(&mMesh.positions[3 * std::size_t(used)], &mMesh.positions[3 * v], 3 * sizeof(float));
            if (mHasAlpha) {
                mAlpha[used] = mAlpha[v];
            }
        }
        ++used;
    }
    if (used == n) {
        return;
    }
    for (std::uint32_t& i : mMesh.triangles) {
        i = remap[i];
    }
    mMesh.positions.resize(3 * std::size_t(used));
    if (mHasAlpha) {
        mAlpha.resize(used);
    }
}

TriangleMesh PlyParser::parse()
{
    // 1. The header, its roles and its counts against the file's size.
    readHeader();
    assignRoles();
    checkSizes();

    // 2. The final arrays, sized from the checked counts.
    mMesh.name = mPath;
    const Element& vertex = mElements[std::size_t(mVertexElement)];
    const Element& face = mElements[std::size_t(mFaceElement)];
    mMesh.positions.reserve(3 * std::size_t(vertex.count));
    if (mHasAlpha) {
        mAlpha.reserve(std::size_t(vertex.count));
    }
    std::uint64_t triangleBytes = mFormat == Format::Ascii ? 8 : 0;
    if (mFormat != Format::Ascii) {
        for (const Property& p : face.properties) {
            triangleBytes += p.isList ? typeSize(p.countType) + (p.role == Role::Indices ? 3 * typeSize(p.type) : 0)
                                      : typeSize(p.type);
        }
    }
    const std::uint64_t left = mFileSize > mHeaderBytes ? mFileSize - mHeaderBytes : 0;
    mMesh.triangles.reserve(3 * std::size_t(std::min<std::uint64_t>(face.count, left / triangleBytes + 1)));

    // 3. The elements, in file order.
    mLine += 1; // ascii data starts on the line after end_header
    for (const Element& e : mElements) {
        readElement(e);
    }

    // 4. As assimp gave it: used vertices only, alpha only if it says something.
    if (mMesh.triangles.empty()) {
        DSM_THROW(SceneError, mWhat << " '" << mPath << "' contains no triangles (" << face.count
                                       << " faces); expected a surface mesh");
    }
    dropUnusedVertices();
    if (mHasAlpha && std::any_of(mAlpha.begin(), mAlpha.end(), [](float a) { return !(a >= 1.0f); })) {
        mMesh.vertexOpacity = std::move(mAlpha);
    }
    return std::move(mMesh);
}

PointSet PlyParser::parsePoints()
{
    readHeader();
    assignRoles();
    checkSizes();
    const Element& vertex = mElements[std::size_t(mVertexElement)];
    mPointData.reserve(4 * std::size_t(vertex.count));
    if (mHasAlpha) {
        mAlpha.reserve(std::size_t(vertex.count));
    }
    mLine += 1; // ascii data starts on the line after end_header
    for (const Element& e : mElements) { // elements before the vertices are read past, those after not at all
        readElement(e);
        if (&e == &vertex) {
            break;
        }
    }
    if (mPointData.empty()) {
        DSM_THROW(SceneError, mWhat << " '" << mPath << "' has no points (its 'vertex' element is empty)");
    }
    PointSet points;
    points.name = mPath;
    points.points = std::move(mPointData);
    if (mHasAlpha && std::any_of(mAlpha.begin(), mAlpha.end(), [](float a) { return a < 1.0f; })) {
        points.pointOpacity = std::move(mAlpha);
    }
    return points;
}

} // namespace

TriangleMesh readPly(const std::string& path)
{
    const std::uint64_t size = checkInputFile(path, "mesh");
    std::unique_ptr<std::FILE, FileCloser> file(std::fopen(path.c_str(), "rb"));
    if (!file) {
        const int error = errno;
        DSM_THROW(IoError, "cannot open mesh '" << path << "': " << std::strerror(error));
    }
    PlyParser parser(path, file.get(), size);
    return parser.parse();
}

PointSet readPlyPoints(const std::string& path)
{
    const std::uint64_t size = checkInputFile(path, "point cloud");
    std::unique_ptr<std::FILE, FileCloser> file(std::fopen(path.c_str(), "rb"));
    if (!file) {
        const int error = errno;
        DSM_THROW(IoError, "cannot open point cloud '" << path << "': " << std::strerror(error));
    }
    PlyParser parser(path, file.get(), size, true);
    return parser.parsePoints();
}

} // namespace dsm
