#include "apps/HelpFormatter.h"

#include <cctype>
#include <regex>
#include <vector>

namespace dsm::cli {
namespace {

// "W H: map resolution": the words before ": " when they are all metavariables (capitals,
// digits and [ ] : / - .), and "A-B[:STEP] or A"; empty if the description has none.
std::string metavariable(const std::string& description)
{
    const std::size_t colon = description.find(": ");
    if (colon == std::string::npos || colon == 0) {
        return "";
    }
    const std::string head = description.substr(0, colon);
    static const std::regex words("[A-Z][A-Z0-9_\\[\\]:/.-]*( (or )?[A-Z][A-Z0-9_\\[\\]:/.-]*)*");
    return std::regex_match(head, words) ? head : "";
}

// CLI11's type name with its check, "INT:INT in [1 - 64]" or "FLOAT:NUMBER in [0, 1]" or
// "TEXT:{dsm,raytrace}": the type ("INT") and the check in words ("1 to 64", "dsm or
// raytrace"), either possibly empty.
void typeAndCheck(const std::string& typeName, std::string& type, std::string& check)
{
    const std::size_t colon = typeName.find(':');
    type = typeName.substr(0, colon);
    check.clear();
    if (colon == std::string::npos) {
        return;
    }
    const std::string rest = typeName.substr(colon + 1);
    std::smatch m;
    static const std::regex range("[A-Z]* ?in \\[([^,\\]]+?)(?: - |, )([^\\]]+)\\]");
    static const std::regex choices("\\{(.*)\\}");
    if (std::regex_search(rest, m, range)) {
        check = m[1].str() + " to " + m[2].str();
    } else if (std::regex_match(rest, m, choices)) {
        type.clear(); // the choices say it
        const std::string list = m[1].str();
        const std::size_t last = list.rfind(',');
        check = last == std::string::npos ? list
                                          : std::regex_replace(list.substr(0, last), std::regex(","), ", ") + " or " +
                                                list.substr(last + 1);
    } else {
        check = rest;
    }
}

} // namespace

std::string optionValueText(const CLI::Option& option)
{
    std::string out;
    std::vector<std::string> notes; // one pair of parentheses: "(0 to 1, required)"
    if (!option.get_option_text().empty()) {
        out = " " + option.get_option_text();
    } else if (option.get_type_size() != 0) {
        std::string type, check;
        typeAndCheck(option.get_type_name(), type, check);
        const std::string named = metavariable(option.get_description());
        const int least = option.get_expected_min();
        const bool more = option.get_expected_max() > std::max(least, 1);
        if (!named.empty()) {
            out += " " + named;
        } else if (!type.empty()) {
            out += " " + type;
            for (int k = 1; k < least && !more; ++k) {
                out += " " + type; // exactly so many: each one named
            }
            out += more ? " ..." : "";
        }
        if (!check.empty()) {
            notes.push_back(check);
        }
        if (more && least > 1) {
            static const char* const WORDS[] = {"", "one", "two", "three", "four"};
            notes.push_back((least <= 4 ? std::string(WORDS[least]) : std::to_string(least)) + " or more");
        }
        if (option.get_required()) {
            notes.push_back("required");
        }
    }
    if (!option.get_excludes().empty()) {
        std::string names;
        for (const CLI::Option* other : option.get_excludes()) {
            names += (names.empty() ? "" : ", ") + other->get_name();
        }
        notes.push_back("not with " + names);
    }
    for (std::size_t k = 0; k < notes.size(); ++k) {
        out += (k == 0 ? " (" : ", ") + notes[k] + (k + 1 == notes.size() ? ")" : "");
    }
    return out;
}

std::string optionDescriptionText(const CLI::Option& option)
{
    const std::string& d = option.get_description();
    const std::string named = metavariable(d);
    return named.empty() ? d : d.substr(named.size() + 2);
}

std::string HelpFormatter::make_option_opts(const CLI::Option* option) const { return optionValueText(*option); }

std::string HelpFormatter::make_option_desc(const CLI::Option* option) const
{
    return optionDescriptionText(*option);
}

std::string HelpFormatter::make_option_usage(const CLI::Option* option) const
{
    // A positional: "scene", or "maps..." when it takes several.
    return option->get_name() + (option->get_expected_max() > 1 ? "..." : "");
}

} // namespace dsm::cli
