// dsm: the deep shadow map command line. Parses the arguments, runs the one command given
// (apps/*Command*.cpp, each a shell over the libraries) and turns its outcome into an exit
// status: 0, 1 for bad input, 2 for bad arguments, 128 + the signal when interrupted.

#include "apps/Command.h"
#include "apps/Console.h"
#include "core/Error.h"

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <vector>

namespace {

using namespace dsm;
using namespace dsm::cli;

// Levenshtein distance, for suggesting the command a typo meant.
std::size_t editDistance(const std::string& a, const std::string& b)
{
    std::vector<std::size_t> row(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) {
        row[j] = j;
    }
    for (std::size_t i = 1; i <= a.size(); ++i) {
        std::size_t diagonal = row[0];
        row[0] = i;
        for (std::size_t j = 1; j <= b.size(); ++j) {
            const std::size_t up = row[j];
            row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
            diagonal = up;
        }
    }
    return row[b.size()];
}

// "dsm bak": the unknown command and the nearest known one, instead of CLI11's "A subcommand
// is required". Empty when argv[1] is an option or a known command.
std::string unknownCommandMessage(const CLI::App& app, int argc, char** argv)
{
    if (argc < 2 || argv[1][0] == '-') {
        return "";
    }
    const std::string given = argv[1];
    std::string nearest;
    std::size_t best = SIZE_MAX;
    for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
        if (sub->get_name() == given) {
            return "";
        }
        const std::size_t d = editDistance(given, sub->get_name());
        if (d < best) {
            best = d;
            nearest = sub->get_name();
        }
    }
    std::string message = "unknown command '" + given + "'";
    if (best <= std::max<std::size_t>(2, given.size() / 3)) {
        message += "; did you mean '" + nearest + "'?";
    }
    return message;
}

// The command the arguments name, for pointing at its own --help ("see dsm bake --help").
std::string helpHint(const CLI::App& app, int argc, char** argv)
{
    for (int i = 1; i < argc; ++i) {
        for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
            if (sub->get_name() == argv[i]) {
                return "see dsm " + sub->get_name() + " --help";
            }
        }
    }
    return "see dsm --help";
}

} // namespace

int main(int argc, char** argv)
{
    CLI::App app{"dsm: bake, inspect and look up deep shadow maps"};
    app.require_subcommand(1);
    app.set_version_flag("--version", "dsm 0.1.0");
    const std::vector<Command> commands = {
        addDemoCommand(app),   addBakeCommand(app),   addInfoCommand(app),       addDumpCommand(app),
        addPlotCommand(app),   addLookupCommand(app), addRenderCommand(app),     addSliceCommand(app),
        addExportCommand(app), addMipmapCommand(app), addPackCommand(app),       addMergeCommand(app),
        addStitchCommand(app), addFarmCommand(app, argc, argv), addStudyCommand(app), addExampleCommand(app)};

    if (const std::string unknown = unknownCommandMessage(app, argc, argv); !unknown.empty()) {
        std::fprintf(stderr, "dsm: %s (see dsm --help)\n", unknown.c_str());
        return 2;
    }
    const std::string hint = helpHint(app, argc, argv);
    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        std::fprintf(stderr, "dsm: %s (%s)\n", e.what(), hint.c_str());
        return 2;
    }
    const auto given = std::find_if(commands.begin(), commands.end(), [](const Command& c) { return c.cli->parsed(); });
    installSignalHandlers(given != commands.end() && given->cooperative);
    try {
        return given == commands.end() ? 0 : given->run();
    } catch (const InterruptedError&) {
        std::fprintf(stderr, "dsm: interrupted\n");
        return interruptedExitCode();
    } catch (const ArgumentError& e) {
        std::fprintf(stderr, "dsm: %s (%s)\n", e.what(), hint.c_str());
        return 2;
    } catch (const dsm::Error& e) {
        std::fprintf(stderr, "dsm: %s\n", e.what());
        return 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "dsm: unexpected error: %s\n", e.what());
        return 1;
    }
}
