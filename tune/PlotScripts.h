#pragma once
/// @file PlotScripts.h
/// @brief The command line's pictures are drawn by matplotlib: finding the project's scripts
/// and running Debian's Python on them (`dsm study`'s pareto.png, `dsm plot`).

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

} // namespace dsm
