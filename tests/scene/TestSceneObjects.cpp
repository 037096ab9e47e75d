#include "scene/detail/SceneObjects.h"
#include "scene/SceneFile.h"

#include <catch2/catch.hpp>

#include <map>
#include <string>
#include <vector>

using namespace dsm;

namespace {

const std::string LIGHT = R"("light": {"from": [0, 5, 0], "to": [0, 0, 0], "up": [0, 0, 1], "size": [1, 1]})";

Scene sceneWith(const std::string& object)
{
    return parseScene("{" + LIGHT + R"(, "objects": [)" + object + "]}", "s.json");
}

// Each type's keys, in the order its unknown-key message lists them (the file's schema:
// docs/SCENE.md's table of object types, plus the keys every object takes).
const std::map<std::string, std::string> KEYS = {
    {"quad", "type, center, normal, size, opacity, transform, motion, name, casts_shadows"},
    {"sphere", "type, center, radius, opacity, transform, motion, name, casts_shadows"},
    {"box", "type, min, max, opacity, transform, motion, name, casts_shadows"},
    {"mesh", "type, file, opacity, transform, motion, name, casts_shadows"},
    {"curves", "type, file, opacity, transform, motion, shape, basis, name, casts_shadows"},
    {"points", "type, file, random, radius, opacity, shape, transform, motion, name, casts_shadows"},
    {"box_volume", "type, min, max, density, transform, motion, name"},
    {"vdb", "type, file, grid, density_scale, color, shadow_tint, level_set, transform, motion, name"},
};

} // namespace

TEST_CASE("Object types: the unknown-type message lists every registered type, in order", "[scene][errors]")
{
    std::vector<std::string> names;
    for (const detail::ObjectType& type : detail::objectTypes()) {
        names.push_back(type.name);
    }
    // The order the message has always listed them in.
    CHECK(names == std::vector<std::string>{"quad", "sphere", "box", "mesh", "curves", "points", "box_volume", "vdb"});
    CHECK_THROWS_WITH(sceneWith(R"({"type": "cone"})"),
                      "s.json: objects[0].type: unknown object type \"cone\"; expected quad, sphere, box, mesh, "
                      "curves, points, box_volume or vdb");
    for (const std::string& name : names) {
        CHECK(detail::findObjectType(name) != nullptr);
        CHECK(detail::objectTypeList().find(name) != std::string::npos);
    }
    CHECK(detail::findObjectType("Quad") == nullptr); // type names are case-sensitive
}

TEST_CASE("Object types: every registered type refuses an unknown key, listing its own keys", "[scene][errors]")
{
    // The type's own parse checks its keys first, before anything it needs is missing: an
    // object of only a type and a typo names the typo, not the first missing key.
    for (const detail::ObjectType& type : detail::objectTypes()) {
        INFO(type.name);
        const auto keys = KEYS.find(type.name);
        REQUIRE(keys != KEYS.end()); // a new type needs its keys here
        CHECK_THROWS_WITH(sceneWith(std::string(R"({"type": ")") + type.name + R"(", "colour": 1})"),
                          "s.json: objects[0].colour: unknown key; expected one of: " + keys->second);
    }
}

TEST_CASE("Object types: name, transform and motion are read for every type before its own keys", "[scene][errors]")
{
    // The caller reads what every object shares before the type's parse: a bad name or
    // transform is named even beside a typo, and a volume refuses a motion whatever else.
    const std::string motion = R"([[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1], [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]])";
    for (const detail::ObjectType& type : detail::objectTypes()) {
        INFO(type.name);
        const std::string head = std::string(R"({"type": ")") + type.name + R"(", "colour": 1, )";
        CHECK_THROWS_WITH(sceneWith(head + R"("name": 3})"), "s.json: objects[0].name: expected a string, got 3");
        CHECK_THROWS_WITH(sceneWith(head + R"("transform": [1, 2, 3]})"),
                          "s.json: objects[0].transform: expected a 4x4 matrix (16 numbers or 4 rows of 4), got [1,2,3]");
        const bool volume = std::string(type.name) == "box_volume" || std::string(type.name) == "vdb";
        CHECK_THROWS_WITH(sceneWith(head + R"("transform": {"scale": 2}, "motion": )" + motion + "}"),
                          volume ? "s.json: objects[0].motion: volumes are not motion-blurred (docs/SCENE.md); "
                                   "give a \"transform\""
                                 : "s.json: objects[0].motion: \"motion\" replaces \"transform\": give one of the two");
    }
}

TEST_CASE("Object types: every object is placed once, labelled by its name or its type", "[scene]")
{
    // One extent per object in file order, whatever the type made (one mesh, a cloud, a
    // volume); only a quad is planar (it cannot shadow itself).
    const Scene s = parseScene("{" + LIGHT + R"(, "objects": [
        {"type": "quad", "center": [0, 0, 0], "size": [1, 1], "name": "ground"},
        {"type": "sphere", "center": [0, 1, 0], "radius": 0.25},
        {"type": "box", "min": [0, 0, 0], "max": [0.5, 0.5, 0.5], "transform": {"translate": [0, 2, 0]}},
        {"type": "points", "random": {"count": 10, "min": [0, 0, 0], "max": [0.5, 0.5, 0.5]}},
        {"type": "box_volume", "min": [0, 0, 0], "max": [1, 1, 1], "density": 1}]})",
                               "s.json");
    REQUIRE(s.objectExtents.size() == 5);
    const std::vector<std::string> labels = {"objects[0] \"ground\"", "objects[1] (sphere)", "objects[2] (box)",
                                             "objects[3] (points)", "objects[4] (box_volume)"};
    for (std::size_t i = 0; i < labels.size(); ++i) {
        INFO(i);
        CHECK(s.objectExtents[i].label == labels[i]);
        CHECK(s.objectExtents[i].planar == (i == 0));
        CHECK(!s.objectExtents[i].extent.empty());
    }
    // The box's transform lifts it by 2: from y = 2 to 2.5, depths 2.5 to 3 below the light at 5.
    CHECK(s.objectExtents[2].extent.minDepth() == Approx(2.5));
    CHECK(s.objectExtents[2].extent.maxDepth() == Approx(3.0));
    REQUIRE(s.surfaces);
    REQUIRE(s.volumes);
    CHECK(s.volumes->size() == 1);
}
