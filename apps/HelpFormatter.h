#pragma once
/// @file HelpFormatter.h
/// @brief --help, `dsm help` and the man page in words instead of CLI11's notation: an
/// option's value as its description names it ("--resolution W H (1 to 65536)", not
/// "INT:INT in [1 - 65536] x 2"), positionals taking several values as "maps...", and
/// "(required)" and "(not with --pixel)" for CLI11's REQUIRED and Excludes.

#include <CLI/CLI.hpp>

#include <string>

namespace dsm::cli {

/// The value an option takes, with a leading space ("" for a flag): the metavariable its
/// description starts with ("W H: map resolution" gives " W H"), else its type (INT, FLOAT,
/// TEXT, or the choices), then its range, "(required)" and what it excludes.
std::string optionValueText(const CLI::Option& option);

/// The option's description without the metavariable optionValueText took from it.
std::string optionDescriptionText(const CLI::Option& option);

class HelpFormatter : public CLI::Formatter
{
public:
    std::string make_option_opts(const CLI::Option* option) const override;
    std::string make_option_desc(const CLI::Option* option) const override;
    std::string make_option_usage(const CLI::Option* option) const override;
};

} // namespace dsm::cli
