// dsm: the deep shadow map command line. Parses the arguments, runs the one command given
// (apps/*Command*.cpp, each a shell over the libraries) and turns its outcome into an exit
// status: 0, 1 for bad input, 2 for bad arguments, 128 + the signal when interrupted.

#include "apps/Command.h"
#include "apps/Console.h"
#include "apps/HelpFormatter.h"
#include "core/Error.h"

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <iostream>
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

// The name of @a names nearest @a given, if near enough to be what a typo meant ("" if none).
std::string nearestName(const std::string& given, const std::vector<std::string>& names)
{
    std::string nearest;
    std::size_t best = SIZE_MAX;
    for (const std::string& name : names) {
        const std::size_t d = editDistance(given, name);
        if (d < best) {
            best = d;
            nearest = name;
        }
    }
    return best <= std::max<std::size_t>(2, given.size() / 3) ? nearest : "";
}

std::vector<std::string> commandNames(const CLI::App& app)
{
    std::vector<std::string> names;
    for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
        names.push_back(sub->get_name());
    }
    return names;
}

// "dsm bak": the unknown command and the nearest known one; "dsm --nope": an option before
// any command. Instead of CLI11's "A subcommand is required". Empty when argv[1] is a known
// command or the program's own --help or --version.
std::string unknownCommandMessage(const CLI::App& app, const std::string& given)
{
    if (given == "-h" || given == "--help" || given == "--version") {
        return "";
    }
    if (!given.empty() && given[0] == '-') {
        return "unknown option '" + given + "'; a command comes first: dsm COMMAND [OPTIONS]";
    }
    const std::vector<std::string> names = commandNames(app);
    if (std::find(names.begin(), names.end(), given) != names.end()) {
        return "";
    }
    const std::string nearest = nearestName(given, names);
    return "unknown command '" + given + "'" + (nearest.empty() ? "" : "; did you mean '" + nearest + "'?");
}

// "dsm bake ... --sample 2": the first option @a command does not have, and the nearest one it
// does; empty if every option is known.
std::string unknownOptionMessage(const CLI::App& command, int argc, char** argv)
{
    std::vector<std::string> names;
    for (const CLI::Option* o : command.get_options()) {
        for (const std::string& n : o->get_lnames()) {
            names.push_back("--" + n);
        }
    }
    for (int i = 2; i < argc; ++i) {
        const std::string word = argv[i];
        if (word.size() < 3 || word.compare(0, 2, "--") != 0) {
            continue;
        }
        const std::string name = word.substr(0, word.find('='));
        if (std::find(names.begin(), names.end(), name) == names.end()) {
            const std::string nearest = nearestName(name, names);
            return "unknown option '" + name + "' for dsm " + command.get_name() +
                   (nearest.empty() ? "" : "; did you mean '" + nearest + "'?");
        }
    }
    return "";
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
    CLI::App app{"dsm: bake, inspect and look up deep shadow maps", "dsm"}; // usage says dsm, not a path
    app.formatter(std::make_shared<HelpFormatter>()); // before the commands, which inherit it
    app.require_subcommand(1);
    app.set_version_flag("--version", "dsm 0.1.0");
    const std::vector<Command> commands = {
        addDemoCommand(app),   addBakeCommand(app),   addInfoCommand(app),       addDumpCommand(app),
        addPlotCommand(app),   addLookupCommand(app), addRenderCommand(app),     addSliceCommand(app),
        addExportCommand(app), addMipmapCommand(app), addPackCommand(app),       addMergeCommand(app),
        addStitchCommand(app), addFarmCommand(app, argc, argv), addStudyCommand(app), addExampleCommand(app),
        addCompletionCommand(app), addManCommand(app)};

    // dsm help [COMMAND]: the same help as --help.
    if (argc >= 2 && std::string(argv[1]) == "help") {
        if (argc == 2) {
            std::cout << app.help();
            return 0;
        }
        const std::vector<std::string> names = commandNames(app);
        if (argc > 3 || std::find(names.begin(), names.end(), argv[2]) == names.end()) {
            const std::string given = argv[2];
            const std::string nearest = nearestName(given, names);
            const std::string what = argc > 3 ? "help takes one command"
                                              : "unknown command '" + given + "'" +
                                                    (nearest.empty() ? "" : "; did you mean '" + nearest + "'?");
            std::fprintf(stderr, "dsm: %s (see dsm --help)\n", what.c_str());
            return 2;
        }
        std::cout << app.get_subcommand(argv[2])->help("dsm");
        return 0;
    }
    if (const std::string unknown = argc >= 2 ? unknownCommandMessage(app, argv[1]) : ""; !unknown.empty()) {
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
    } catch (const CLI::ExtrasError& e) {
        const CLI::App* command = argc >= 2 ? app.get_subcommand_ptr(argv[1]).get() : nullptr;
        const std::string unknown = command ? unknownOptionMessage(*command, argc, argv) : "";
        std::fprintf(stderr, "dsm: %s (%s)\n", unknown.empty() ? e.what() : unknown.c_str(), hint.c_str());
        return 2;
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
