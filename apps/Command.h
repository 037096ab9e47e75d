#pragma once
/// @file Command.h
/// @brief The command line's commands: each file declares its own options on the main app and
/// returns what runs when it is the command given (pbrt's cmd/: options, then one library call).

#include "io/DeepShadowMap.h"

#include <CLI/CLI.hpp>

#include <functional>
#include <string>

namespace dsm::cli {

/// One command: its CLI11 subcommand and what runs when it is parsed (its exit status).
struct Command
{
    CLI::App* cli = nullptr;
    std::function<int()> run;
    /// Ctrl-C asks it to stop between buckets and clean up (Console.h), rather than leave at once.
    bool cooperative = false;
};

/// A number option's check: finite and in [lo, hi]. CLI::Range lets NaN through (every
/// comparison with it is false), and a NaN epsilon or width would then be used or ignored.
CLI::Validator finiteRange(double lo, double hi);
/// --filter's names: box, triangle, gaussian.
CLI::Validator filterNames();
/// --image of the commands that read a map: which image of an image set.
void addImageOption(CLI::App* command, std::string& image);
/// The reader's options for --image's choice.
DeepShadowMapOptions imageOptions(const std::string& image);

// In the order `dsm --help` lists them.
Command addDemoCommand(CLI::App& app);    // ExampleCommands.cpp
Command addBakeCommand(CLI::App& app);    // BakeCommand.cpp
Command addInfoCommand(CLI::App& app);    // InfoCommand.cpp
Command addDumpCommand(CLI::App& app);    // PixelCommands.cpp
Command addPlotCommand(CLI::App& app);    // PixelCommands.cpp
Command addLookupCommand(CLI::App& app);  // LookupCommand.cpp
Command addRenderCommand(CLI::App& app);  // RenderCommand.cpp
Command addSliceCommand(CLI::App& app);   // ImageCommands.cpp
Command addExportCommand(CLI::App& app);  // ImageCommands.cpp
Command addMipmapCommand(CLI::App& app);  // MapFileCommands.cpp
Command addPackCommand(CLI::App& app);    // MapFileCommands.cpp
Command addMergeCommand(CLI::App& app);   // MapFileCommands.cpp
Command addStitchCommand(CLI::App& app);  // MapFileCommands.cpp
Command addFarmCommand(CLI::App& app, int argc, char** argv); // FarmCommand.cpp
Command addStudyCommand(CLI::App& app);   // StudyCommand.cpp
Command addExampleCommand(CLI::App& app); // ExampleCommands.cpp
Command addCompletionCommand(CLI::App& app); // ManualCommands.cpp
Command addManCommand(CLI::App& app);        // ManualCommands.cpp (hidden)

} // namespace dsm::cli
