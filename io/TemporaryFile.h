#pragma once
/// @file TemporaryFile.h
/// @brief Names for the temporary files every output is written to before it is renamed into
/// place, and the clean-up of those a killed process left behind.
///
/// A temporary file is named `DEST.partial-HOST-PID-N`, beside DEST (so the rename stays on
/// one file system and is atomic): the host and process that write it, and a per-process
/// counter. A process killed with SIGKILL (or a machine that lost power) leaves one behind;
/// the next writer to DEST on the same host removes those whose process is gone. Files of
/// other hosts (a shared network folder) or of live processes are never touched. A process's
/// temporary of its own temporary (`DEST.partial-HOST-PID-N.partial-HOST-PID-M`, a point
/// light's face before the faces go into the map) is cleaned up with it.

#include <string>
#include <vector>

namespace dsm {

/// A new temporary name for @a destination, unique to this host, process and call.
std::string temporaryPathFor(const std::string& destination);

/// @brief Renames the complete file @a temporary over @a destination (atomic on one file
/// system); on failure removes @a temporary.
/// @throw IoError naming both paths and the reason
void renameIntoPlace(const std::string& temporary, const std::string& destination);

/// @brief Temporary files removed when this goes out of scope, whatever happens: the parts of
/// an output made in pieces (a point light's six faces before they go into the map).
class TemporaryFiles
{
public:
    TemporaryFiles() = default;
    ~TemporaryFiles();
    TemporaryFiles(const TemporaryFiles&) = delete;
    TemporaryFiles& operator=(const TemporaryFiles&) = delete;

    /// A new temporary path for @a destination (temporaryPathFor), removed with the others.
    std::string add(const std::string& destination);

private:
    std::vector<std::string> mPaths;
};

/// @brief Removes the temporary files of @a destination left by dead processes of this host.
/// @return the paths removed (for a note to the user)
std::vector<std::string> removeStaleTemporaries(const std::string& destination);

} // namespace dsm
