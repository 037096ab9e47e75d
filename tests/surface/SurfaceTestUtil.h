#pragma once
// Shared by the surface tests.

#include <catch2/catch.hpp>

#include <string>

namespace dsm::test {

/// Whether evaluating @a f throws @a E (or a subclass) with a message containing @a part; a
/// message without it fails the check and says why.
template <typename E, typename F>
bool throwsWith(F&& f, const std::string& part)
{
    try {
        f();
    } catch (const E& e) {
        if (std::string(e.what()).find(part) != std::string::npos) {
            return true;
        }
        FAIL_CHECK("message '" << e.what() << "' lacks '" << part << "'");
        return false;
    }
    return false;
}

} // namespace dsm::test
