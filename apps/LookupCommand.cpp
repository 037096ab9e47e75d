// dsm lookup: filtered visibility at world points (--world, or x y z lines from --points), with
// the reader's defaults for what is not given (io/LookupRequest.h).

#include "apps/Command.h"
#include "apps/Console.h"
#include "io/DeepShadowMap.h"
#include "io/LookupRequest.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <vector>

namespace dsm::cli {

namespace {

using nlohmann::json;

struct LookupArgs
{
    std::string map, image, points;
    std::vector<double> world, normal;
    std::string filter;         ///< empty: the map's recommended lookup filter
    double width = -1;          ///< < 0: that filter's width (or 2 for a named filter)
    std::optional<double> bias; ///< unset: the map's self-shadowing bias for each point
    double footprint = 0.0;     ///< world radius of the lookup, for mip-mapped maps
    bool json = false;
};

int runLookup(const LookupArgs& a)
{
    if (a.world.empty() && a.points.empty()) {
        DSM_USAGE("lookup needs --world X Y Z or --points FILE");
    }
    const DeepShadowMap map(a.map, imageOptions(a.image));
    LookupRequest request;
    request.filter = a.filter;
    request.width = a.width;
    request.bias = a.bias;
    request.footprint = a.footprint;
    if (!a.normal.empty()) {
        request.normal = Vec3(a.normal[0], a.normal[1], a.normal[2]);
    }
    const LookupOptions options = lookupOptionsFor(&map, request, "--");
    if (a.footprint > 0 && map.mipLevels() == 0) {
        warn("--footprint is ignored: " + a.map + " has no mip levels (dsm mipmap adds them)");
    }
    if (a.bias && !a.normal.empty()) {
        warn("--normal is ignored with --bias: a normal scales the map's own bias, which --bias replaces");
    }
    LookupContext context;
    auto print = [&](const Vec3& p, const LookupOptions& at) {
        const auto v = map.visibilityRgb(p, at, context);
        if (a.json) {
            json j = {{"point", {p.x, p.y, p.z}}};
            if (map.channels() == 3) {
                j["visibility"] = {v[0], v[1], v[2]};
            } else {
                j["visibility"] = v[0];
            }
            std::cout << j.dump() << "\n";
        } else if (map.channels() == 3) {
            std::printf("%.6g %.6g %.6g\n", double(v[0]), double(v[1]), double(v[2]));
        } else {
            std::printf("%.6g\n", double(v[0]));
        }
    };
    if (!a.world.empty()) {
        if (!std::isfinite(a.world[0] + a.world[1] + a.world[2])) {
            DSM_USAGE("--world is " << a.world[0] << " " << a.world[1] << " " << a.world[2]
                                    << "; expected three finite numbers");
        }
        print({a.world[0], a.world[1], a.world[2]}, options);
        return 0;
    }
    std::ifstream file;
    std::istream* in = &std::cin;
    if (a.points != "-") {
        file.open(a.points);
        if (!file) {
            DSM_THROW(IoError, "cannot open points file '" << a.points << "': " << std::strerror(errno));
        }
        in = &file;
    }
    // One output line per input line, so that the two paste side by side: a comment or a blank
    // line is printed back as it is (--json: as {"line": N, "text": ...}).
    std::string line;
    bool warnedNormals = false;
    for (int number = 1; std::getline(*in, line); ++number) {
        if (!line.empty() && line.back() == '\r') {
            line.pop_back();
        }
        const std::size_t first = line.find_first_not_of(" \t");
        if (first == std::string::npos || line[first] == '#') {
            if (a.json) { // a comment in another encoding than UTF-8 is kept, its bad bytes replaced
                std::cout << json{{"line", number}, {"text", line}}.dump(-1, ' ', false,
                                                                         json::error_handler_t::replace)
                          << "\n";
            } else {
                std::printf("%s\n", line.c_str());
            }
            continue;
        }
        // Fields split at commas (CSV) or else at spaces; each a whole finite number.
        std::vector<std::string> fields;
        if (line.find(',') != std::string::npos) {
            std::istringstream ss(line);
            for (std::string field; std::getline(ss, field, ',');) {
                fields.push_back(field);
            }
            if (line.back() == ',') {
                fields.emplace_back();
            }
        } else {
            std::istringstream ss(line);
            for (std::string field; ss >> field;) {
                fields.push_back(field);
            }
        }
        std::vector<double> v;
        bool numbers = true;
        for (const std::string& field : fields) {
            const std::size_t b = field.find_first_not_of(" \t"), e = field.find_last_not_of(" \t");
            const std::string text = b == std::string::npos ? "" : field.substr(b, e - b + 1);
            char* end = nullptr;
            const double x = std::strtod(text.c_str(), &end);
            numbers = numbers && !text.empty() && end == text.c_str() + text.size() && std::isfinite(x);
            v.push_back(x);
        }
        const bool normalOk = v.size() != 6 || (numbers && std::isfinite(length(Vec3(v[3], v[4], v[5]))) &&
                                                length(Vec3(v[3], v[4], v[5])) > 0.0);
        if ((v.size() != 3 && v.size() != 6) || !numbers || !normalOk) {
            DSM_THROW(ValueError, (a.points == "-" ? std::string("standard input") : a.points)
                                      << ": line " << number << ": expected \"x y z\" or \"x y z nx ny nz\" (finite "
                                      << "numbers, separated by spaces or commas; a non-zero normal), got \"" << line
                                      << "\"");
        }
        LookupOptions at = options;
        if (v.size() == 6 && !a.bias) {
            at.normal = Vec3(v[3], v[4], v[5]); // this point's own normal slope-scales its bias
        } else if (v.size() == 6 && !warnedNormals) {
            warn("the points' normals are ignored with --bias: a normal scales the map's own bias, which --bias "
                 "replaces");
            warnedNormals = true;
        }
        print({v[0], v[1], v[2]}, at);
    }
    return 0;
}

} // namespace

Command addLookupCommand(CLI::App& app)
{
    auto a = std::make_shared<LookupArgs>();
    CLI::App* cmd = app.add_subcommand("lookup", "Filtered visibility at world points");
    cmd->add_option("map", a->map, "a .dtex map")->required();
    auto* world = cmd->add_option("--world", a->world, "X Y Z: one world point")->expected(3);
    auto* points = cmd->add_option("--points", a->points,
                                   "file of 'x y z' or 'x y z nx ny nz' lines (spaces or commas), or - for stdin");
    world->excludes(points);
    cmd->add_option("--filter", a->filter,
                    "box, triangle (bilinear) or gaussian (default: the map's lookup_filter, triangle 2)")
        ->check(filterNames());
    cmd->add_option("--width", a->width, "filter width in pixels (default: the map's, or 2)")
        ->check(finiteRange(1e-3, 1024.0));
    cmd->add_option("--bias", a->bias,
                    "depth bias against self-shadowing (default: the map's own for each point, for a surface at "
                    "45 degrees or along --normal; 0 for points inside volumes)");
    cmd->add_option("--normal", a->normal, "NX NY NZ: the surface normal at the points, for the bias")->expected(3);
    cmd->add_option("--footprint", a->footprint,
                    "R: the world radius each lookup stands for; a mip-mapped map (dsm mipmap) reads the "
                    "levels that fit it")
        ->check(finiteRange(0.0, 1e30));
    cmd->add_flag("--json", a->json, "print JSON, one object a line");
    addImageOption(cmd, a->image);
    return {cmd, [a] { return runLookup(*a); }};
}

} // namespace dsm::cli
