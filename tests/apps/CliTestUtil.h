#pragma once
// Runs the real dsm binary and captures its exit code, standard output and standard error.

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <string>
#include <vector>
#include <sys/wait.h>
#include <unistd.h>

namespace dsm::test {

struct RunResult
{
    int code = -1;
    std::string out, err;
};

inline std::string tmpPath(const std::string& name) { return std::string(DSM_TEST_TMP_DIR) + "/" + name; }

inline std::string readText(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

inline void writeText(const std::string& path, const std::string& text)
{
    std::ofstream(path, std::ios::binary) << text;
}

/// Runs `dsm ARGS` (a shell fragment; quote paths yourself), stdin from @a input if given.
/// @a environment: "NAME=value ..." set for this run only. @a launcher: a command that runs
/// dsm for it (for example one that drops privileges); the output files are opened before.
inline RunResult runDsm(const std::string& args, const std::string& input = "", const std::string& environment = "",
                        const std::string& launcher = "")
{
    static int counter = 0;
    // The process id keeps two test executables sharing this folder apart.
    const std::string base = tmpPath("run" + std::to_string(::getpid()) + "_" + std::to_string(++counter));
    std::string command = (environment.empty() ? "" : "env " + environment + " ") +
                          (launcher.empty() ? "" : launcher + " ") + std::string(DSM_EXE) + " " + args + " > '" +
                          base + ".out' 2> '" + base + ".err'";
    if (!input.empty()) {
        writeText(base + ".in", input);
        command += " < '" + base + ".in'";
    } else {
        command += " < /dev/null";
    }
    const int status = std::system(command.c_str());
    RunResult r;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    r.out = readText(base + ".out");
    r.err = readText(base + ".err");
    return r;
}

/// Number of lines in @a text (a last line without newline counts).
inline int lineCount(const std::string& text)
{
    int n = 0;
    for (char c : text) {
        n += c == '\n';
    }
    return n + (!text.empty() && text.back() != '\n');
}

/// @a text split at its newlines (a last line without newline counts; none is empty).
inline std::vector<std::string> lines(const std::string& text)
{
    std::vector<std::string> result;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) {
        result.push_back(line);
    }
    return result;
}

/// @a text with every time in seconds ("0.23 s", "ETA 1.5 s") replaced by "T s": the one part
/// of dsm's summaries and progress lines that differs from run to run, so a test can compare
/// the rest of the text whole.
inline std::string maskTimes(const std::string& text)
{
    static const std::regex seconds("[0-9]+\\.[0-9]+ s\\b");
    return std::regex_replace(text, seconds, "T s");
}

/// @a object without the members named @a keys (timings, which differ from run to run), so a
/// test can compare the rest of a --json summary whole.
inline nlohmann::json withoutKeys(nlohmann::json object, std::initializer_list<const char*> keys)
{
    for (const char* key : keys) {
        object.erase(key);
    }
    return object;
}

} // namespace dsm::test
