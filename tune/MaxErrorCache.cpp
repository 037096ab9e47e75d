#include "tune/MaxErrorCache.h"

#include "core/Error.h"
#include "core/Strings.h"
#include "io/TemporaryFile.h"

#include <nlohmann/json.hpp>

#include <dlfcn.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

namespace dsm {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// FNV-1a, 64 bits: a stable hash (std::hash may differ between builds).
std::uint64_t fnv1a(const std::string& text)
{
    std::uint64_t h = 14695981039346656037ull;
    for (const unsigned char c : text) {
        h = (h ^ c) * 1099511628211ull;
    }
    return h;
}

// A file's identity without reading it: path, size and modification time ("" if absent).
std::string fileIdentity(const fs::path& path)
{
    std::error_code ec;
    const auto size = fs::file_size(path, ec);
    if (ec) {
        return path.string() + " (absent)";
    }
    const auto time = fs::last_write_time(path, ec);
    return path.string() + " " + std::to_string(size) + " " +
           std::to_string(ec ? 0 : time.time_since_epoch().count());
}

// The binary this code runs in: the dsm executable or the Python module.
std::string binaryIdentity()
{
    Dl_info info{};
    if (::dladdr(reinterpret_cast<void*>(&maxErrorKey), &info) != 0 && info.dli_fname) {
        return fileIdentity(info.dli_fname);
    }
    return fileIdentity("/proc/self/exe");
}

} // namespace

std::string maxErrorKey(const Scene& scene, double maxError, const ExplicitKnobs& fixed)
{
    const BakeSettings& s = scene.settings;
    std::ostringstream key;
    key.precision(17);
    key << "dsm max_error 2\n" << binaryIdentity() << "\n" << scene.surfaceKey << "\n" << scene.volumeKey << "\n";
    if (scene.camera) {
        const CameraDesc& c = *scene.camera;
        key << "camera " << c.from.x << " " << c.from.y << " " << c.from.z << " " << c.to.x << " " << c.to.y << " "
            << c.to.z << " " << c.up.x << " " << c.up.y << " " << c.up.z << " " << c.fov << " " << c.width << " "
            << c.height << "\n";
    }
    key << "map " << s.width << " " << s.height << " " << s.samples << " " << s.minSamples << " " << s.epsilon << " "
        << s.volumeStep << " " << s.autoVolumeStep << " " << s.autoVolumeStepError << " "
        << toString(s.filter.type()) << " " << s.filter.width() << " " << s.filter.gaussianAlpha() << " " << s.seed
        << " " << s.cutoff << " " << s.tileSize << " " << int(s.valueEncoding) << " " << int(s.interpretation)
        << " " << s.shutterOpen << " " << s.shutterClose << " " << s.trace.maxHitsPerRay << " "
        << s.trace.meshDuplicateTolerance << " " << s.trace.curveCrossingRadii;
    for (const double h : s.volumeSteps) {
        key << " " << h;
    }
    key << "\nmax_error " << maxError << " fixed " << fixed.samples << fixed.volumeStep << fixed.epsilon << "\n";
    // The data files the objects name ("file": "..." in the keys' JSON), where they are now.
    static const std::regex file("\"file\":\"((?:[^\"\\\\]|\\\\.)*)\"");
    for (const std::string* group : {&scene.surfaceKey, &scene.volumeKey}) {
        for (std::sregex_iterator it(group->begin(), group->end(), file), end; it != end; ++it) {
            const std::string name = json::parse("\"" + (*it)[1].str() + "\"").get<std::string>();
            const fs::path path = fs::path(name).is_absolute() ? fs::path(name) : fs::path(scene.folder) / name;
            key << fileIdentity(path) << "\n";
        }
    }
    return formatted("%016llx", static_cast<unsigned long long>(fnv1a(key.str())));
}

std::string maxErrorCachePath(const std::string& folder, const std::string& key)
{
    return (fs::path(folder.empty() ? "." : folder) / (".dsm-max-error-" + key + ".json")).string();
}

std::optional<MaxErrorChoice> readCachedChoice(const std::string& folder, const std::string& key,
                                               const BakeSettings& base)
{
    std::ifstream in(maxErrorCachePath(folder, key));
    if (!in) {
        return std::nullopt;
    }
    try {
        const json j = json::parse(in);
        if (j.at("key").get<std::string>() != key) {
            return std::nullopt;
        }
        MaxErrorChoice c;
        c.settings = base;
        c.requested = j.at("requested").get<double>();
        c.settings.samples = j.at("samples").get<int>();
        c.settings.volumeStep = j.at("volume_step").get<double>();
        c.settings.volumeSteps = j.at("volume_steps").get<std::vector<double>>();
        c.settings.epsilon = j.at("epsilon").get<float>();
        c.pilotTiles = j.at("pilot_tiles").get<std::vector<int>>();
        c.probes = j.at("probes").get<std::size_t>();
        c.cameraProbes = j.at("camera_probes").get<std::size_t>();
        c.predicted = j.at("predicted").get<double>();
        c.achievedP99 = j.at("achieved_p99").get<double>();
        c.achievedMax = j.at("achieved_max").get<double>();
        c.met = j.at("met").get<bool>();
        c.hasVolumes = j.at("has_volumes").get<bool>();
        if (c.settings.samples < 1 || c.settings.samples > 64 || !(c.settings.epsilon >= 0.0f) ||
            !(c.settings.volumeStep > 0.0)) {
            return std::nullopt;
        }
        return c;
    } catch (const std::exception&) {
        return std::nullopt; // damaged or foreign: measured again and replaced
    }
}

void writeCachedChoice(const std::string& folder, const std::string& key, const MaxErrorChoice& c)
{
    const std::string path = maxErrorCachePath(folder, key);
    const json j = {{"key", key},
                    {"requested", c.requested},
                    {"samples", c.settings.samples},
                    {"volume_step", c.settings.volumeStep},
                    {"volume_steps", c.settings.volumeSteps},
                    {"epsilon", c.settings.epsilon},
                    {"pilot_tiles", c.pilotTiles},
                    {"probes", c.probes},
                    {"camera_probes", c.cameraProbes},
                    {"predicted", c.predicted},
                    {"achieved_p99", c.achievedP99},
                    {"achieved_max", c.achievedMax},
                    {"met", c.met},
                    {"has_volumes", c.hasVolumes}};
    // The writers' temporaries (io/TemporaryFile.h): a killed run's is removed by the next.
    removeStaleTemporaries(path);
    const std::string temporary = temporaryPathFor(path);
    {
        std::ofstream out(temporary);
        out << j.dump(1) << "\n";
        if (!out) {
            std::error_code ec;
            fs::remove(temporary, ec);
            return;
        }
    }
    try {
        renameIntoPlace(temporary, path);
    } catch (const IoError&) {
        // not kept: the cache is an optimisation
    }
}

} // namespace dsm
