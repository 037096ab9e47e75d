#include "io/TemporaryFile.h"

#include "core/Error.h"

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <string_view>
#include <unistd.h>

namespace dsm {

namespace fs = std::filesystem;

namespace {

std::atomic<unsigned> gCounter{0};

// This host's name with '/' (impossible) and empty names made safe for a file name.
std::string hostName()
{
    char buffer[256] = {};
    if (::gethostname(buffer, sizeof buffer - 1) != 0 || buffer[0] == '\0') {
        return "localhost";
    }
    std::string name(buffer);
    for (char& c : name) {
        if (c == '/' || c == '\0') {
            c = '_';
        }
    }
    return name;
}

const std::string& thisHost()
{
    static const std::string host = hostName();
    return host;
}

bool allDigits(std::string_view s)
{
    return !s.empty() && s.find_first_not_of("0123456789") == std::string_view::npos;
}

} // namespace

std::string temporaryPathFor(const std::string& destination)
{
    return destination + ".partial-" + thisHost() + "-" + std::to_string(::getpid()) + "-" +
           std::to_string(gCounter++);
}

void renameIntoPlace(const std::string& temporary, const std::string& destination)
{
    std::error_code ec;
    fs::rename(temporary, destination, ec);
    if (ec) {
        const std::string reason = ec.message();
        fs::remove(temporary, ec);
        DSM_THROW(IoError, "cannot rename '" << temporary << "' to '" << destination << "': " << reason);
    }
}

TemporaryFiles::~TemporaryFiles()
{
    for (const std::string& path : mPaths) {
        std::error_code ec;
        fs::remove(path, ec);
    }
}

std::string TemporaryFiles::add(const std::string& destination)
{
    mPaths.push_back(temporaryPathFor(destination));
    return mPaths.back();
}

std::vector<std::string> removeStaleTemporaries(const std::string& destination)
{
    std::vector<std::string> removed;
    const fs::path dest(destination);
    const fs::path folder = dest.has_parent_path() ? dest.parent_path() : fs::path(".");
    const std::string prefix = dest.filename().string() + ".partial-" + thisHost() + "-";
    std::error_code ec;
    fs::directory_iterator it(folder, ec);
    if (ec) {
        return removed;
    }
    for (const fs::directory_entry& entry : it) {
        const std::string name = entry.path().filename().string();
        if (name.compare(0, prefix.size(), prefix) != 0) {
            continue;
        }
        // The rest is PID-N (a host name may hold '-', which the prefix already matched), or
        // PID-N.partial-HOST-PID-M: the same process's temporary of its temporary (a point
        // light's face, written before the faces go into the map).
        const std::string_view rest = std::string_view(name).substr(prefix.size());
        const std::size_t dash = rest.find('-');
        if (dash == std::string_view::npos || !allDigits(rest.substr(0, dash)) || dash > 9) {
            continue;
        }
        std::string_view counter = rest.substr(dash + 1);
        const std::size_t nested = counter.find(".partial-");
        if (nested != std::string_view::npos) {
            const std::string inner = ".partial-" + thisHost() + "-" + std::string(rest.substr(0, dash)) + "-";
            if (counter.substr(nested, inner.size()) != inner || !allDigits(counter.substr(nested + inner.size()))) {
                continue;
            }
            counter = counter.substr(0, nested);
        }
        if (!allDigits(counter)) {
            continue;
        }
        const pid_t pid = static_cast<pid_t>(std::strtol(std::string(rest.substr(0, dash)).c_str(), nullptr, 10));
        if (pid <= 0 || pid == ::getpid() || ::kill(pid, 0) == 0 || errno != ESRCH) {
            continue; // alive, or not ours to judge (EPERM: another user's live process)
        }
        if (fs::remove(entry.path(), ec)) {
            removed.push_back(entry.path().string());
        }
    }
    return removed;
}

} // namespace dsm
