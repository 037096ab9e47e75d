#include "scene/detail/SceneObjects.h"

#include "scene/detail/SceneValue.h"
#include "surface/CurveLoader.h"
#include "surface/CyHairReader.h"
#include "surface/EmbreeXmlReader.h"
#include "surface/MeshLoader.h"
#include "surface/Shapes.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

namespace dsm {
namespace detail {

namespace {

namespace fs = std::filesystem;

// Read where each type needs it, after any file it loads: a missing or unreadable file is
// the first thing a bad object's message names, before a bad opacity.
Rgb opacity(const SceneValue& v)
{
    return v.has("opacity") ? v.at("opacity").rgb(0.0, 1.0, "in [0, 1]") : Rgb{1.0f, 1.0f, 1.0f};
}

// A built-in shape is named for its place in the file and placed by the object's transform
// or motion (a file's meshes are placed by their loader).
ObjectParts builtInShape(TriangleMesh mesh, const ObjectParameters& p)
{
    mesh.name = p.object.path();
    transformMesh(mesh, p.transform);
    mesh.motion = p.motion;
    ObjectParts parts;
    parts.meshes.push_back(std::move(mesh));
    return parts;
}

ObjectParts parseQuad(const ObjectParameters& p)
{
    const SceneValue& v = p.object;
    v.onlyKeys({"type", "center", "normal", "size", "opacity", "transform", "motion", "name", "casts_shadows"});
    const auto size = v.at("size").numbers(2);
    TriangleMesh mesh = loading(v, [&] {
        return makeQuad(v.at("center").vec3(), v.has("normal") ? v.at("normal").vec3() : Vec3(0, 1, 0),
                        {size[0], size[1]}, opacity(v));
    });
    return builtInShape(std::move(mesh), p);
}

ObjectParts parseSphere(const ObjectParameters& p)
{
    const SceneValue& v = p.object;
    v.onlyKeys({"type", "center", "radius", "opacity", "transform", "motion", "name", "casts_shadows"});
    TriangleMesh mesh = loading(v, [&] {
        return makeSphere(v.at("center").vec3(), v.at("radius").number(1e-12, INFINITY, "> 0"), 4, opacity(v));
    });
    return builtInShape(std::move(mesh), p);
}

ObjectParts parseBox(const ObjectParameters& p)
{
    const SceneValue& v = p.object;
    v.onlyKeys({"type", "min", "max", "opacity", "transform", "motion", "name", "casts_shadows"});
    TriangleMesh mesh = loading(v, [&] { return makeBox(v.at("min").vec3(), v.at("max").vec3(), opacity(v)); });
    return builtInShape(std::move(mesh), p);
}

ObjectParts parseMesh(const ObjectParameters& p)
{
    const SceneValue& v = p.object;
    v.onlyKeys({"type", "file", "opacity", "transform", "motion", "name", "casts_shadows"});
    const std::string path = resolve(v.at("file"), p.scene);
    // An Embree XML scene's moving meshes come apart from its still ones, with their motion.
    ObjectParts parts;
    parts.meshes = loading(v, [&] { return loadMeshes(path, p.transform); });
    for (TriangleMesh& mesh : parts.meshes) {
        mesh.opacity = opacity(v);
        if (!p.motion.empty()) {
            if (!mesh.motion.empty()) {
                v.at("motion").fail("'" + path + "' moves its meshes itself (a <TransformAnimation>)");
            }
            mesh.motion = p.motion;
        }
    }
    return parts;
}

ObjectParts parseCurves(const ObjectParameters& p)
{
    const SceneValue& v = p.object;
    v.onlyKeys({"type", "file", "opacity", "transform", "motion", "shape", "basis", "name", "casts_shadows"});
    const std::string path = resolve(v.at("file"), p.scene);
    // A file may hold several kinds of curves (Bezier and B-spline hair): one set each.
    // A .hair file's polylines may be read in another basis (the format does not say).
    ObjectParts parts;
    std::vector<CurveSet>& sets = parts.curves;
    if (v.has("basis")) {
        const std::string name = v.at("basis").string();
        if (isEmbreeXmlPath(path)) {
            v.at("basis").fail("an Embree XML file gives each curve's basis itself");
        }
        if (name != "linear" && name != "bspline" && name != "catmull_rom") {
            v.at("basis").fail("unknown basis \"" + name + "\" for a .hair file's polylines; expected \"linear\", "
                               "\"bspline\" or \"catmull_rom\"");
        }
        const CurveBasis basis = name == "linear"    ? CurveBasis::Linear
                                 : name == "bspline" ? CurveBasis::BSpline
                                                     : CurveBasis::CatmullRom;
        sets.push_back(loading(v, [&] { return loadCyHair(path, p.transform, CurveShape::Flat, basis); }));
    } else {
        sets = loading(v, [&] { return loadCurveSets(path, p.transform); });
    }
    for (CurveSet& curves : sets) {
        curves.opacity = opacity(v);
        if (!p.motion.empty()) {
            if (!curves.motion.empty()) {
                v.at("motion").fail("'" + path + "' moves its curves itself (a <TransformAnimation>)");
            }
            curves.motion = p.motion;
        }
        if (v.has("shape")) {
            const std::string shape = v.at("shape").string();
            if (shape == "flat") {
                curves.shape = CurveShape::Flat;
            } else if (shape == "round") {
                curves.shape = CurveShape::Round;
            } else if (shape == "normal_oriented") {
                if (curves.normals.empty()) {
                    v.at("shape").fail("\"normal_oriented\" needs per-vertex normals, which '" + path +
                                       "' does not give (Embree XML <normals> do)");
                }
                curves.shape = CurveShape::NormalOriented;
            } else {
                v.at("shape").fail("unknown curve shape \"" + shape +
                                   "\"; expected \"flat\", \"round\" or \"normal_oriented\"");
            }
        }
    }
    return parts;
}

// Particles: a PLY vertex list's or an Embree XML file's Points, or a random cloud in a box;
// "radius" multiplies each point's own (a file's) or is every point's (a cloud's), and
// "opacity" multiplies each point's own.
ObjectParts parsePoints(const ObjectParameters& p)
{
    const SceneValue& v = p.object;
    v.onlyKeys({"type", "file", "random", "radius", "opacity", "shape", "transform", "motion", "name", "casts_shadows"});
    if (v.has("file") == v.has("random")) {
        v.fail("a points object takes a \"file\" (PLY or Embree XML) or a \"random\" cloud, one of the two");
    }
    const double radius = v.has("radius") ? v.at("radius").number(0.0, INFINITY, ">= 0") : 1.0;
    ObjectParts parts;
    std::vector<PointSet>& sets = parts.points;
    if (v.has("file")) {
        const std::string path = resolve(v.at("file"), p.scene);
        sets = loading(v, [&] { return loadPoints(path, p.transform); });
        for (PointSet& set : sets) {
            for (std::size_t i = 3; i < set.points.size(); i += 4) {
                set.points[i] = static_cast<float>(set.points[i] * radius);
            }
        }
    } else {
        const SceneValue r = v.at("random");
        r.onlyKeys({"count", "min", "max", "seed"});
        const int count = r.at("count").integer(1, 1 << 26);
        const Vec3 lo = r.at("min").vec3(), hi = r.at("max").vec3();
        const std::uint64_t seed = r.has("seed") ? static_cast<std::uint64_t>(r.at("seed").integer(0, 1 << 30)) : 0;
        sets.push_back(loading(v, [&] {
            PointSet cloud = makeRandomPoints(static_cast<std::uint64_t>(count), lo, hi, static_cast<float>(radius), seed);
            transformPoints(cloud, p.transform);
            return cloud;
        }));
    }
    for (PointSet& set : sets) {
        set.opacity = opacity(v);
        if (v.has("shape")) {
            const std::string shape = v.at("shape").string();
            if (shape == "sphere") {
                set.shape = PointShape::Sphere;
            } else if (shape == "disc") {
                set.shape = PointShape::Disc;
            } else {
                v.at("shape").fail("unknown point shape \"" + shape + "\"; expected \"sphere\" or \"disc\"");
            }
        }
        set.motion = p.motion;
    }
    return parts;
}

ObjectParts parseBoxVolume(const ObjectParameters& p)
{
    const SceneValue& v = p.object;
    v.onlyKeys({"type", "min", "max", "density", "transform", "motion", "name"});
    BoxVolumeDesc box;
    box.min = v.at("min").vec3();
    box.max = v.at("max").vec3();
    box.density = v.at("density").rgb(0.0, INFINITY, ">= 0");
    box.transform = p.transform;
    ObjectParts parts;
    parts.box = box;
    return parts;
}

ObjectParts parseVdb(const ObjectParameters& p)
{
    const SceneValue& v = p.object;
    v.onlyKeys({"type", "file", "grid", "density_scale", "color", "shadow_tint", "level_set", "transform", "motion", "name"});
    VdbVolumeDesc d;
    d.file = resolve(v.at("file"), p.scene);
    // What OpenVDB may allocate reading it: far beyond what a file of its size holds,
    // short of what one garbage size field in a corrupt file asks for.
    std::error_code sizeError;
    const std::uint64_t fileBytes = std::filesystem::file_size(d.file, sizeError);
    d.readMemoryLimit = (std::uint64_t(1) << 30) + 64 * (sizeError ? 0 : fileBytes);
    if (v.has("grid")) {
        d.grid = v.at("grid").string();
    }
    if (v.has("density_scale")) {
        d.densityScale = static_cast<float>(v.at("density_scale").number(0.0, INFINITY, ">= 0"));
    }
    if (v.has("color") && v.has("shadow_tint")) {
        v.at("shadow_tint").fail("give \"color\" (the extinction per channel) or \"shadow_tint\" (the shadow's "
                                 "colour), not both");
    }
    if (v.has("color")) {
        d.color = v.at("color").rgb(0.0, INFINITY, ">= 0");
    }
    if (v.has("shadow_tint")) {
        // The colour the light takes through an optical depth of 1 of the grey density,
        // brightest channel unchanged: exp(-m_c) / exp(-1) = tint_c / max(tint), so
        // m_c = 1 - ln(tint_c / max(tint)). An orange tint gives an orange shadow.
        const Rgb tint = v.at("shadow_tint").rgb(1e-6, 1.0, "in (0, 1]");
        const float brightest = std::max({tint[0], tint[1], tint[2]});
        for (int c = 0; c < 3; ++c) {
            d.color[c] = 1.0f - std::log(tint[c] / brightest);
        }
    }
    if (v.has("level_set")) {
        const std::string policy = v.at("level_set").string();
        if (policy == "refuse") {
            d.levelSet = LevelSetPolicy::Refuse;
        } else if (policy == "fog") {
            d.levelSet = LevelSetPolicy::ConvertToFog;
        } else {
            v.at("level_set").fail("unknown level_set policy \"" + policy + "\"; expected \"refuse\" or \"fog\"");
        }
    }
    d.transform = p.transform;
    ObjectParts parts;
    parts.vdb = d;
    return parts;
}

} // namespace

const std::vector<ObjectType>& objectTypes()
{
    //                                       volume planar
    static const std::vector<ObjectType> types = {{"quad", false, true, parseQuad},
                                                  {"sphere", false, false, parseSphere},
                                                  {"box", false, false, parseBox},
                                                  {"mesh", false, false, parseMesh},
                                                  {"curves", false, false, parseCurves},
                                                  {"points", false, false, parsePoints},
                                                  {"box_volume", true, false, parseBoxVolume},
                                                  {"vdb", true, false, parseVdb}};
    return types;
}

const ObjectType* findObjectType(const std::string& name)
{
    for (const ObjectType& type : objectTypes()) {
        if (name == type.name) {
            return &type;
        }
    }
    return nullptr;
}

std::string objectTypeList()
{
    const std::vector<ObjectType>& types = objectTypes();
    std::string list;
    for (std::size_t i = 0; i < types.size(); ++i) {
        list += std::string(i == 0 ? "" : i + 1 == types.size() ? " or " : ", ") + types[i].name;
    }
    return list;
}

std::string resolve(const SceneValue& v, const Scene& scene)
{
    const std::string& folder = scene.folder;
    const std::string written = v.string();
    std::string name = written;
    std::string frameNote; // ", frame 42" for messages
    if (namesFrame(written)) {
        if (!scene.frame) {
            v.fail("file \"" + written + "\" names a frame ($F); bake it with --frames A-B");
        }
        name = substituteFrame(written, *scene.frame);
        frameNote = "\" at frame " + std::to_string(*scene.frame) + " (\"" + name;
    }
    fs::path p(name);
    if (p.is_relative()) {
        p = fs::path(folder) / p;
    }
    // The error_code form: a name the file system refuses (too long, a loop of links) is a
    // bad scene, not an exception from std::filesystem (found by dsm_fuzz_scene).
    std::error_code ec;
    const bool exists = fs::exists(p, ec);
    if (ec && ec != std::errc::no_such_file_or_directory) {
        v.fail("file \"" + name.substr(0, 200) + (name.size() > 200 ? "...\"" : "\"") + " cannot be looked up: " +
               ec.message());
    }
    if (!exists) {
        v.fail("file \"" + (frameNote.empty() ? name + "\"" : written + frameNote + "\")") + " does not exist (looked for " +
               p.string() + ")");
    }
    return p.string();
}

} // namespace detail
} // namespace dsm
