#pragma once
/// @file Console.h
/// @brief The command line's console: Ctrl-C and SIGTERM, the progress bar, and the one-line
/// messages on standard error. Nothing outside apps/ prints.

#include "bake/Bake.h"
#include "core/Error.h"

#include <atomic>
#include <string>

namespace dsm::cli {

/// A bad argument (exit 2, naming the command's --help), as opposed to bad input (exit 1).
#define DSM_USAGE(message) DSM_THROW(ArgumentError, message)

/// @brief Installs the handlers of SIGINT and SIGTERM. For a @a cooperative command (a bake,
/// a study, a merge...) the first signal sets interruptFlag(): the work stops before its next
/// bucket, throws InterruptedError and removes its temporary file, and main exits
/// 128 + the signal (130, 143). If it has not stopped within a second (a long load), or a
/// second signal comes, or the command is not cooperative, the process leaves at once with
/// the same status; a temporary file left then is recognised and removed by the next bake
/// to that path. SIGXFSZ is ignored, so that a file size limit is an I/O error naming the file.
void installSignalHandlers(bool cooperative);
/// Set by the first SIGINT or SIGTERM of a cooperative command.
const std::atomic<bool>* interruptFlag();
/// 128 + the signal that interrupted the work (SIGINT if none was seen).
int interruptedExitCode();

/// "dsm: warning: TEXT" on standard error (printed with --quiet too).
void warn(const std::string& text);
/// "dsm: note: TEXT" on standard error.
void note(const std::string& text);
/// "dsm: TEXT" on standard error.
void say(const std::string& text);

/// @brief A progress bar with an ETA on a terminal; when standard error is a pipe or a file
/// (a farm's log), a line at every 10% or 5 s, whichever comes first; nothing when quiet. The
/// share done and the ETA weigh each bucket by its expected cost (BakeProgress::fraction).
class ProgressBar
{
public:
    explicit ProgressBar(bool quiet);
    void operator()(const BakeProgress& p);

private:
    bool mQuiet, mTerminal;
    int mLastTenth = 0;
    double mLastLine = 0.0;
};

} // namespace dsm::cli
