// Option checks that several commands share (apps/Command.h).

#include "apps/Command.h"

#include <cmath>
#include <cstdlib>
#include <sstream>

namespace dsm::cli {

CLI::Validator finiteRange(double lo, double hi)
{
    std::ostringstream range;
    range << "in [" << lo << ", " << hi << "]";
    const std::string description = range.str();
    return CLI::Validator(
        [lo, hi, description](std::string& text) -> std::string {
            char* end = nullptr;
            const double v = std::strtod(text.c_str(), &end);
            if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v) || v < lo || v > hi) {
                return "expected a finite number " + description + ", got " + text;
            }
            return "";
        },
        "NUMBER " + description);
}

CLI::Validator filterNames() { return CLI::IsMember({"box", "triangle", "gaussian"}); }

void addImageOption(CLI::App* command, std::string& image)
{
    command->add_option("--image", image, "which image of an image set: its name or index (default: the first)");
}

DeepShadowMapOptions imageOptions(const std::string& image)
{
    DeepShadowMapOptions options;
    options.image = image;
    return options;
}

} // namespace dsm::cli
