// PlyReader.h on files the tests assemble value by value: ascii and both binary byte orders,
// every scalar type, unknown elements and properties, and malformed files of every kind.

#include "core/Error.h"
#include "surface/Geometry.h"
#include "surface/MeshLoader.h"
#include "surface/PlyReader.h"

#include "SurfaceTestUtil.h"

#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>
#include <tuple>
#include <unistd.h>
#include <vector>

using namespace dsm;
using dsm::test::TempFiles;
using dsm::test::tmpPath;
using dsm::test::writeFile;

namespace {

// ---------------------------------------------------------------------------------------------
// A PLY writer: elements of typed properties, each item a list of values per property.

struct Prop
{
    std::string type; ///< value type, as the header names it
    std::string name;
    std::string countType; ///< non-empty for a list
};

struct Elem
{
    std::string name;
    std::vector<Prop> props;
    std::vector<std::vector<std::vector<double>>> items; ///< item -> property -> values
};

bool isFloatType(const std::string& t) { return t == "float" || t == "float32" || t == "double" || t == "float64"; }

unsigned sizeOfType(const std::string& t)
{
    if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") {
        return 1;
    }
    if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") {
        return 2;
    }
    if (t == "double" || t == "float64") {
        return 8;
    }
    return 4;
}

void putValue(std::string& out, const std::string& format, const std::string& type, double v)
{
    if (format == "ascii") {
        char text[64];
        if (isFloatType(type)) {
            std::snprintf(text, sizeof text, "%.17g", v);
        } else {
            std::snprintf(text, sizeof text, "%lld", static_cast<long long>(v));
        }
        out += text;
        return;
    }
    const unsigned n = sizeOfType(type);
    std::uint64_t bits = 0;
    if (type == "float" || type == "float32") {
        const float f = float(v);
        std::uint32_t b;
        std::memcpy(&b, &f, 4);
        bits = b;
    } else if (n == 8) {
        std::memcpy(&bits, &v, 8);
    } else {
        bits = static_cast<std::uint64_t>(static_cast<std::int64_t>(v)); // two's complement, truncated below
    }
    const bool big = format == "binary_big_endian";
    for (unsigned i = 0; i < n; ++i) {
        const unsigned shift = 8 * (big ? n - 1 - i : i);
        out.push_back(char((bits >> shift) & 0xFF));
    }
}

std::string plyHeader(const std::vector<Elem>& elems, const std::string& format)
{
    std::string h = "ply\nformat " + format + " 1.0\ncomment written by TestPlyReader\nobj_info a test mesh\n";
    for (const Elem& e : elems) {
        h += "element " + e.name + " " + std::to_string(e.items.size()) + "\n";
        for (const Prop& p : e.props) {
            h += p.countType.empty() ? "property " + p.type + " " + p.name + "\n"
                                     : "property list " + p.countType + " " + p.type + " " + p.name + "\n";
        }
    }
    return h + "end_header\n";
}

std::string plyBytes(const std::vector<Elem>& elems, const std::string& format)
{
    std::string out = plyHeader(elems, format);
    for (const Elem& e : elems) {
        for (const auto& item : e.items) {
            for (std::size_t p = 0; p < e.props.size(); ++p) {
                const Prop& prop = e.props[p];
                if (!prop.countType.empty()) {
                    putValue(out, format, prop.countType, double(item[p].size()));
                    if (format == "ascii") {
                        out += ' ';
                    }
                }
                for (std::size_t k = 0; k < item[p].size(); ++k) {
                    putValue(out, format, prop.type, item[p][k]);
                    if (format == "ascii" && k + 1 < item[p].size()) {
                        out += ' ';
                    }
                }
                if (format == "ascii") {
                    out += p + 1 < e.props.size() ? ' ' : '\n';
                }
            }
        }
    }
    return out;
}

// The test mesh: a triangle and a quad over 5 vertices with alpha, with unknown properties in
// both elements (a scalar and a list each) and an unknown element between them.
//   v0 (0, 0, 0) alpha 255    v1 (1, 0, 0) alpha 51    v2 (0, 1, 0) alpha 0
//   v3 (2, 0.5, -1) alpha 102 v4 (2.25, 1, -3) alpha 204
//   faces (0 1 2) and (1 3 4 2)
const std::vector<float> POSITIONS{0, 0, 0, 1, 0, 0, 0, 1, 0, 2, 0.5f, -1, 2.25f, 1, -3};
// The quad (1 3 4 2) is the fan (1 3 4), (1 4 2), as assimp triangulates it.
const std::vector<std::uint32_t> TRIANGLES{0, 1, 2, 1, 3, 4, 1, 4, 2};
// uchar alpha is divided by 255 (in float, as assimp does): 51 -> 0.2, 102 -> 0.4, 204 -> 0.8.
const std::vector<float> ALPHA{1.0f, 51.0f / 255.0f, 0.0f, 102.0f / 255.0f, 204.0f / 255.0f};

Elem vertexElement(const std::string& xType = "double", const std::string& alphaType = "uchar")
{
    Elem v{"vertex",
           {{xType, "x", ""}, {"float", "y", ""}, {"short", "z", ""}, {"float", "nx", ""}, {"float", "tags", "uchar"}},
           {}};
    if (!alphaType.empty()) {
        v.props.push_back({alphaType, "alpha", ""});
    }
    const double alpha[] = {255, 51, 0, 102, 204};
    for (int i = 0; i < 5; ++i) {
        std::vector<std::vector<double>> item{{POSITIONS[3 * i]}, {POSITIONS[3 * i + 1]}, {POSITIONS[3 * i + 2]},
                                              {0.5}, std::vector<double>(std::size_t(i), 7.0)};
        if (!alphaType.empty()) {
            item.push_back({isFloatType(alphaType) ? alpha[i] / 255.0 : alpha[i]});
        }
        v.items.push_back(item);
    }
    return v;
}

Elem materialElement() { return {"material", {{"uchar", "red", ""}, {"float", "shininess", ""}}, {{{1}, {2.5}}, {{3}, {4.5}}}}; }

Elem faceElement(const std::string& countType = "uchar", const std::string& indexType = "int")
{
    return {"face",
            {{"uchar", "flags", ""}, {indexType, "vertex_indices", countType}, {"float", "corner_data", "uchar"}},
            {{{1}, {0, 1, 2}, {0, 0, 1, 0, 0, 1}}, {{2}, {1, 3, 4, 2}, {}}}};
}

std::vector<Elem> testMesh() { return {vertexElement(), materialElement(), faceElement()}; }

const char* const FORMATS[] = {"ascii", "binary_little_endian", "binary_big_endian"};

/// Whether @a f throws SceneError naming @a path and containing @a part; says why not.
template <typename F>
bool refused(F&& f, const std::string& path, const std::string& part)
{
    try {
        f();
    } catch (const SceneError& e) {
        const std::string m = e.what();
        if (m.find(path) != std::string::npos && m.find(part) != std::string::npos) {
            return true;
        }
        FAIL_CHECK("message '" << m << "' lacks the path or '" << part << "'");
        return false;
    } catch (const std::exception& e) {
        FAIL_CHECK("expected a SceneError, got '" << e.what() << "'");
        return false;
    }
    FAIL_CHECK("no error for '" << part << "'");
    return false;
}

/// One corner per triangle vertex, (x, y, z, alpha): compares meshes whatever their vertex order.
std::vector<std::array<float, 4>> sortedCorners(const TriangleMesh& m)
{
    std::vector<std::array<float, 12>> tris;
    for (std::size_t t = 0; t < m.triangles.size(); t += 3) {
        std::array<float, 12> tri{};
        for (int k = 0; k < 3; ++k) {
            const std::uint32_t v = m.triangles[t + std::size_t(k)];
            for (int c = 0; c < 3; ++c) {
                tri[std::size_t(4 * k + c)] = m.positions[3 * v + std::size_t(c)];
            }
            tri[std::size_t(4 * k + 3)] = m.vertexOpacity.empty() ? 1.0f : m.vertexOpacity[v];
        }
        tris.push_back(tri);
    }
    std::sort(tris.begin(), tris.end());
    std::vector<std::array<float, 4>> corners;
    for (const auto& tri : tris) {
        for (int k = 0; k < 3; ++k) {
            corners.push_back({tri[std::size_t(4 * k)], tri[std::size_t(4 * k + 1)], tri[std::size_t(4 * k + 2)],
                               tri[std::size_t(4 * k + 3)]});
        }
    }
    return corners;
}

} // namespace

TEST_CASE("readPly: a hand-written ascii file gives the exact arrays", "[surface][ply]")
{
    TempFiles files;
    const std::string path = files.add("hand.ply");
    writeFile(path, "ply\r\nformat ascii 1.0\ncomment made by hand\nobj_info nothing\n"
                    "element vertex 5\nproperty double x\nproperty float y\nproperty short z\nproperty float nx\n"
                    "property list uchar float tags\nproperty uchar alpha\n"
                    "element material 2\nproperty uchar red\nproperty float shininess\n"
                    "element face 2\nproperty uchar flags\nproperty list uchar int vertex_indices\n"
                    "property list uchar float corner_data\nend_header\n"
                    "0 0 0 0.5 0 255\n1 0 0 0.5 1 7 51\n0 1 0 0.5 2 7 7 0\n2 0.5 -1 0.5 3 7 7 7 102\n"
                    "2.25 +1 -3 .5e0 4 7 7 7 7 204\n"
                    "1 2.5\n3 4.5\n"
                    "1 3 0 1 2 6 0 0 1 0 0 1\n2 4 1 3 4 2 0\n");
    const TriangleMesh m = readPly(path);
    CHECK(m.name == path);
    CHECK(m.positions == POSITIONS);
    CHECK(m.triangles == TRIANGLES);
    CHECK(m.vertexOpacity == ALPHA);
    CHECK(m.quads.empty());
}

TEST_CASE("readPly: the same mesh in ascii, little- and big-endian binary gives identical arrays",
          "[surface][ply]")
{
    TempFiles files;
    for (const char* format : FORMATS) {
        INFO(format);
        const std::string path = files.add(std::string(format) + ".ply");
        writeFile(path, plyBytes(testMesh(), format));
        const TriangleMesh m = readPly(path);
        CHECK(m.positions == POSITIONS);
        CHECK(m.triangles == TRIANGLES);
        CHECK(m.vertexOpacity == ALPHA);
    }
}

TEST_CASE("readPly: elements in any order, float alpha, opaque or no alpha", "[surface][ply]")
{
    TempFiles files;
    for (const char* format : FORMATS) {
        INFO(format);
        // Faces before vertices: indices are checked against the header's vertex count.
        const std::string reversed = files.add("reversed.ply");
        writeFile(reversed, plyBytes({faceElement(), materialElement(), vertexElement()}, format));
        const TriangleMesh r = readPly(reversed);
        CHECK(r.positions == POSITIONS);
        CHECK(r.triangles == TRIANGLES);
        CHECK(r.vertexOpacity == ALPHA);

        // A float alpha is taken as it is (so 51 / 255.0 in double, rounded to float).
        const std::string floatAlpha = files.add("float_alpha.ply");
        writeFile(floatAlpha, plyBytes({vertexElement("double", "float"), faceElement()}, format));
        const TriangleMesh f = readPly(floatAlpha);
        REQUIRE(f.vertexOpacity.size() == 5);
        CHECK(f.vertexOpacity[1] == float(51 / 255.0));
        CHECK(f.vertexOpacity[4] == float(204 / 255.0));

        // An all-opaque alpha says nothing, and no alpha at all neither: no per-vertex opacity.
        Elem opaque = vertexElement();
        for (auto& item : opaque.items) {
            item.back() = {255};
        }
        const std::string opaquePath = files.add("opaque.ply");
        writeFile(opaquePath, plyBytes({opaque, faceElement()}, format));
        CHECK(readPly(opaquePath).vertexOpacity.empty());
        const std::string none = files.add("no_alpha.ply");
        writeFile(none, plyBytes({vertexElement("double", ""), faceElement()}, format));
        const TriangleMesh n = readPly(none);
        CHECK(n.vertexOpacity.empty());
        CHECK(n.positions == POSITIONS);
    }
}

TEST_CASE("readPly: an element without properties is skipped at once, whatever its count", "[surface][ply]")
{
    TempFiles files;
    const std::string path = files.add("empty_element.ply");
    for (const char* format : FORMATS) {
        INFO(format);
        // 2^64 - 1 items of nothing: no bytes to read and no time to spend.
        std::vector<Elem> mesh = testMesh();
        mesh.insert(mesh.begin() + 1, Elem{"nothing", {}, {}});
        std::string bytes = plyBytes(mesh, format);
        const std::string declared = "element nothing 0\n";
        bytes.replace(bytes.find(declared), declared.size(), "element nothing 18446744073709551615\n");
        writeFile(path, bytes);
        const TriangleMesh m = readPly(path);
        CHECK(m.positions == POSITIONS);
        CHECK(m.triangles == TRIANGLES);
    }
}

TEST_CASE("readPly: every scalar type for coordinates, list counts and indices", "[surface][ply]")
{
    TempFiles files;
    const char* const TYPES[] = {"char",   "uchar",  "short", "ushort", "int",   "uint",   "float",   "double",
                                 "int8",   "uint8",  "int16", "uint16", "int32", "uint32", "float32", "float64"};
    const std::string path = files.add("types.ply");
    for (const char* format : FORMATS) {
        for (const char* t : TYPES) {
            INFO(format << " " << t);
            // Integer coordinates 0..2 fit every type.
            Elem v{"vertex", {{t, "x", ""}, {t, "y", ""}, {t, "z", ""}}, {}};
            for (int i = 0; i < 4; ++i) {
                v.items.push_back({{double(i % 2)}, {double(i / 2)}, {2.0}});
            }
            Elem f{"face", {{"uchar", "vertex_indices", "uchar"}}, {{{0, 1, 3, 2}}}};
            writeFile(path, plyBytes({v, f}, format));
            const TriangleMesh m = readPly(path);
            CHECK(m.positions == std::vector<float>{0, 0, 2, 1, 0, 2, 0, 1, 2, 1, 1, 2});
            CHECK(m.triangles == std::vector<std::uint32_t>{0, 1, 3, 0, 3, 2});

            if (!isFloatType(t)) {
                // As the list's count type and as its index type, under the name vertex_index.
                Elem counts{"face", {{"int", "vertex_index", t}}, {{{0, 1, 3, 2}}}};
                Elem indices{"face", {{t, "vertex_indices", "uchar"}}, {{{0, 1, 3, 2}}}};
                for (const Elem& face : {counts, indices}) {
                    writeFile(path, plyBytes({v, face}, format));
                    CHECK(readPly(path).triangles == std::vector<std::uint32_t>{0, 1, 3, 0, 3, 2});
                }
            }
        }
    }
}

TEST_CASE("readPly: a polygon becomes a fan; unused vertices are dropped as assimp drops them",
          "[surface][ply]")
{
    TempFiles files;
    const std::string path = files.add("fan.ply");
    // A pentagon over vertices 1..5 of 7: vertices 0 and 6 are used by no face.
    Elem v{"vertex", {{"float", "x", ""}, {"float", "y", ""}, {"float", "z", ""}}, {}};
    for (int i = 0; i < 7; ++i) {
        v.items.push_back({{double(i)}, {0}, {0}});
    }
    Elem f{"face", {{"int", "vertex_indices", "uchar"}}, {{{1, 2, 3, 4, 5}}}};
    for (const char* format : FORMATS) {
        INFO(format);
        writeFile(path, plyBytes({v, f}, format));
        const TriangleMesh m = readPly(path);
        CHECK(m.positions == std::vector<float>{1, 0, 0, 2, 0, 0, 3, 0, 0, 4, 0, 0, 5, 0, 0});
        // (1 2 3) (1 3 4) (1 4 5), renumbered from 0.
        CHECK(m.triangles == std::vector<std::uint32_t>{0, 1, 2, 0, 2, 3, 0, 3, 4});
    }
}

TEST_CASE("loadMesh: .ply files go to readPly and give what assimp gives", "[surface][ply]")
{
    TempFiles files;
    for (const char* format : FORMATS) {
        INFO(format);
        const std::string path = files.add(std::string("assimp_") + format + ".PLY");
        writeFile(path, plyBytes(testMesh(), format));
        const Matrix4 t = Matrix4::translate({0, 1, 0}) * Matrix4::scale({2, 2, 2});
        const TriangleMesh native = loadMesh(path, t);
        const TriangleMesh assimp = loadMeshWithAssimp(path, t);
        CHECK(native.name == path);
        CHECK(native.vertexCount() == assimp.vertexCount());
        CHECK(native.triangles.size() == assimp.triangles.size());
        CHECK(native.vertexOpacity.size() == assimp.vertexOpacity.size());
        // The same triangles with the same corners and alpha, whatever the vertex order.
        CHECK(sortedCorners(native) == sortedCorners(assimp));
        Vec3 lo, hi, alo, ahi;
        bounds(native, lo, hi);
        bounds(assimp, alo, ahi);
        CHECK(lo == alo);
        CHECK(hi == ahi);
    }
}

TEST_CASE("readPly: malformed files are refused with one message naming the file and the place",
          "[surface][ply]")
{
    TempFiles files;
    const std::string path = files.add("bad.ply");
    const std::string vxyz = "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n";
    const std::string faces = "element face 1\nproperty list uchar int vertex_indices\n";
    const std::string ascii = "ply\nformat ascii 1.0\n";
    const std::string good = "0 0 0\n1 0 0\n0 1 0\n";
    struct Case
    {
        const char* what;
        std::string bytes;
        std::string message;
    };
    const std::vector<Case> cases{
        {"empty", "", "not a PLY file"},
        {"no magic", "plx\nformat ascii 1.0\n", "not a PLY file"},
        {"no format", "ply\n" + vxyz + faces + "end_header\n" + good + "3 0 1 2\n", "no 'format' line"},
        {"unknown format", "ply\nformat binary_middle_endian 1.0\n", "unknown format 'binary_middle_endian'"},
        {"version", "ply\nformat ascii 2.0\n", "version '2.0'"},
        {"unknown type", ascii + "element vertex 3\nproperty float3 x\n", "unknown type 'float3'"},
        {"float count", ascii + vxyz + "element face 1\nproperty list float int vertex_indices\nend_header\n",
         "expected an integer type"},
        {"float indices", ascii + vxyz + "element face 1\nproperty list uchar float vertex_indices\nend_header\n",
         "must be a list of an integer type"},
        {"unknown line", ascii + "elephant vertex 3\n", "unknown header line 'elephant vertex 3'"},
        {"property first", ascii + "property float x\n", "before any 'element'"},
        {"bad count", ascii + "element vertex -3\n", "count '-3'"},
        {"twice", ascii + vxyz + "element vertex 1\n", "declared twice"},
        {"no end_header", ascii + vxyz + faces, "ends before 'end_header'"},
        {"no vertex", ascii + faces + "end_header\n3 0 1 2\n", "no 'vertex' element"},
        {"no face", ascii + vxyz + "end_header\n" + good, "no 'face' element"},
        {"no y", ascii + "element vertex 3\nproperty float x\nproperty float z\n" + faces + "end_header\n",
         "lacks property 'y'"},
        {"no indices", ascii + vxyz + "element face 1\nproperty list uchar int corners\nend_header\n",
         "no 'vertex_indices' list"},
        {"4 billion vertices",
         ascii + "element vertex 4000000000\nproperty float x\nproperty float y\nproperty float z\n" + faces +
             "end_header\n" + good + "3 0 1 2\n",
         "declares 4000000000 'vertex' items of at least 6 bytes each, but only 26 bytes follow the header"},
        {"2^32 vertices",
         ascii + "element vertex 5000000000\nproperty float x\nproperty float y\nproperty float z\n" + faces +
             "end_header\n",
         "more than the 2^32 - 1 vertices"},
        {"huge face list", ascii + vxyz + "element face 1\nproperty list uint int vertex_indices\nend_header\n" + good +
                               "4000000000 0 1 2\n",
         "element 'face' item 0, property 'vertex_indices' (line 13): the list claims 4000000000 values"},
        {"index out of range", ascii + vxyz + faces + "end_header\n" + good + "3 0 1 7\n",
         "element 'face' item 0, property 'vertex_indices' (line 13): vertex index 7 (value 2 of the list) is out of "
         "range: the file has 3 vertices"},
        {"index = vertex count", ascii + vxyz + faces + "end_header\n" + good + "3 0 3 1\n",
         "vertex index 3 (value 1 of the list) is out of range: the file has 3 vertices"},
        {"negative index", ascii + vxyz + faces + "end_header\n" + good + "3 0 -1 2\n", "vertex index -1"},
        {"two vertices", ascii + vxyz + faces + "end_header\n" + good + "2 0 1\n",
         "the face has 2 vertices: expected at least 3"},
        {"no triangles", ascii + vxyz + "element face 0\nproperty list uchar int vertex_indices\nend_header\n" + good,
         "contains no triangles"},
        {"bad number", ascii + vxyz + faces + "end_header\n0 0 0\n1 abc 0\n0 1 0\n3 0 1 2\n",
         "element 'vertex' item 1, property 'y' (line 11): 'abc' is not a number"},
        {"NaN", ascii + vxyz + faces + "end_header\n0 0 0\n1 0 nan\n0 1 0\n3 0 1 2\n",
         "item 1, property 'z' (line 11): the coordinate nan is not a finite float"},
        {"inf", ascii + vxyz + faces + "end_header\n0 0 0\n1 0 0\ninf 1 0\n3 0 1 2\n", "not a finite float"},
        {"too large for float", ascii + vxyz + faces + "end_header\n0 0 0\n1 0 0\n1e39 1 0\n3 0 1 2\n",
         "item 2, property 'x' (line 12): '1e39' is out of the range of float"},
        {"index not integer", ascii + vxyz + faces + "end_header\n" + good + "3 0 1 2.5\n",
         "'2.5' is not an integer in [-2147483648, 2147483647]"},
        {"count out of range", ascii + vxyz + faces + "end_header\n" + good + "300 0 1 2\n",
         "'300' is not an integer in [0, 255]"},
        {"truncated list", ascii + vxyz + faces + "end_header\n" + good + "3 0 1",
         "the list claims 3 values but only 4 bytes are left in the file: it is truncated"},
        {"truncated value", ascii + vxyz + "property uint tag\n" + faces + "end_header\n" + "0.000000 0.000000 0.000000 1\n1.000000 0.000000 0.000000 1\n0.000000 1.000000 0.000000",
         "element 'vertex' item 2, property 'tag' (line 13): the file ends here"},
    };
    for (const Case& c : cases) {
        INFO(c.what);
        writeFile(path, c.bytes);
        CHECK(refused([&] { readPly(path); }, path, c.message));
        // loadMesh says the same.
        CHECK(refused([&] { loadMesh(path); }, path, c.message));
    }
}

TEST_CASE("readPly: binary files truncated at every byte are refused cleanly", "[surface][ply]")
{
    TempFiles files;
    const std::string path = files.add("truncated.ply");
    for (const char* format : {"binary_little_endian", "binary_big_endian"}) {
        const std::string whole = plyBytes(testMesh(), format);
        const std::size_t header = plyHeader(testMesh(), format).size();
        for (std::size_t n = 0; n < whole.size(); ++n) {
            INFO(format << ": the first " << n << " of " << whole.size() << " bytes");
            writeFile(path, whole.substr(0, n));
            // Before the header's end: a header message; after it, the byte count or the item.
            CHECK(refused([&] { readPly(path); }, path,
                          n < 4            ? "not a PLY file"
                          : n + 1 < header ? "PLY header line"
                                           : "truncated"));
        }
        // The last byte is the count of the last face's corner_data list: the header's minimum
        // sizes all fit, so the reader itself must notice the end of the file.
        writeFile(path, whole.substr(0, whole.size() - 1));
        CHECK(refused([&] { readPly(path); }, path,
                      "element 'face' item 1, property 'corner_data' (byte offset " +
                          std::to_string(whole.size() - 1) + "): the file ends here: it is truncated"));
        writeFile(path, whole);
        CHECK(readPly(path).triangles == TRIANGLES);
    }
}

TEST_CASE("readPly: ascii files truncated at every byte load or are refused, never crash", "[surface][ply]")
{
    TempFiles files;
    const std::string path = files.add("truncated_ascii.ply");
    const std::string whole = plyBytes(testMesh(), "ascii");
    // Only a cut in the last line's final newline or after its last value leaves a whole file.
    const std::size_t lastValue = whole.find_last_not_of(" \n") + 1;
    for (std::size_t n = 0; n < whole.size(); ++n) {
        INFO("the first " << n << " of " << whole.size() << " bytes");
        writeFile(path, whole.substr(0, n));
        if (n >= lastValue) {
            CHECK(readPly(path).triangles == TRIANGLES);
        } else {
            try {
                const TriangleMesh m = readPly(path);
                
                FAIL_CHECK("loaded " << m.triangles.size() / 3 << " triangles from a truncated file");
            } catch (const SceneError& e) {
                CHECK(std::string(e.what()).find(path) != std::string::npos);
            }
        }
    }
}

TEST_CASE("readPlyPoints: centres, radius or pscale, and opacity, in every format", "[surface][ply][points]")
{
    TempFiles files;
    // Three points; pscale as Houdini writes it, opacity as a uchar (255 = 1), faces skipped.
    const Elem vertices{"vertex",
                        {{"float", "x", ""}, {"float", "y", ""}, {"double", "z", ""}, {"float", "pscale", ""},
                         {"uchar", "opacity", ""}, {"float", "nx", ""}},
                        {{{0}, {1}, {2}, {0.25}, {255}, {9}}, {{-1}, {0.5}, {3}, {0}, {51}, {9}}, {{4}, {5}, {6}, {2}, {102}, {9}}}};
    const Elem faces{"face", {{"int", "vertex_indices", "uchar"}}, {{{0, 1, 2}}}};
    const std::vector<float> expected = {0, 1, 2, 0.25f, -1, 0.5f, 3, 0, 4, 5, 6, 2};
    for (const char* format : FORMATS) {
        INFO(format);
        const std::string path = files.add(std::string("points-") + format + ".ply");
        writeFile(path, plyBytes({vertices, faces}, format));
        const PointSet p = readPlyPoints(path);
        CHECK(p.name == path);
        CHECK(p.points == expected);
        CHECK(p.pointOpacity == std::vector<float>{1.0f, 0.2f, 0.4f});
    }
    // radius instead of pscale, no opacity, no faces: radius 1 where absent is covered below.
    const std::string bare = files.add("bare.ply");
    writeFile(bare, "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
                    "property float radius\nend_header\n1 2 3 0.5\n4 5 6 0.125\n");
    CHECK(readPlyPoints(bare).points == std::vector<float>{1, 2, 3, 0.5f, 4, 5, 6, 0.125f});
    CHECK(readPlyPoints(bare).pointOpacity.empty());
    const std::string plain = files.add("plain.ply");
    writeFile(plain, "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
                     "property float opacity\nend_header\n1 2 3 1\n");
    CHECK(readPlyPoints(plain).points == std::vector<float>{1, 2, 3, 1});
    CHECK(readPlyPoints(plain).pointOpacity.empty()); // all opaque: nothing to say

    // loadPoints: the PLY through the transform (radii scale with it), validated.
    const std::vector<PointSet> loaded = loadPoints(bare, Matrix4::scale({2, 2, 2}));
    REQUIRE(loaded.size() == 1);
    CHECK(loaded[0].points == std::vector<float>{2, 4, 6, 1, 8, 10, 12, 0.25f});
    CHECK_THROWS_WITH(loadPoints(files.add("cloud.xyz")), Catch::Contains("unknown extension '.xyz'"));
}

TEST_CASE("readPlyPoints: bad point clouds are refused with one message naming the file and the place",
          "[surface][ply][points][errors]")
{
    TempFiles files;
    const std::string path = files.add("badpoints.ply");
    const std::string head = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n";
    struct Case
    {
        std::string bytes, message;
    };
    const std::vector<Case> cases{
        {head + "property float pscale\nend_header\n0 0 0 1\n0 0 0 -1\n",
         "point cloud '" + path + "': PLY element 'vertex' item 1, property 'pscale' (line 10): the radius -1 is not a "
                                  "finite number >= 0"},
        {head + "property float opacity\nend_header\n0 0 0 1\n0 0 0 1.5\n", "item 1, property 'opacity' (line 10): "
                                                                              "the opacity 1.5 is not in [0, 1]"},
        {"ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
         "has no points"},
        {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n0 0\n",
         "lacks property 'z'"},
        {head + "property list uchar float radius\nend_header\n", "property 'radius' is a list"},
        {head + "end_header\n0 0 0\n", "truncated"},
    };
    for (const Case& c : cases) {
        INFO(c.bytes);
        writeFile(path, c.bytes);
        CHECK_THROWS_AS(readPlyPoints(path), SceneError);
        CHECK_THROWS_WITH(readPlyPoints(path), Catch::Contains(c.message));
    }
}
