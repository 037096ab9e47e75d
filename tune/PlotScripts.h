#pragma once
/// @file PlotScripts.h
/// @brief The toolkit's plots are drawn by matplotlib: finding the project's scripts and
/// running Debian's Python on them (`dsm study`'s pareto.png, `dsm plot`'s V(z)).

#include "io/DeepShadowMap.h"

#include <optional>
#include <string>
#include <vector>

namespace dsm {

/// @brief The path of script @a name: $@a envVar if set, else share/dsm/NAME beside the
/// installed binary, else scripts/NAME in the source tree; empty if none exists.
std::string findScript(const std::string& name, const char* envVar);

/// @brief Runs `python SCRIPT ARGS...` (python: $DSM_PYTHON, else /usr/bin/python3, else
/// python3 on the PATH) and returns its exit status: 127 if it could not start. The project's
/// scripts exit 3 when matplotlib is missing.
int runPython(const std::string& script, const std::vector<std::string>& args);

/// @brief Draws pixel (@a i, @a j)'s V(z) of @a map into @a output (.png, .pdf or .svg) with
/// scripts/plot_vz.py, like RenderMan's dsview: its nodes, the function readers interpolate,
/// and with @a pointDepth a point marked at that depth. Written to a temporary name and
/// renamed into place. @a mapName titles it.
/// @throw IoError when the script is missing or fails (matplotlib missing: said so)
void drawPixelPlot(const DeepShadowMap& map, const std::string& mapName, int i, int j,
                   const std::optional<double>& pointDepth, const std::string& output);

} // namespace dsm
