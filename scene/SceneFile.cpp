#include "scene/SceneFile.h"

#include "core/Error.h"
#include "core/InputFile.h"
#include "core/Strings.h"
#include "scene/detail/DuplicateKeys.h"
#include "scene/detail/SceneObjects.h"
#include "scene/detail/SceneValue.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>

namespace dsm {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

using detail::describe;
using detail::loading;
using detail::ObjectParameters;
using detail::ObjectParts;
using detail::ObjectType;
using detail::resolve;
using detail::SceneValue;

// A key that may be omitted or "auto": fitted to the scene's objects.
bool isAuto(const SceneValue& v, const char* key)
{
    return !v.has(key) || (v.at(key).raw().is_string() && v.at(key).raw().get<std::string>() == "auto");
}

// near and far, omitted or "auto": fitted.
void parseDepthRange(const SceneValue& v, LightDesc& light, LightFitParts& fit)
{
    fit.nearDepth = isAuto(v, "near");
    fit.farDepth = isAuto(v, "far");
    if (!fit.nearDepth) {
        light.nearDepth = v.at("near").number(0.0, INFINITY, ">= 0");
    }
    if (!fit.farDepth) {
        light.farDepth = v.at("far").number(0.0, INFINITY, "> near");
    }
    if (fit.farDepth && !fit.nearDepth && light.farDepth <= light.nearDepth) {
        light.farDepth = 2.0 * light.nearDepth + 1.0; // a placeholder past near until fitted
    }
}

// A point light shines every way: a position, a depth range and the faces' overlap.
LightDesc parsePointLight(const SceneValue& v, LightFitParts& fit)
{
    v.onlyKeys({"type", "from", "near", "far", "overlap"});
    LightDesc light;
    light.type = LightType::Point;
    light.from = v.at("from").vec3();
    if (v.has("overlap")) {
        light.cubeOverlap = static_cast<int>(v.at("overlap").integer(0, 1024));
    }
    parseDepthRange(v, light, fit);
    if (!(light.nearDepth >= 0.0 && light.farDepth > light.nearDepth)) {
        v.fail("the light's depth range is near " + std::to_string(light.nearDepth) + ", far " +
               std::to_string(light.farDepth) + "; expected 0 <= near < far");
    }
    return light;
}

LightDesc parseLight(const SceneValue& v, LightFitParts& fit)
{
    LightDesc light;
    const std::string type = v.has("type") ? v.at("type").string() : "directional";
    if (type == "point") {
        return parsePointLight(v, fit);
    }
    v.onlyKeys({"type", "from", "to", "up", "size", "fov", "near", "far"});
    // Omitted or "auto": fitted to the objects (placeholders until then keep the checks below).
    if (type == "directional") {
        light.type = LightType::Directional;
        if (v.has("fov")) {
            v.at("fov").fail("a directional light has a \"size\", not a \"fov\"");
        }
        fit.extent = isAuto(v, "size");
        if (!fit.extent) {
            const auto size = v.at("size").numbers(2);
            for (std::size_t i = 0; i < 2; ++i) {
                if (!(size[i] > 0.0)) {
                    v.at("size").fail("the light has no extent: expected both sizes > 0");
                }
            }
            light.size[0] = size[0];
            light.size[1] = size[1];
        }
    } else if (type == "spot") {
        light.type = LightType::Spot;
        if (v.has("size")) {
            v.at("size").fail("a spot light has a \"fov\", not a \"size\"");
        }
        fit.extent = isAuto(v, "fov");
        if (!fit.extent) {
            light.fov = v.at("fov").number(1e-6, 179.999, "in (0, 180) degrees");
        }
    } else {
        v.at("type").fail("unknown light type \"" + type + "\"; expected \"directional\", \"spot\" or \"point\"");
    }
    light.from = v.at("from").vec3();
    light.to = v.at("to").vec3();
    if (v.has("up")) {
        light.up = v.at("up").vec3();
    } else {
        // World z (projected off the view) is up in the map, and world y for a light looking
        // along z. Lights come from above in a y-up world: moving one over the zenith or
        // around it turns its map smoothly, where a y default would spin the map near the
        // zenith (y projected off a nearly vertical view points wherever the light leans).
        const Vec3 view = light.to - light.from;
        const double len = length(view);
        light.up = len > 0.0 && std::abs(view.z) > 0.999 * len ? Vec3(0, 1, 0) : Vec3(0, 0, 1);
    }
    parseDepthRange(v, light, fit);
    try {
        LightProjection check(light, 1, 1); // from == to, parallel up, near >= far
    } catch (const ValueError& e) {
        v.fail(e.what());
    }
    return light;
}

CameraDesc parseCamera(const SceneValue& v)
{
    v.onlyKeys({"from", "to", "up", "fov", "resolution"});
    CameraDesc c;
    c.from = v.at("from").vec3();
    c.to = v.at("to").vec3();
    if (v.has("up")) {
        c.up = v.at("up").vec3();
    }
    if (v.has("fov")) {
        c.fov = v.at("fov").number(1e-6, 179.999, "in (0, 180) degrees");
    }
    if (v.has("resolution")) {
        const SceneValue r = v.at("resolution");
        if (!r.raw().is_array() || r.raw().size() != 2) {
            r.fail("expected [width, height], got " + describe(r.raw()));
        }
        c.width = r.at(std::size_t(0)).integer(1, 16384);
        c.height = r.at(std::size_t(1)).integer(1, 16384);
    }
    if (!(length(c.to - c.from) > 0.0)) {
        v.fail("the camera looks from and to the same point");
    }
    return c;
}

void parseMap(const SceneValue& v, Scene& scene)
{
    BakeSettings& s = scene.settings;
    v.onlyKeys({"resolution", "samples", "filter", "epsilon", "volume_step", "tile_size", "cutoff", "seed",
                "jitter", "encoding", "compression", "compression_level", "interpretation", "max_hits", "max_error", "mipmap",
                "shutter"});
    if (v.has("shutter")) {
        const std::vector<double> shutter = v.at("shutter").numbers(2);
        if (!std::isfinite(shutter[0]) || !std::isfinite(shutter[1]) || !(shutter[1] > shutter[0])) {
            v.at("shutter").fail("expected [open, close] with close > open (times, e.g. frames: [-0.25, 0.25])");
        }
        s.shutterOpen = shutter[0];
        s.shutterClose = shutter[1];
    }
    scene.explicitKnobs.samples = v.has("samples");
    scene.explicitKnobs.volumeStep = v.has("volume_step");
    scene.explicitKnobs.epsilon = v.has("epsilon");
    if (v.has("mipmap")) {
        scene.mipmap = v.at("mipmap").boolean();
    }
    if (v.has("max_error")) {
        scene.maxError = v.at("max_error").number(1e-4, 0.5, "in [0.0001, 0.5]");
    }
    if (v.has("resolution")) {
        const SceneValue r = v.at("resolution");
        if (r.raw().is_number()) { // N: N x N (a point light's faces)
            s.width = s.height = r.integer(1, 1 << 16);
        } else {
            if (!r.raw().is_array() || r.raw().size() != 2) {
                r.fail("expected [width, height] or one number for a square map, got " + describe(r.raw()));
            }
            s.width = r.at(std::size_t(0)).integer(1, 1 << 16);
            s.height = r.at(std::size_t(1)).integer(1, 1 << 16);
        }
    }
    if (v.has("samples")) {
        const SceneValue n = v.at("samples");
        if (n.raw().is_object()) { // adaptive: {"min": m, "max": n, "threshold": t}
            n.onlyKeys({"min", "max", "threshold"});
            if (!n.has("min") || !n.has("max")) {
                n.fail("adaptive samples need both \"min\" and \"max\", got " + describe(n.raw()));
            }
            s.samples = n.at("max").integer(2, 64);
            s.minSamples = n.at("min").integer(1, s.samples - 1);
            if (n.has("threshold")) {
                s.refineThreshold = static_cast<float>(n.at("threshold").number(1e-6, 0.999999, "in (0, 1)"));
            }
        } else {
            s.samples = n.integer(1, 64);
        }
    }
    if (v.has("filter")) {
        const SceneValue f = v.at("filter");
        f.onlyKeys({"type", "width"});
        const std::string type = f.has("type") ? f.at("type").string() : "gaussian";
        const double width = f.has("width") ? f.at("width").number(1.0, 64.0, "from 1 to 64 pixels") : 2.0;
        try {
            s.filter = PixelFilter::parse(type, width);
        } catch (const ValueError& e) {
            f.at("type").fail(e.what());
        }
    }
    if (v.has("epsilon")) {
        s.epsilon = static_cast<float>(v.at("epsilon").number(0.0, 1.0, "in [0, 1]"));
    }
    if (v.has("volume_step")) {
        const SceneValue step = v.at("volume_step");
        if (step.raw().is_string()) {
            if (step.string() != "auto") {
                step.fail("expected a number of world units > 0 or \"auto\", got " + describe(step.raw()));
            }
            s.autoVolumeStep = true;
        } else {
            s.volumeStep = step.number(1e-9, INFINITY, "> 0 or \"auto\"");
        }
    }
    if (v.has("tile_size")) {
        s.tileSize = v.at("tile_size").integer(1, 1024);
    }
    if (v.has("cutoff")) {
        s.cutoff = static_cast<float>(v.at("cutoff").number(0.0, 0.999999, "in [0, 1)"));
    }
    if (v.has("seed")) {
        s.seed = static_cast<std::uint32_t>(v.at("seed").integer(0, 2147483647));
    }
    if (v.has("jitter")) {
        s.jitter = v.at("jitter").boolean();
    }
    if (v.has("max_hits")) {
        s.trace.maxHitsPerRay = static_cast<std::size_t>(v.at("max_hits").integer(1, 1 << 24));
    }
    if (v.has("encoding")) {
        const std::string e = v.at("encoding").string();
        if (e == "float32") {
            s.valueEncoding = ValueEncoding::Float32;
        } else if (e == "float16") {
            s.valueEncoding = ValueEncoding::Float16;
        } else {
            v.at("encoding").fail("unknown encoding \"" + e + "\"; expected \"float32\" or \"float16\"");
        }
    }
    if (v.has("compression")) {
        const std::string c = v.at("compression").string();
        if (c == "none") {
            s.compression = TileCompression::None;
        } else if (c == "zlib") {
            s.compression = TileCompression::Zlib;
        } else if (c == "zstd") {
            s.compression = TileCompression::Zstd;
        } else {
            v.at("compression").fail("unknown compression \"" + c + "\"; expected \"none\", \"zlib\" or \"zstd\"");
        }
    }
    if (v.has("compression_level")) {
        if (s.compression == TileCompression::None) {
            v.at("compression_level").fail("a level needs \"zlib\" or \"zstd\" compression, not \"none\"");
        }
        s.compressionLevel = s.compression == TileCompression::Zlib ? v.at("compression_level").integer(1, 9)
                                                                   : v.at("compression_level").integer(1, 19);
    }
    if (v.has("interpretation")) {
        const std::string i = v.at("interpretation").string();
        if (i == "continuous") {
            s.interpretation = Interpretation::Continuous;
        } else if (i == "discrete") {
            s.interpretation = Interpretation::Discrete;
        } else {
            v.at("interpretation").fail("unknown interpretation \"" + i + "\"; expected \"continuous\" or \"discrete\"");
        }
    }
}

// "transform": a 4x4 row-major matrix (16 numbers or 4 rows), or
// {"translate": [x, y, z], "rotate": [degrees, ax, ay, az], "scale": s or [sx, sy, sz]},
// applied as translate * rotate * scale.
Matrix4 parseTransform(const SceneValue& v)
{
    Matrix4 m;
    if (v.raw().is_array()) {
        std::vector<double> e;
        if (v.raw().size() == 16) {
            e = v.numbers(16);
        } else if (v.raw().size() == 4) {
            for (std::size_t r = 0; r < 4; ++r) {
                const auto row = v.at(r).numbers(4);
                e.insert(e.end(), row.begin(), row.end());
            }
        } else {
            v.fail("expected a 4x4 matrix (16 numbers or 4 rows of 4), got " + describe(v.raw()));
        }
        for (int i = 0; i < 16; ++i) {
            m.m[i / 4][i % 4] = e[i];
        }
    } else {
        v.onlyKeys({"translate", "rotate", "scale"});
        Matrix4 t, r, s;
        if (v.has("translate")) {
            t = Matrix4::translate(v.at("translate").vec3());
        }
        if (v.has("rotate")) {
            const auto a = v.at("rotate").numbers(4);
            if (!(std::abs(a[1]) + std::abs(a[2]) + std::abs(a[3]) > 0.0)) {
                v.at("rotate").fail("the rotation axis is zero");
            }
            r = Matrix4::rotate(a[0], {a[1], a[2], a[3]});
        }
        if (v.has("scale")) {
            const SceneValue sc = v.at("scale");
            const Vec3 f = sc.raw().is_number() ? Vec3(sc.number(), sc.number(), sc.number()) : sc.vec3();
            if (f.x == 0.0 || f.y == 0.0 || f.z == 0.0) {
                sc.fail("a scale of 0 flattens the object");
            }
            s = Matrix4::scale(f);
        }
        m = t * r * s;
    }
    try {
        (void)m.inverse();
    } catch (const ValueError&) {
        v.fail("the transform is singular (it flattens the object)");
    }
    return m;
}

// How warnings name an object: its place in the file, and its name or what it is.
std::string objectLabel(const SceneValue& v, const std::string& type)
{
    std::string label = v.path();
    if (v.has("name")) {
        label += " \"" + v.at("name").string() + "\"";
    } else if (v.has("file") && v.at("file").raw().is_string()) {
        label += " (" + type + " " + fs::path(v.at("file").raw().get<std::string>()).filename().string() + ")";
    } else {
        label += " (" + type + ")";
    }
    return label;
}

LightExtent meshExtent(const LightDesc& light, const TriangleMesh& mesh)
{
    LightExtent e(light);
    if (!mesh.motion.empty()) { // every placement over the shutter
        for (std::size_t k = 0; k < mesh.motion.size(); ++k) {
            e.merge(meshExtent(light, placedAt(mesh, k)));
        }
        return e;
    }
    for (std::size_t i = 0; i + 2 < mesh.positions.size(); i += 3) {
        e.add(Vec3(mesh.positions[i], mesh.positions[i + 1], mesh.positions[i + 2]));
    }
    return e;
}

// B-spline and linear strands lie within their control points' hull, grown by the radius.
LightExtent curveExtent(const LightDesc& light, const CurveSet& curves)
{
    LightExtent e(light);
    if (!curves.motion.empty()) {
        for (std::size_t k = 0; k < curves.motion.size(); ++k) {
            e.merge(curveExtent(light, placedAt(curves, k)));
        }
        return e;
    }
    for (std::size_t i = 0; i + 3 < curves.vertices.size(); i += 4) {
        e.add(Vec3(curves.vertices[i], curves.vertices[i + 1], curves.vertices[i + 2]), curves.vertices[i + 3]);
    }
    return e;
}

LightExtent volumeExtent(const LightDesc& light, const VolumeScene& volumes, std::size_t index)
{
    LightExtent e(light);
    Vec3 corners[8];
    if (volumes.densityCorners(index, corners)) {
        for (const Vec3& c : corners) {
            e.add(c);
        }
    }
    return e;
}

LightExtent pointExtent(const LightDesc& light, const PointSet& points)
{
    LightExtent e(light);
    if (!points.motion.empty()) {
        for (std::size_t k = 0; k < points.motion.size(); ++k) {
            e.merge(pointExtent(light, placedAt(points, k)));
        }
        return e;
    }
    for (std::size_t i = 0; i + 3 < points.points.size(); i += 4) {
        e.add(Vec3(points.points[i], points.points[i + 1], points.points[i + 2]), points.points[i + 3]);
    }
    return e;
}

void parseObject(const SceneValue& v, Scene& scene)
{
    v.requireObject();
    const std::string type = v.at("type").string();
    const std::string label = objectLabel(v, type);
    // An unknown type is refused after the transform and motion are read (their messages
    // come first, whatever the type).
    const ObjectType* objectType = detail::findObjectType(type);
    const Matrix4 transform = v.has("transform") ? parseTransform(v.at("transform")) : Matrix4();
    // Motion blur: placements at evenly spaced times over the map's shutter, instead of one
    // transform (surfaces only: the march of a volume does not move).
    Motion motion;
    if (v.has("motion")) {
        const SceneValue m = v.at("motion");
        if (objectType && objectType->volume) {
            m.fail("volumes are not motion-blurred (docs/SCENE.md); give a \"transform\"");
        }
        if (v.has("transform")) {
            m.fail("\"motion\" replaces \"transform\": give one of the two");
        }
        if (!(scene.settings.shutterClose > scene.settings.shutterOpen)) {
            m.fail("\"motion\" needs the map's \"shutter\": [open, close], the times its first and last "
                   "placements are at");
        }
        if (!m.raw().is_array() || m.raw().size() < 2 || m.raw().size() > MAX_MOTION_STEPS) {
            m.fail("expected an array of 2 to " + std::to_string(MAX_MOTION_STEPS) +
                   " transforms (the placements at the shutter's open, evenly spaced times, and its close), got " +
                   describe(m.raw()));
        }
        for (std::size_t k = 0; k < m.raw().size(); ++k) {
            motion.push_back(parseTransform(m.at(k)));
        }
    }
    if (!objectType) {
        v.at("type").fail("unknown object type \"" + type + "\"; expected " + detail::objectTypeList());
    }
    // "casts_shadows": false, a receiver only: in no map, not fitted, not warned of; dsm
    // render still sees it.
    bool castsShadows = true;
    if (v.has("casts_shadows")) {
        if (objectType->volume) {
            v.at("casts_shadows").fail("a volume always casts its shadow here (it is marched from the light); "
                                       "leave the key out");
        }
        castsShadows = v.at("casts_shadows").boolean();
    }
    ObjectParts parts = objectType->parse(ObjectParameters{v, scene, transform, motion});
    for (TriangleMesh& mesh : parts.meshes) {
        mesh.castsShadows = castsShadows;
    }
    for (CurveSet& curves : parts.curves) {
        curves.castsShadows = castsShadows;
    }
    for (PointSet& points : parts.points) {
        points.castsShadows = castsShadows;
    }

    // What every type shares: where the object lies in the light's view (every placement
    // over the shutter), measured before its surfaces are moved into the scene and a
    // volume's once it is loaded, and the scene's surfaces or volumes, made on first use.
    LightExtent extent(scene.light);
    for (const TriangleMesh& mesh : parts.meshes) {
        extent.merge(meshExtent(scene.light, mesh));
    }
    for (const CurveSet& curves : parts.curves) {
        extent.merge(curveExtent(scene.light, curves));
    }
    for (const PointSet& points : parts.points) {
        extent.merge(pointExtent(scene.light, points));
    }
    auto surfaces = [&]() -> SurfaceScene& {
        if (!scene.surfaces) {
            scene.surfaces = std::make_unique<SurfaceScene>();
        }
        return *scene.surfaces;
    };
    for (TriangleMesh& mesh : parts.meshes) {
        loading(v, [&] { surfaces().addMesh(std::move(mesh)); });
    }
    for (CurveSet& curves : parts.curves) {
        loading(v, [&] { surfaces().addCurves(std::move(curves)); });
    }
    for (PointSet& points : parts.points) {
        loading(v, [&] { surfaces().addPoints(std::move(points)); });
    }
    if (parts.box || parts.vdb) {
        if (!scene.volumes) {
            scene.volumes = std::make_unique<VolumeScene>();
        }
        std::string note;
        if (parts.box) {
            loading(v, [&] { scene.volumes->addBox(*parts.box); });
        } else {
            loading(v, [&] { scene.volumes->addVdb(*parts.vdb, &note); });
        }
        extent.merge(volumeExtent(scene.light, *scene.volumes, scene.volumes->size() - 1));
        if (!note.empty()) {
            scene.notes.push_back(note);
        }
    }
    scene.objectExtents.push_back({label, std::move(extent), objectType->planar, castsShadows});
}

} // namespace

LightExtent Scene::objectsExtent() const
{
    LightExtent all(light);
    for (const ObjectExtent& o : objectExtents) {
        if (o.castsShadows) {
            all.merge(o.extent);
        }
    }
    return all;
}

LightDesc Scene::lightFor(int width, int height) const
{
    if (!lightFit.any()) {
        return light;
    }
    const LightExtent all = objectsExtent();
    if (all.empty()) {
        return light; // near and far keep their defaults; an auto size was refused at load
    }
    try {
        return fitLight(light, lightFit, all, width, height);
    } catch (const ValueError& e) {
        DSM_THROW(SceneError, path << ": light: " << e.what());
    }
}

std::vector<std::string> Scene::objectsOutsideLight(int width, int height) const
{
    std::vector<std::string> lines;
    // A point light takes in every direction (its extents have no width): only depth can
    // leave an object out, and any face's projection says so.
    const LightDesc fitted = lightFor(width, height);
    const LightProjection projection(fitted.type == LightType::Point ? cubeFaceLight(fitted, 0, width) : fitted, width,
                                     height);
    // The extents were measured from the light as given; a fit may have moved a directional
    // light's `from` back along its axis.
    const double deeper = fitted.type == LightType::Directional
                              ? dot(light.from - fitted.from, normalize(light.to - light.from))
                              : 0.0;
    std::vector<bool> partly;
    for (const ObjectExtent& o : objectExtents) {
        partly.push_back(o.castsShadows && windowCover(projection, o.extent) == WindowCover::Partly);
    }
    for (std::size_t i = 0; i < objectExtents.size(); ++i) {
        const ObjectExtent& o = objectExtents[i];
        if (!o.castsShadows) {
            continue; // in no map: the light need not take it in
        }
        bool matters = !o.planar;
        for (std::size_t k = 0; k < objectExtents.size() && !matters; ++k) {
            matters = k != i && partly[k] && objectExtents[k].extent.maxDepth() > o.extent.minDepth();
        }
        const std::string outside = describeOutside(projection, o.extent.deeperBy(deeper), matters);
        if (!outside.empty()) {
            lines.push_back(o.label + " " + outside);
        }
    }
    return lines;
}

std::vector<std::string> Scene::objectsTooSmall(int width, int height) const
{
    std::vector<std::string> lines;
    const LightDesc fitted = lightFor(width, height);
    if (fitted.type == LightType::Point) {
        return lines; // every direction: no window to be small in
    }
    const LightProjection projection(fitted, width, height);
    for (const ObjectExtent& o : objectExtents) {
        if (!o.castsShadows || o.extent.empty() || windowCover(projection, o.extent) == WindowCover::Outside) {
            continue;
        }
        double pixels[2];
        pixelsCovered(projection, o.extent, pixels);
        const double larger = std::max(pixels[0], pixels[1]);
        if (larger >= 4.0) {
            continue;
        }
        const double needed = std::ceil(16.0 / std::max(larger, 1e-9) * std::max(width, height) / 64.0) * 64.0;
        const std::string resolution = needed > 65536.0 ? "more than 65536" : formatted("%.0f", needed);
        const std::string other = lightFit.extent ? "\"casts_shadows\": false on what only receives (a large "
                                                    "ground), which the fit then leaves out"
                                  : fitted.type == LightType::Spot ? "a narrower fov"
                                                                   : "a smaller light size";
        lines.push_back(o.label + formatted(" covers %.3g x %.3g of the map's %d x %d pixels, too few for its shadow; "
                                            "a resolution of %s gives it 16, or %s",
                                            pixels[0], pixels[1], width, height, resolution.c_str(), other.c_str()));
    }
    return lines;
}

BakeScene Scene::bakeScene() const
{
    BakeScene b;
    b.light = lightFor(settings.width, settings.height);
    b.surfaces = surfaces.get();
    b.volumes = volumes.get();
    return b;
}

namespace {

bool isVolumeType(const json& object)
{
    const auto type = object.find("type");
    const ObjectType* known = type != object.end() && type->is_string() ? detail::findObjectType(*type) : nullptr;
    return known && known->volume;
}

// What the surfaces and the volumes of a scene are built from: the light (extents are measured
// in its view) and each group's objects, their frame paths substituted.
void groupKeys(const json& root, std::optional<int> frame, std::string& surfaceKey, std::string& volumeKey)
{
    json surfaces = json::array(), volumes = json::array();
    const auto light = root.find("light");
    const std::string lightKey = light == root.end() ? "" : light->dump();
    const auto objects = root.find("objects");
    if (objects != root.end() && objects->is_array()) {
        for (json object : *objects) {
            if (object.is_object()) {
                const auto file = object.find("file");
                if (file != object.end() && file->is_string() && frame) {
                    *file = substituteFrame(file->get<std::string>(), *frame);
                }
            }
            (object.is_object() && isVolumeType(object) ? volumes : surfaces).push_back(std::move(object));
        }
    }
    surfaceKey = lightKey + surfaces.dump();
    volumeKey = lightKey + volumes.dump();
}

json parseJson(const std::string& text, const std::string& path)
{
    try {
        json root = json::parse(text);
        detail::refuseDuplicateKeys(text, path);
        return root;
    } catch (const json::exception& e) {
        // nlohmann's message names the line and column ("[json.exception.parse_error.101]
        // parse error at line 3, column 5: syntax error ..."); drop its bracketed prefix.
        std::string what = e.what();
        const auto close = what.find("] ");
        DSM_THROW(SceneError, path << ": invalid JSON: " << (close == std::string::npos ? what : what.substr(close + 2)));
    }
}

// A scene file's folder, where its relative data paths start: the working folder for a pipe.
std::string sceneFolder(const std::string& path)
{
    std::error_code ec;
    const bool pipe = path == "-" || fs::status(path, ec).type() == fs::file_type::fifo || path.rfind("/dev/", 0) == 0 ||
                      path.rfind("/proc/", 0) == 0;
    return pipe ? "." : fs::path(path).parent_path().string();
}

constexpr std::uint64_t MAX_SCENE_BYTES = std::uint64_t(64) << 20; // far more than any scene file

} // namespace

Scene parseScene(const std::string& text, const std::string& path, const std::string& folder,
                 std::optional<int> frame, Scene* previous)
{
    const json root = parseJson(text, path);
    Scene scene;
    scene.path = path;
    scene.folder = folder;
    scene.frame = frame;
    groupKeys(root, frame, scene.surfaceKey, scene.volumeKey);
    // The frame before's surfaces or volumes, when this frame's are built from the same.
    const bool keepSurfaces = previous && previous->surfaces && previous->surfaceKey == scene.surfaceKey;
    const bool keepVolumes = previous && previous->volumes && previous->volumeKey == scene.volumeKey;
    const SceneValue top(root, "", scene.path);
    top.onlyKeys({"light", "camera", "map", "objects"});
    scene.light = parseLight(top.at("light"), scene.lightFit);
    if (top.has("camera")) {
        scene.camera = parseCamera(top.at("camera"));
    }
    if (top.has("map")) {
        parseMap(top.at("map"), scene);
    }
    if (scene.light.type == LightType::Point) {
        const BakeSettings& s = scene.settings;
        if (s.width != s.height) {
            DSM_THROW(SceneError, path << ": map.resolution: a point light's cube faces are square; give one number, not "
                                       << s.width << " x " << s.height);
        }
        if (s.width <= 2 * scene.light.cubeOverlap) {
            DSM_THROW(SceneError, path << ": light.overlap: faces of " << s.width << " pixels cannot reach "
                                       << scene.light.cubeOverlap << " pixels past their edges; expected an overlap below "
                                       << (s.width + 1) / 2);
        }
        if (scene.mipmap) {
            DSM_THROW(SceneError, path << ": map.mipmap: levels of a point light's cube faces are not made yet; "
                                       << "bake without \"mipmap\"");
        }
    }
    if (top.has("objects")) {
        const SceneValue objects = top.at("objects");
        if (!objects.raw().is_array()) {
            objects.fail("expected an array of objects, got " + describe(objects.raw()));
        }
        for (std::size_t i = 0; i < objects.raw().size(); ++i) {
            const bool volume = objects.raw()[i].is_object() && isVolumeType(objects.raw()[i]);
            if ((volume && keepVolumes) || (!volume && keepSurfaces)) {
                scene.objectExtents.push_back(previous->objectExtents[i]); // the same object, the same light
            } else {
                parseObject(objects.at(i), scene);
            }
        }
    }
    if (keepSurfaces) {
        scene.surfaces = std::move(previous->surfaces);
        scene.reusedSurfaces = true;
    } else if (scene.surfaces) {
        scene.surfaces->commit();
    }
    if (keepVolumes) {
        scene.volumes = std::move(previous->volumes);
        scene.reusedVolumes = true;
        scene.notes.insert(scene.notes.end(), previous->notes.begin(), previous->notes.end()); // the volumes' notes
    }
    if (scene.lightFit.extent) {
        bool anything = false, receivers = false;
        for (const ObjectExtent& o : scene.objectExtents) {
            anything = anything || (o.castsShadows && !o.extent.empty());
            receivers = receivers || !o.castsShadows;
        }
        if (!anything) {
            const char* key = scene.light.type == LightType::Spot ? "fov" : "size";
            DSM_THROW(SceneError, path << ": light." << key << ": omitted or \"auto\", so fitted to the objects, "
                                       << "but the scene has no " << (receivers ? "shadow-casting " : "")
                                       << "objects to fit; give the light's " << key);
        }
    }
    return scene;
}

Scene parseScene(const std::string& text, const std::string& path)
{
    return parseScene(text, path, fs::path(path).parent_path().string());
}

Scene loadScene(const std::string& path)
{
    // "-" is standard input; a scene from a pipe (standard input, <(...), /dev/fd/N) has no
    // folder of its own, so its relative paths are the working folder's, as the shell's are.
    if (path == "-") {
        return parseScene(readInputFile("/dev/stdin", "scene file", MAX_SCENE_BYTES), "standard input", ".");
    }
    return parseScene(readInputFile(path, "scene file", MAX_SCENE_BYTES), path, sceneFolder(path));
}

SceneOutline outlineScene(const std::string& path, const std::vector<std::optional<int>>& frames)
{
    Scene scene; // its light, map settings and folder; no objects are loaded
    scene.path = path;
    scene.folder = sceneFolder(path);
    const json root = parseJson(readInputFile(path, "scene file", MAX_SCENE_BYTES), path);
    const SceneValue top(root, "", scene.path);
    top.onlyKeys({"light", "camera", "map", "objects"});
    scene.light = parseLight(top.at("light"), scene.lightFit);
    if (top.has("map")) {
        parseMap(top.at("map"), scene);
    }
    if (top.has("objects") && top.at("objects").raw().is_array()) {
        const SceneValue objects = top.at("objects");
        for (std::size_t i = 0; i < objects.raw().size(); ++i) {
            const SceneValue object = objects.at(i);
            if (!object.raw().is_object() || !object.has("file")) {
                continue;
            }
            for (const std::optional<int>& frame : frames) {
                scene.frame = frame;
                resolve(object.at("file"), scene); // refuses a missing file, or a frame path without frames
                if (!object.at("file").raw().is_string() || !namesFrame(object.at("file").string())) {
                    break; // the same file at every frame
                }
            }
        }
    }
    SceneOutline outline;
    outline.settings = scene.settings;
    outline.lightType = scene.light.type;
    return outline;
}

std::string substituteFrame(const std::string& text, int frame)
{
    std::string out;
    out.reserve(text.size() + 8);
    for (std::size_t i = 0; i < text.size(); ++i) {
        if (text[i] == '$' && i + 1 < text.size() && text[i + 1] == '$') {
            out += '$';
            ++i;
        } else if (text[i] == '$' && i + 1 < text.size() && text[i + 1] == 'F') {
            int digits = 0;
            if (i + 2 < text.size() && text[i + 2] >= '2' && text[i + 2] <= '9') {
                digits = text[i + 2] - '0';
            }
            char number[32];
            std::snprintf(number, sizeof number, "%0*d", digits, frame);
            out += number;
            i += digits > 0 ? 2 : 1;
        } else {
            out += text[i];
        }
    }
    return out;
}

bool namesFrame(const std::string& text)
{
    for (std::size_t i = 0; i + 1 < text.size(); ++i) {
        if (text[i] == '$' && text[i + 1] == '$') {
            ++i;
        } else if (text[i] == '$' && text[i + 1] == 'F') {
            return true;
        }
    }
    return false;
}

std::vector<int> FrameRange::frames() const
{
    std::vector<int> out;
    for (long long f = first; f <= last; f += step) {
        out.push_back(static_cast<int>(f));
    }
    return out;
}

FrameRange parseFrameRange(const std::string& text)
{
    // A-B[:STEP] or A, whole numbers from 0 to 10^8; at most 10^6 frames.
    auto number = [&](const std::string& part, const char* what) {
        if (part.empty() || part.size() > 9 || part.find_first_not_of("0123456789") != std::string::npos) {
            DSM_THROW(ValueError, "--frames " << text << ": the " << what << " \"" << part
                                              << "\" is not a whole number from 0 to 99999999 (expected A-B[:STEP] or A)");
        }
        return std::stoi(part);
    };
    FrameRange r;
    const std::size_t colon = text.find(':');
    const std::string range = text.substr(0, colon);
    const std::size_t dash = range.find('-');
    r.first = number(range.substr(0, dash), "first frame");
    r.last = dash == std::string::npos ? r.first : number(range.substr(dash + 1), "last frame");
    r.step = colon == std::string::npos ? 1 : number(text.substr(colon + 1), "step");
    if (r.last < r.first) {
        DSM_THROW(ValueError, "--frames " << text << ": the last frame is before the first");
    }
    if (r.step < 1) {
        DSM_THROW(ValueError, "--frames " << text << ": the step must be at least 1");
    }
    if ((r.last - r.first) / r.step >= 1000000) {
        DSM_THROW(ValueError, "--frames " << text << ": more than a million frames");
    }
    return r;
}

SceneSequence::SceneSequence(const std::string& path) : mPath(path)
{
    mText = readInputFile(path == "-" ? "/dev/stdin" : path, "scene file", MAX_SCENE_BYTES);
    mFolder = sceneFolder(path);
    if (path == "-") {
        mPath = "standard input";
    }
    // Whether any object's file names a frame (a bad file only fails when a frame is parsed).
    try {
        const json root = json::parse(mText);
        const auto objects = root.find("objects");
        if (objects != root.end() && objects->is_array()) {
            for (const json& object : *objects) {
                const auto file = object.is_object() ? object.find("file") : object.end();
                mAnimated = mAnimated || (object.is_object() && file != object.end() && file->is_string() &&
                                          namesFrame(file->get<std::string>()));
            }
        }
        const auto map = root.find("map");
        mAsksForMaxError = map != root.end() && map->is_object() && map->contains("max_error");
    } catch (const json::exception&) {
    }
}

void SceneSequence::forget() { mScene.reset(); }

Scene& SceneSequence::load(int frame)
{
    auto next = std::make_unique<Scene>(parseScene(mText, mPath, mFolder, frame, mScene.get()));
    mScene = std::move(next);
    return *mScene;
}

} // namespace dsm
