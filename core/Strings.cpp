#include "core/Strings.h"

#include <algorithm>
#include <cstdarg>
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

std::string formatted(const char* format, ...)
{
    va_list args;
    va_start(args, format);
    va_list again;
    va_copy(again, args);
    const int n = std::vsnprintf(nullptr, 0, format, args);
    va_end(args);
    std::string text(static_cast<std::size_t>(std::max(n, 0)) + 1, '\0');
    std::vsnprintf(text.data(), text.size(), format, again);
    va_end(again);
    text.pop_back();
    return text;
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
