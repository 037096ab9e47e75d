// libFuzzer target for scene files: any text parses into a scene or throws dsm::Error, never
// a crash, a hang or a huge allocation. Relative paths resolve inside an empty scratch
// folder, so inputs exercise the JSON checks and the built-in shapes and volumes.

#include "scene/SceneFile.h"
#include "core/Error.h"

#include <cstdint>
#include <filesystem>
#include <string>
#include <unistd.h>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    static const std::string folder = [] {
        const std::string f = "/tmp/dsm-fuzz-scene-" + std::to_string(::getpid());
        std::filesystem::create_directories(f);
        return f;
    }();
    try {
        const dsm::Scene scene =
            dsm::parseScene(std::string(reinterpret_cast<const char*>(data), size), folder + "/scene.json");
        (void)scene.bakeScene();
    } catch (const dsm::Error&) {
    }
    return 0;
}
