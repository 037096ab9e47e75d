#include "pipeline/OutputPath.h"

#include "core/Error.h"
#include "core/Strings.h"
#include "io/TemporaryFile.h"

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <unistd.h>

namespace dsm {

std::filesystem::path outputFolder(const std::string& path)
{
    const std::filesystem::path p(path);
    return p.has_parent_path() ? p.parent_path() : std::filesystem::path(".");
}

void checkOutputPath(const std::string& path, std::initializer_list<const char*> extensions, const char* what,
                     const char* option)
{
    const std::string ext = lowerExtension(path);
    bool known = false;
    std::string list;
    for (const char* e : extensions) {
        known = known || ext == e;
        list += (list.empty() ? "" : " or ") + std::string(e);
    }
    if (!known) {
        DSM_THROW(ArgumentError, option << " " << path << ": " << what << " are written as " << list << " files");
    }
    const std::filesystem::path folder = outputFolder(path);
    std::error_code ec;
    if (!std::filesystem::is_directory(folder, ec)) {
        DSM_THROW(IoError, "cannot write '" << path << "': the folder '" << folder.string() << "' does not exist");
    }
    if (std::filesystem::is_directory(path, ec)) {
        DSM_THROW(IoError, "cannot write '" << path << "': it is a folder");
    }
    const std::string probe = temporaryPathFor(path);
    const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (fd < 0) {
        const int error = errno;
        DSM_THROW(IoError, "cannot write '" << path << "': cannot create a file in '" << folder.string()
                                            << "': " << std::strerror(error));
    }
    ::close(fd);
    ::unlink(probe.c_str());
}

} // namespace dsm
