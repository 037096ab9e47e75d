#include "core/Strings.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>

namespace dsm {

std::string lowerCase(std::string text)
{
    std::transform(text.begin(), text.end(), text.begin(),
                   [](unsigned char c) { return c >= 'A' && c <= 'Z' ? char(c - 'A' + 'a') : char(c); });
    return text;
}

std::string lowerExtension(const std::string& path)
{
    return lowerCase(std::filesystem::path(path).extension().string());
}

bool hasExtension(const std::string& path, const std::string& extension)
{
    return path.size() >= extension.size() &&
           lowerCase(path.substr(path.size() - extension.size())) == extension;
}

std::string formatBytes(std::uint64_t bytes)
{
    std::ostringstream os;
    os.precision(3);
    if (bytes >= (1ull << 40)) {
        os << double(bytes) / double(1ull << 40) << " TiB";
    } else if (bytes >= (1ull << 30)) {
        os << double(bytes) / double(1ull << 30) << " GiB";
    } else if (bytes >= (1ull << 20)) {
        os << double(bytes) / double(1ull << 20) << " MiB";
    } else if (bytes >= 1024) {
        os << double(bytes) / 1024.0 << " KiB";
    } else {
        os << bytes << " bytes";
    }
    return os.str();
}

double shortestDecimal(float value)
{
    char text[32];
    for (int digits = 6; digits <= 9; ++digits) {
        std::snprintf(text, sizeof text, "%.*g", digits, double(value));
        if (std::strtof(text, nullptr) == value) {
            break;
        }
    }
    return std::strtod(text, nullptr);
}

} // namespace dsm
