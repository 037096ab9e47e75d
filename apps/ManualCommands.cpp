// dsm completion bash and dsm man: a bash completion script and the man page, generated from
// the same option tables as --help, so that neither can fall behind the commands.

#include "apps/Command.h"
#include "apps/Console.h"
#include "apps/HelpFormatter.h"

#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>

namespace dsm::cli {

namespace {

std::vector<const CLI::App*> commandsOf(const CLI::App& app)
{
    std::vector<const CLI::App*> commands;
    for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
        if (!sub->get_group().empty()) { // the hidden ones (this file's man) stay out
            commands.push_back(sub);
        }
    }
    return commands;
}

// An option's names as the user types them: "-o, --output".
std::string optionNames(const CLI::Option& o)
{
    std::string names;
    for (const std::string& s : o.get_snames()) {
        names += (names.empty() ? "-" : ", -") + s;
    }
    for (const std::string& l : o.get_lnames()) {
        names += (names.empty() ? "--" : ", --") + l;
    }
    return names;
}

std::string bashCompletion(const CLI::App& app)
{
    std::ostringstream os;
    os << "# bash completion for dsm (dsm completion bash), generated from its option tables.\n"
       << "_dsm()\n{\n"
       << "    local cur=\"${COMP_WORDS[COMP_CWORD]}\" words=\"\"\n"
       << "    if [ \"$COMP_CWORD\" -eq 1 ]; then\n"
       << "        words=\"";
    std::string commands;
    for (const CLI::App* c : commandsOf(app)) {
        commands += (commands.empty() ? "" : " ") + c->get_name();
    }
    os << commands << " help\"\n"
       << "        COMPREPLY=($(compgen -W \"$words\" -- \"$cur\"))\n"
       << "        return\n"
       << "    fi\n"
       << "    case \"${COMP_WORDS[1]}\" in\n";
    for (const CLI::App* c : commandsOf(app)) {
        std::string options;
        for (const CLI::Option* o : c->get_options()) {
            for (const std::string& l : o->get_lnames()) {
                options += (options.empty() ? "--" : " --") + l;
            }
        }
        os << "        " << c->get_name() << ") words=\"" << options << "\" ;;\n";
    }
    os << "        help) words=\"" << commands << "\" ;;\n"
       << "    esac\n"
       << "    if [[ \"$cur\" == -* || \"${COMP_WORDS[1]}\" == help ]]; then\n"
       << "        COMPREPLY=($(compgen -W \"$words\" -- \"$cur\"))\n"
       << "    else\n"
       << "        COMPREPLY=($(compgen -f -- \"$cur\"))\n"
       << "    fi\n"
       << "}\n"
       << "complete -o filenames -F _dsm dsm\n";
    return os.str();
}

// Text for roff: backslashes escaped, a leading dot or quote made literal, hyphens as minus
// signs (so that options copy and paste as typed).
std::string roff(const std::string& text)
{
    std::string out;
    for (const char c : text) {
        out += c == '\\' ? std::string("\\e") : c == '-' ? std::string("\\-") : std::string(1, c);
    }
    if (!out.empty() && (out[0] == '.' || out[0] == '\'')) {
        out = "\\&" + out;
    }
    return out;
}

std::string manPage(const CLI::App& app)
{
    std::ostringstream os;
    os << ".TH DSM 1 \"\" \"" << roff(app.version()) << "\" \"User Commands\"\n"
       << ".SH NAME\ndsm \\- bake, inspect and look up deep shadow maps\n"
       << ".SH SYNOPSIS\n.B dsm\n.I COMMAND\n[\\fIOPTIONS\\fR]\n.br\n.B dsm help\n[\\fICOMMAND\\fR]\n"
       << ".SH DESCRIPTION\n"
       << "Deep shadow maps (Lokovic and Veach) of smoke, hair and semi-transparent surfaces: each "
          "pixel stores the fraction of the light that reaches each depth. "
       << roff("dsm bakes them from scene files (JSON: a light, a camera, map settings, meshes, "
               "curves, points and OpenVDB volumes), inspects, looks up, renders, merges, stitches "
               "and exports them.")
       << "\n.SH COMMANDS\n";
    for (const CLI::App* c : commandsOf(app)) {
        os << ".SS \"" << c->get_name() << "\"\n" << roff(c->get_description()) << "\n";
        for (const CLI::Option* o : c->get_options()) {
            // The value and the description as --help words them (apps/HelpFormatter.h).
            const std::string value = optionValueText(*o);
            if (o->get_lnames().empty() && o->get_snames().empty()) { // a positional argument
                os << ".TP\n.I " << roff(o->get_name()) << "\n" << roff(optionDescriptionText(*o)) << "\n";
                continue;
            }
            os << ".TP\n.B " << roff(optionNames(*o));
            if (!value.empty()) {
                os << " \\fI" << roff(value.substr(1)) << "\\fR";
            }
            os << "\n" << roff(optionDescriptionText(*o)) << "\n";
        }
    }
    os << ".SH EXIT STATUS\n0 on success, 1 for bad input (a file, a scene), 2 for bad arguments, "
          "128 + the signal when interrupted.\n"
       << ".SH SEE ALSO\nThe README and docs/ of the dsm sources: " << roff("SCENE.md, ACCURACY.md, FORMAT.md, FARM.md.")
       << "\n";
    return os.str();
}

} // namespace

Command addCompletionCommand(CLI::App& app)
{
    auto shell = std::make_shared<std::string>();
    CLI::App* cmd = app.add_subcommand("completion", "Print a shell completion script: dsm completion bash");
    cmd->add_option("shell", *shell, "the shell (bash)")->required()->check(CLI::IsMember({"bash"}));
    return {cmd, [&app, shell] { // shell: the option's storage lives as long as the command
                std::cout << bashCompletion(app);
                return 0;
            }};
}

Command addManCommand(CLI::App& app)
{
    CLI::App* cmd = app.add_subcommand("man", "Print the man page (roff)");
    cmd->group(""); // hidden: the build installs its output as dsm.1
    return {cmd, [&app] {
                std::cout << manPage(app);
                return 0;
            }};
}

} // namespace dsm::cli
