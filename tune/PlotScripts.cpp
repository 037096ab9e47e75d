#include "tune/PlotScripts.h"

#include <cerrno>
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

} // namespace dsm
