#include "core/InputFile.h"

#include "core/Error.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <system_error>

namespace dsm {

namespace {

namespace fs = std::filesystem;

// The file's type, symlinks followed, or an IoError naming why it cannot be read.
fs::file_type inputType(const std::string& path, const char* what)
{
    std::error_code ec;
    const fs::file_status status = fs::status(path, ec);
    if (status.type() == fs::file_type::not_found) {
        DSM_THROW(IoError, "cannot open " << what << " '" << path << "': No such file or directory");
    }
    if (ec) {
        DSM_THROW(IoError, "cannot open " << what << " '" << path << "': " << ec.message());
    }
    if (status.type() == fs::file_type::directory) {
        DSM_THROW(IoError, "cannot open " << what << " '" << path << "': it is a directory, expected a file");
    }
    return status.type();
}

std::string sizeText(std::uint64_t bytes)
{
    char text[64];
    std::snprintf(text, sizeof text, "%.1f MiB", static_cast<double>(bytes) / (1024.0 * 1024.0));
    return text;
}

// The size of a file known to be regular, checked against the limit and for readability.
std::uint64_t checkRegularFile(const std::string& path, const char* what, std::uint64_t maxBytes)
{
    std::error_code ec;
    const std::uint64_t size = fs::file_size(path, ec);
    if (ec) {
        DSM_THROW(IoError, "cannot open " << what << " '" << path << "': " << ec.message());
    }
    if (size > maxBytes) {
        DSM_THROW(IoError, "cannot open " << what << " '" << path << "': it is " << sizeText(size)
                                          << ", more than the " << sizeText(maxBytes) << " a " << what
                                          << " may have");
    }
    std::FILE* f = std::fopen(path.c_str(), "rb"); // a regular file: opening cannot block
    if (!f) {
        const int error = errno;
        DSM_THROW(IoError, "cannot open " << what << " '" << path << "': " << std::strerror(error));
    }
    std::fclose(f);
    return size;
}

} // namespace

std::uint64_t checkInputFile(const std::string& path, const char* what, std::uint64_t maxBytes)
{
    if (inputType(path, what) != fs::file_type::regular) {
        DSM_THROW(IoError, "cannot open " << what << " '" << path
                                          << "': not a regular file (a device, pipe or socket), expected a file");
    }
    return checkRegularFile(path, what, maxBytes);
}

std::string readInputFile(const std::string& path, const char* what, std::uint64_t maxBytes)
{
    const fs::file_type type = inputType(path, what);
    if (type == fs::file_type::regular) {
        checkRegularFile(path, what, maxBytes);
    } else if (type != fs::file_type::fifo) {
        DSM_THROW(IoError, "cannot open " << what << " '" << path
                                          << "': not a regular file or pipe (a device or socket), expected a file");
    }
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) {
        const int error = errno;
        DSM_THROW(IoError, "cannot open " << what << " '" << path << "': " << std::strerror(error));
    }
    std::string text;
    char buffer[1 << 16];
    std::size_t got;
    while ((got = std::fread(buffer, 1, sizeof buffer, f)) > 0) {
        if (text.size() + got > maxBytes) {
            std::fclose(f);
            DSM_THROW(IoError, "cannot read " << what << " '" << path << "': it is more than the " << sizeText(maxBytes)
                                              << " a " << what << " may have");
        }
        text.append(buffer, got);
    }
    const bool failed = std::ferror(f) != 0;
    const int error = errno;
    std::fclose(f);
    if (failed) {
        DSM_THROW(IoError, "cannot read " << what << " '" << path << "': " << std::strerror(error));
    }
    return text;
}

} // namespace dsm
