#include "apps/Console.h"

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <unistd.h>

namespace dsm::cli {

namespace {

std::atomic<bool> gInterrupted{false};
volatile std::sig_atomic_t gSignal = 0;
volatile std::sig_atomic_t gCooperative = 0;

extern "C" void leaveNow(int)
{
    static const char message[] = "dsm: interrupted\n";
    [[maybe_unused]] const ssize_t written = ::write(2, message, sizeof message - 1);
    ::_exit(128 + (gSignal ? int(gSignal) : SIGINT));
}

extern "C" void onInterrupt(int signal)
{
    if (gSignal != 0 || !gCooperative) {
        gSignal = gSignal ? gSignal : signal;
        leaveNow(signal);
    }
    gSignal = signal;
    gInterrupted.store(true);
    ::alarm(1); // SIGALRM: leaveNow, if the work has not unwound by then
}

} // namespace

void installSignalHandlers(bool cooperative)
{
    gCooperative = cooperative;
    struct sigaction action {};
    action.sa_handler = onInterrupt;
    sigemptyset(&action.sa_mask);
    ::sigaction(SIGINT, &action, nullptr);
    ::sigaction(SIGTERM, &action, nullptr);
    action.sa_handler = leaveNow;
    ::sigaction(SIGALRM, &action, nullptr);
    ::signal(SIGXFSZ, SIG_IGN);
}

const std::atomic<bool>* interruptFlag() { return &gInterrupted; }

int interruptedExitCode() { return 128 + (gSignal ? int(gSignal) : SIGINT); }

void warn(const std::string& text) { std::fprintf(stderr, "dsm: warning: %s\n", text.c_str()); }

void note(const std::string& text) { std::fprintf(stderr, "dsm: note: %s\n", text.c_str()); }

void say(const std::string& text) { std::fprintf(stderr, "dsm: %s\n", text.c_str()); }

ProgressBar::ProgressBar(bool quiet) : mQuiet(quiet), mTerminal(::isatty(2) != 0) {}

void ProgressBar::operator()(const BakeProgress& p)
{
    if (mQuiet || p.bucketsTotal == 0) {
        return;
    }
    const double fraction = p.fraction;
    const double eta = fraction > 0 ? p.seconds * (1.0 - fraction) / fraction : 0.0;
    const bool last = p.bucketsDone == p.bucketsTotal;
    if (mTerminal) {
        const int width = 40, filled = static_cast<int>(fraction * width);
        std::fprintf(stderr, "\r[%s%s] %3d%%  ETA %5.1f s ", std::string(filled, '#').c_str(),
                     std::string(width - filled, '.').c_str(), static_cast<int>(100 * fraction), eta);
        if (last) {
            std::fprintf(stderr, "\n");
        }
        return;
    }
    const int tenth = static_cast<int>(10 * fraction);
    if (tenth > mLastTenth || p.seconds >= mLastLine + 5.0 || last) {
        mLastTenth = std::max(mLastTenth, tenth);
        mLastLine = p.seconds;
        std::fprintf(stderr, "baking: %d%% (%zu/%zu buckets, %.1f s, ETA %.1f s)\n",
                     last ? 100 : static_cast<int>(100 * fraction), p.bucketsDone, p.bucketsTotal, p.seconds, eta);
    }
}

} // namespace dsm::cli
