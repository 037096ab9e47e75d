#include "tune/PlotScripts.h"

#include "core/Error.h"
#include "core/Strings.h"
#include "io/TemporaryFile.h"

#include <nlohmann/json.hpp>

#include <cerrno>
#include <fstream>
#include <sstream>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sys/wait.h>
#include <unistd.h>

namespace dsm {

namespace fs = std::filesystem;

std::string findScript(const std::string& name, const char* envVar)
{
    if (const char* env = std::getenv(envVar)) {
        return env;
    }
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (!ec) {
        const fs::path installed = exe.parent_path().parent_path() / "share" / "dsm" / name;
        if (fs::exists(installed, ec)) {
            return installed.string();
        }
    }
#ifdef DSM_SOURCE_DIR
    const fs::path source = fs::path(DSM_SOURCE_DIR) / "scripts" / name;
    if (fs::exists(source, ec)) {
        return source.string();
    }
#endif
    return {};
}

int runPython(const std::string& script, const std::vector<std::string>& args)
{
    std::string python = "python3";
    if (const char* env = std::getenv("DSM_PYTHON")) {
        python = env;
    } else if (::access("/usr/bin/python3", X_OK) == 0) {
        python = "/usr/bin/python3"; // Debian's, with Debian's matplotlib
    }
    std::vector<std::string> all{python, script};
    all.insert(all.end(), args.begin(), args.end());
    std::vector<char*> argv; // built before fork: the child must not allocate
    for (std::string& a : all) {
        argv.push_back(a.data());
    }
    argv.push_back(nullptr);
    std::fflush(nullptr);
    const pid_t pid = ::fork();
    if (pid < 0) {
        return 127;
    }
    if (pid == 0) {
        // Only async-signal-safe calls between fork and exec: a bake's threads may exist.
        ::execvp(argv[0], argv.data());
        ::_exit(127);
    }
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0) {
        if (errno != EINTR) {
            return 127;
        }
    }
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

void drawPixelPlot(const DeepShadowMap& map, const std::string& mapName, int i, int j,
                   const std::optional<double>& pointDepth, const std::string& output)
{
    using nlohmann::json;
    const VisibilityFunction f = map.pixelFunction(i, j);
    json data;
    std::ostringstream title;
    title << mapName << ", pixel (" << i << ", " << j << "): " << f.size() << " node" << (f.size() == 1 ? "" : "s")
          << ", " << toString(map.header().interpretation) << ", epsilon " << shortestDecimal(map.header().epsilon);
    data["title"] = title.str();
    data["interpretation"] = toString(map.header().interpretation);
    data["channels"] = f.empty() ? map.channels() : f.channels();
    json depths = json::array(), values = json::array();
    for (std::size_t k = 0; k < f.size(); ++k) {
        depths.push_back(f.depth(k));
        json v = json::array();
        for (int c = 0; c < f.channels(); ++c) {
            v.push_back(f.value(k, c));
        }
        values.push_back(v);
    }
    data["depths"] = depths;
    data["values"] = values;
    if (pointDepth) {
        float v[3];
        LookupContext context;
        map.pixelVisibility(i, j, *pointDepth, v, context);
        data["point"] = {{"depth", *pointDepth}, {"visibility", std::vector<float>(v, v + map.channels())}};
    }
    const std::string script = findScript("plot_vz.py", "DSM_PLOT_VZ_SCRIPT");
    if (script.empty()) {
        DSM_THROW(IoError, "dsm plot draws with scripts/plot_vz.py, which is not installed beside dsm "
                           "(share/dsm) nor in the source tree; set DSM_PLOT_VZ_SCRIPT");
    }
    const std::string temp = temporaryPathFor(output) + std::filesystem::path(output).extension().string();
    const std::string dataPath = temporaryPathFor(output) + ".json";
    {
        std::ofstream out(dataPath);
        out << data.dump() << "\n";
        if (!out) {
            DSM_THROW(IoError, "cannot write '" << dataPath << "'");
        }
    }
    const int status = runPython(script, {dataPath, temp});
    std::remove(dataPath.c_str());
    if (status != 0) {
        std::remove(temp.c_str());
        DSM_THROW(IoError, "cannot draw " << output << ": " << script << " exited with status " << status
                                          << (status == 3 ? " (matplotlib is missing: on Debian, apt-get install "
                                                            "python3-matplotlib)"
                                                          : status == 127 ? " (Python 3 did not start; set DSM_PYTHON)"
                                                                          : ""));
    }
    renameIntoPlace(temp, output);
}

} // namespace dsm
