// A peer's test suite: every Embree XML scene of Debian's embree-tools models folder through
// the real dsm bake, as a curves object, or as a mesh or points when it holds no curves. Each one bakes,
// or is refused for a reason docs/SCENE.md lists ("Embree's own models").

#include "CliTestUtil.h"

#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

using namespace dsm::test;
namespace fs = std::filesystem;

TEST_CASE("realdata: Embree's models bake, or are refused for a documented reason", "[apps][realdata]")
{
    const fs::path models = "/usr/share/doc/embree3/models";
    if (!fs::exists(models)) {
        WARN("skipped: " << models << " is missing (install Debian's embree-tools)");
        return;
    }
    const std::vector<std::string> reasons = {
        "contains no",                                    // (then the loaders found nothing they read)
        "(motion blur)",                                  // oriented_curves.xml.gz: <animated_positions>
    };
    std::vector<std::string> baked, refused;
    for (const auto& entry : fs::directory_iterator(models)) {
        const std::string name = entry.path().filename().string();
        if (name.size() < 4 || (name.substr(name.size() - 4) != ".xml" && name.find(".xml.gz") == std::string::npos)) {
            continue;
        }
        INFO(name);
        std::string error;
        bool ok = false;
        for (const char* type : {"curves", "mesh", "points"}) {
            writeText(tmpPath("model.json"), std::string(R"({"light": {"from": [0, 100, 0], "to": [0, 0, 0]},
                "map": {"resolution": [32, 32], "samples": 1},
                "objects": [{"type": ")") + type + R"(", "file": ")" + entry.path().string() + R"("}]})");
            const RunResult r = runDsm("bake '" + tmpPath("model.json") + "' -o '" + tmpPath("model.dtex") + "' -q");
            if (r.code == 0) {
                ok = true;
                break;
            }
            CHECK(lineCount(r.err) == 1);
            // "contains no ..." says only that this object type finds nothing: the next may.
            const bool nothingOfThisType = r.err.find("contains no") != std::string::npos;
            if (error.empty() || (error.find("contains no") != std::string::npos && !nothingOfThisType)) {
                error = r.err; // the most telling reason
            }
            if (!nothingOfThisType) {
                break; // a reason about the file itself; another loader would not do better
            }
        }
        if (ok) {
            baked.push_back(name);
            continue;
        }
        refused.push_back(name);
        INFO(error);
        CHECK(std::any_of(reasons.begin(), reasons.end(),
                          [&](const std::string& reason) { return error.find(reason) != std::string::npos; }));
    }
    std::string list;
    for (const std::string& b : baked) {
        list += " " + b;
    }
    std::string refusedList;
    for (const std::string& r : refused) {
        refusedList += " " + r;
    }
    INFO(baked.size() << " baked:" << list << "; refused:" << refusedList);
    CHECK(baked.size() >= 46); // 10 when the issue was filed; 17 before normal-oriented and Hermite curves, motion
                               // blur and subdivision surfaces
    WARN(baked.size() << " of " << baked.size() + refused.size() << " bake; refused:" << refusedList);
    CHECK(baked.size() + refused.size() == 47);
}
