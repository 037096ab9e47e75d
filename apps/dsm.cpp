// dsm: the deep shadow map command line. The only place that reads argv, prints usage or exits.

#include "apps/Example.h"
#include "apps/Farm.h"
#include "render/MapExport.h"
#include "apps/MaxError.h"
#include "apps/Python.h"
#include "render/Renderer.h"
#include "scene/SceneFile.h"
#include "apps/Study.h"
#include "render/TracedLight.h"
#include "bake/Bake.h"
#include "core/Compressor.h"
#include "core/Error.h"
#include "core/ProductMerge.h"
#include "core/SurfaceTransmittance.h"
#include "core/VisibilityMerge.h"
#include "core/VolumeTransmittance.h"
#include "io/DeepShadowMap.h"
#include "io/DtexImageSet.h"
#include "io/MapMerge.h"
#include "io/MapStitch.h"
#include "io/MipMap.h"
#include "io/TemporaryFile.h"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <csignal>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <fcntl.h>
#include <sys/resource.h>
#include <unistd.h>
#include <vector>

namespace {

// Ctrl-C and SIGTERM. During a bake (or a study, or --max-error's pilots) the first signal
// asks the bake to stop before its next bucket: it throws InterruptedError, its temporary file
// is removed, and main prints "dsm: interrupted" and exits 128 + the signal (130, 143). If it
// has not stopped within a second (a long load), or a second signal comes, or no bake is
// running, the process leaves at once with the same status; a temporary file left then is
// recognised and removed by the next bake to that path.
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
    ::alarm(1); // SIGALRM: leaveNow, if the bake has not unwound by then
}

void installSignalHandlers()
{
    struct sigaction action {};
    action.sa_handler = onInterrupt;
    sigemptyset(&action.sa_mask);
    ::sigaction(SIGINT, &action, nullptr);
    ::sigaction(SIGTERM, &action, nullptr);
    action.sa_handler = leaveNow;
    ::sigaction(SIGALRM, &action, nullptr);
    // A file size limit (ulimit -f) makes write() fail with EFBIG, reported as an I/O error
    // naming the file, instead of killing the process with SIGXFSZ.
    ::signal(SIGXFSZ, SIG_IGN);
}

/// A bad argument (exit 2, as the README says), as opposed to bad input (exit 1).
struct UsageError : std::runtime_error
{
    using std::runtime_error::runtime_error;
};

#define DSM_USAGE(message)                                                                                             \
    do {                                                                                                               \
        std::ostringstream usageMessage_;                                                                              \
        usageMessage_ << message;                                                                                      \
        throw UsageError(usageMessage_.str());                                                                         \
    } while (false)


using namespace dsm;
using nlohmann::json;

// One pixel, N x N sample rays: a semi-transparent card covering the left half of the pixel
// at z = 2, a smoke slab between z = 3 and z = 5 whose density rises across the pixel, and an
// opaque wall at z = 8 covering the top row of samples. Prints the pixel's visibility before
// and after compression.
int runDemo(int samples, float epsilon, float step)
{
    std::vector<TransmittanceFunction> rays;
    std::vector<float> weights;
    for (int sy = 0; sy < samples; ++sy) {
        for (int sx = 0; sx < samples; ++sx) {
            const float u = (static_cast<float>(sx) + 0.5f) / static_cast<float>(samples);
            const float v = (static_cast<float>(sy) + 0.5f) / static_cast<float>(samples);
            std::vector<SurfaceHit> hits;
            if (u < 0.5f) {
                hits.push_back({2.0f, {0.6f, 0.6f, 0.6f}});
            }
            if (sy == 0) {
                hits.push_back({8.0f, {1.0f, 1.0f, 1.0f}});
            }
            const TransmittanceFunction surface = surfaceTransmittance(hits, 1);
            VolumeTransmittanceBuilder volume(1);
            volume.beginSegment();
            const float sigma = 0.2f + 0.6f * v;
            const int steps = static_cast<int>(std::ceil(2.0f / step));
            for (int i = 0; i <= steps; ++i) {
                volume.addSample(std::min(3.0 + i * static_cast<double>(step), 5.0), &sigma);
            }
            rays.push_back(multiply(surface, volume.finish()));
            weights.push_back(1.0f);
        }
    }
    const VisibilityFunction visibility = mergeVisibility(rays, weights);
    const VisibilityFunction compressed = compress(visibility, epsilon);
    std::cout << "Visibility of one pixel from " << samples * samples << " sample rays (a card of opacity 0.6 over half\n"
              << "the pixel at z = 2, smoke between z = 3 and 5, an opaque wall over one sample row at z = 8).\n\n"
              << "Before compression: " << visibility << "\n\n"
              << "After compression with epsilon " << epsilon << ": " << compressed << "\n\n"
              << "Nodes: " << visibility.size() << " -> " << compressed.size()
              << ", largest error " << maxAbsDifference(visibility, compressed) << " (bound " << epsilon << ")\n";
    return 0;
}

// A progress bar with an ETA on a terminal; when standard error is a pipe or a file (a farm's
// log), a line at every 10% or 5 s, whichever comes first; nothing when quiet. The share
// done and the ETA weigh each bucket by its expected cost (BakeProgress::fraction).
class Progress
{
public:
    explicit Progress(bool quiet) : mQuiet(quiet), mTerminal(::isatty(2) != 0) {}

    void operator()(const BakeProgress& p)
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

private:
    bool mQuiet, mTerminal;
    int mLastTenth = 0;
    double mLastLine = 0.0;
};

std::string formatBytes(std::uint64_t bytes)
{
    std::ostringstream os;
    os.precision(3);
    if (bytes >= (1ull << 40)) {
        os << double(bytes) / double(1ull << 40) << " TiB";
    } else if (bytes >= (1ull << 30)) {
        os << double(bytes) / double(1ull << 30) << " GiB";
    } else if (bytes >= (1ull << 20)) {
        os << double(bytes) / double(1ull << 20) << " MiB";
    } else if (bytes >= 1024) {
        os << double(bytes) / 1024.0 << " KiB";
    } else {
        os << bytes << " bytes";
    }
    return os.str();
}

struct BakeOptions
{
    std::string scene, output;
    std::vector<int> resolution;
    std::vector<int> region; ///< X0 Y0 X1 Y1: bake only these pixels (a part for dsm stitch)
    std::string frames;      ///< A-B[:STEP]: bake these frames, $F and $F4 in paths replaced
    std::string part;        ///< K/N: bake part K of the N that mapPart cuts (dsm farm's tasks)
    int samples = 0, minSamples = -1, threads = -1;
    double epsilon = -1, maxError = 0;
    std::optional<std::string> step; ///< "auto" or a number of world units; unset: the scene's
    long long seed = -1;
    bool quiet = false, json = false, estimateOnly = false;
};

// An output path checked before any work: its extension is one of @a extensions (lower or
// upper case) and its folder exists, so a long bake or render never fails at the end.
void checkOutput(const std::string& path, std::initializer_list<const char*> extensions, const char* what)
{
    const std::filesystem::path p(path);
    std::string ext = p.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    bool known = false;
    std::string list;
    for (const char* e : extensions) {
        known = known || ext == e;
        list += (list.empty() ? "" : " or ") + std::string(e);
    }
    if (!known) {
        DSM_USAGE("-o " << path << ": " << what << " are written as " << list << " files");
    }
    const std::filesystem::path folder = p.has_parent_path() ? p.parent_path() : std::filesystem::path(".");
    std::error_code ec;
    if (!std::filesystem::is_directory(folder, ec)) {
        DSM_THROW(IoError, "cannot write '" << path << "': the folder '" << folder.string() << "' does not exist");
    }
    if (std::filesystem::is_directory(p, ec)) {
        DSM_THROW(IoError, "cannot write '" << path << "': it is a folder");
    }
    // Create (and remove) a file beside it, as the output's temporary will be: a read-only
    // folder or file system fails here, not after the work.
    const std::string probe = temporaryPathFor(path);
    const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (fd < 0) {
        const int error = errno;
        DSM_THROW(IoError, "cannot write '" << path << "': cannot create a file in '" << folder.string()
                                            << "': " << std::strerror(error));
    }
    ::close(fd);
    ::unlink(probe.c_str());
}

// --step: "auto" or a finite number of world units > 0; false for auto.
bool parseStepOption(const std::string& text, double& step)
{
    if (text == "auto") {
        return false;
    }
    char* end = nullptr;
    step = std::strtod(text.c_str(), &end);
    if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(step) || !(step > 0.0)) {
        DSM_USAGE("--step is '" << text << "'; expected auto or a number of world units > 0");
    }
    return true;
}

void printVolumeStepChoices(const std::vector<VolumeStepChoice>& choices, double budget)
{
    for (const VolumeStepChoice& c : choices) {
        if (c.rays == 0) {
            std::fprintf(stderr, "dsm: volume step auto: %s %.4g (%s)\n", c.label.c_str(), c.step,
                         c.voxelSize > 0 ? "no test ray met its density" : "constant extinction, exact at any step");
            continue;
        }
        std::fprintf(stderr, "dsm: volume step auto: %s %.4g (%.3g voxels), error p99 %.3g on %d rays (budget %g)%s\n",
                     c.label.c_str(), c.step, c.step / c.voxelSize, c.error, c.rays, budget,
                     c.withinBudget ? "" : ": NOT within budget even at 1/16 voxel");
    }
}

// A volume step of more than two voxels skips the grid's detail (docs/ACCURACY.md: the
// Houdini smoke's error is 0.12 at two voxels, whatever the epsilon).
void warnCoarseVolumeSteps(const Scene& scene, const BakeSettings& s)
{
    if (!scene.volumes) {
        return;
    }
    for (std::size_t i = 0; i < scene.volumes->size(); ++i) {
        const double voxel = scene.volumes->voxelSize(i);
        const double step = i < s.volumeSteps.size() ? s.volumeSteps[i] : s.volumeStep;
        if (voxel > 0.0 && step > 2.0 * voxel) {
            std::fprintf(stderr,
                         "dsm: warning: the volume step %g is %.3g voxels of %s (voxel %g): the map misses the "
                         "grid's detail; use --step auto or a step <= %g (docs/ACCURACY.md)\n",
                         step, step / voxel, scene.volumes->label(i).c_str(), voxel, 0.5 * voxel);
        }
    }
}

// The output's folder and its free space (spaceError set when it cannot be read).
std::filesystem::space_info outputSpace(const std::string& output, std::filesystem::path& folder,
                                        std::error_code& spaceError)
{
    folder = std::filesystem::path(output).has_parent_path() ? std::filesystem::path(output).parent_path()
                                                             : std::filesystem::path(".");
    return std::filesystem::space(folder, spaceError);
}

// Before any work: the map's smallest possible file (12 bytes a pixel and 64 a tile,
// docs/FORMAT.md) against the output's disk, so that a hostile resolution is refused at once.
void checkSmallestFileFits(const BakeSettings& s, const std::string& output)
{
    std::filesystem::path folder;
    std::error_code spaceError;
    const std::filesystem::space_info space = outputSpace(output, folder, spaceError);
    const double pixels = double(s.width) * double(s.height);
    const double tiles = std::ceil(double(s.width) / s.tileSize) * std::ceil(double(s.height) / s.tileSize);
    const double smallest = pixels * 12.0 + tiles * 64.0;
    if (!spaceError && smallest > double(space.available)) {
        DSM_THROW(IoError, "cannot bake " << output << ": a " << s.width << " x " << s.height << " map takes at least "
                                          << formatBytes(std::uint64_t(smallest)) << " and " << folder.string()
                                          << " has " << formatBytes(space.available) << " free");
    }
}

// What the bake will take, from probe rays: said (unless quiet), and refused when even half
// the estimated file cannot fit on the output's disk, or its working memory in 80% of this
// machine's.
BakeEstimate estimateAndCheck(const Scene& scene, const BakeSettings& s, const BakeOptions& o)
{
    std::filesystem::path folder;
    std::error_code spaceError;
    const std::filesystem::space_info space = outputSpace(o.output, folder, spaceError);
    const BakeEstimate estimate = estimateBake(scene.bakeScene(), s);
    const double memory = double(::sysconf(_SC_PHYS_PAGES)) * double(::sysconf(_SC_PAGE_SIZE));
    if (memory > 0 && double(estimate.memoryBytes) > 0.8 * memory) {
        DSM_THROW(ValueError, "cannot bake " << o.output << ": its working memory is estimated at "
                                             << formatBytes(estimate.memoryBytes) << ", more than 80% of this machine's "
                                             << formatBytes(std::uint64_t(memory)) << "; lower the samples, the filter "
                                             << "width or the threads");
    }
    if (!spaceError && double(estimate.fileBytes) / 2.0 > double(space.available)) {
        DSM_THROW(IoError, "cannot bake " << o.output << ": the map is estimated at " << formatBytes(estimate.fileBytes)
                                          << " and " << folder.string() << " has " << formatBytes(space.available)
                                          << " free");
    }
    if (!spaceError && double(estimate.fileBytes) > double(space.available)) {
        std::fprintf(stderr, "dsm: warning: the map is estimated at %s and %s has %s free\n",
                     formatBytes(estimate.fileBytes).c_str(), folder.string().c_str(),
                     formatBytes(space.available).c_str());
    }
    if (!o.quiet && !o.json) {
        std::fprintf(stderr, "dsm: estimate: %.3g M rays, %.3g M sample nodes, %.3g M stored nodes, file about %s, "
                             "bake memory about %s\n",
                     double(estimate.rays) / 1e6, estimate.sampleNodes / 1e6, estimate.storedNodes / 1e6,
                     formatBytes(estimate.fileBytes).c_str(), formatBytes(estimate.memoryBytes).c_str());
    }
    return estimate;
}

int bakeScene(const BakeOptions& o, Scene& scene);

int runBake(const BakeOptions& o)
{
    if (o.frames.empty()) {
        if (namesFrame(o.output)) {
            DSM_USAGE("-o " << o.output << " names a frame ($F); give the frames with --frames A-B");
        }
        checkOutput(o.output, {".dtex"}, "maps");
        Scene scene = loadScene(o.scene);
        return bakeScene(o, scene);
    }
    FrameRange range;
    try {
        range = parseFrameRange(o.frames);
    } catch (const ValueError& e) {
        DSM_USAGE(e.what());
    }
    const std::vector<int> frames = range.frames();
    if (frames.size() > 1 && !namesFrame(o.output)) {
        DSM_USAGE("-o " << o.output << " is one file for " << frames.size()
                        << " frames; name each frame's map with $F or $F4 (map.$F4.dtex)");
    }
    for (const int f : frames) { // every frame's output checked before the first is baked
        checkOutput(substituteFrame(o.output, f), {".dtex"}, "maps");
    }
    SceneSequence sequence(o.scene);
    for (std::size_t k = 0; k < frames.size(); ++k) {
        BakeOptions frame = o;
        frame.output = substituteFrame(o.output, frames[k]);
        if (!o.quiet && !o.json) {
            std::printf("frame %d (%zu of %zu): %s\n", frames[k], k + 1, frames.size(), frame.output.c_str());
            std::fflush(stdout);
        }
        Scene& scene = sequence.load(frames[k]);
        if (!o.quiet && !o.json && (scene.reusedSurfaces || scene.reusedVolumes)) {
            std::printf("kept from the frame before: %s\n", scene.reusedSurfaces && scene.reusedVolumes ? "surfaces and volumes"
                                                        : scene.reusedSurfaces                        ? "surfaces"
                                                                                                      : "volumes");
        }
        const int code = bakeScene(frame, scene);
        if (code != 0) {
            return code;
        }
    }
    return 0;
}

// User plus system CPU seconds of this process so far, all threads.
double processCpuSeconds()
{
    rusage usage{};
    ::getrusage(RUSAGE_SELF, &usage);
    auto seconds = [](const timeval& t) { return double(t.tv_sec) + 1e-6 * double(t.tv_usec); };
    return seconds(usage.ru_utime) + seconds(usage.ru_stime);
}

// Bakes @a scene as the options say (one frame of a sequence, or the scene).
int bakeScene(const BakeOptions& o, Scene& scene)
{
    for (const std::string& note : scene.notes) {
        std::fprintf(stderr, "dsm: note: %s\n", note.c_str());
    }
    BakeSettings& s = scene.settings;
    s.cancel = &gInterrupted;
    if (!o.resolution.empty()) {
        s.width = o.resolution[0];
        s.height = o.resolution[1];
    }
    if (o.samples > 0) {
        s.samples = o.samples;
        s.minSamples = 0; // uniform unless --min-samples says otherwise
    }
    if (o.minSamples >= 0) {
        if (o.minSamples > 0 && o.minSamples >= s.samples) {
            DSM_USAGE("--min-samples is " << o.minSamples << " but samples is " << s.samples
                                                      << "; adaptive sampling refines from fewer samples to more");
        }
        s.minSamples = o.minSamples;
    }
    if (o.epsilon >= 0) {
        s.epsilon = static_cast<float>(o.epsilon);
    }
    const bool stepGiven = o.step.has_value();
    if (stepGiven) {
        double step = 0;
        if (parseStepOption(*o.step, step)) {
            s.volumeStep = step;
            s.autoVolumeStep = false;
        } else {
            s.autoVolumeStep = true;
        }
        s.volumeSteps.clear();
    }
    if (o.threads >= 0) {
        s.threads = o.threads;
    }
    if (o.seed >= 0) {
        s.seed = static_cast<std::uint32_t>(o.seed);
    }
    checkSmallestFileFits(s, o.output);
    s.metadata.emplace_back("scene",
                            o.scene == "-" ? "standard input" : std::filesystem::path(o.scene).filename().string());
    const double maxError = o.maxError > 0 ? o.maxError : scene.maxError;
    std::vector<int> region = o.region;
    if (!o.part.empty()) {
        int k = 0, n = 0;
        char rest = 0;
        if (!o.region.empty()) {
            DSM_USAGE("give --part or --region, not both");
        }
        if (std::sscanf(o.part.c_str(), "%d/%d%c", &k, &n, &rest) != 2 || n < 1 || n > 65536 || k < 1 || k > n) {
            DSM_USAGE("--part " << o.part << ": expected K/N, part K of N (1 <= K <= N <= 65536)");
        }
        try {
            const PixelRect r = mapPart(s.width, s.height, s.tileSize, k - 1, n);
            region = {r.x0, r.y0, r.x1, r.y1};
        } catch (const ValueError& e) {
            DSM_USAGE("--part " << o.part << ": " << e.what());
        }
    }
    if (!region.empty()) {
        const PixelRect r{region[0], region[1], region[2], region[3]};
        if (r.empty() || r.x0 < 0 || r.y0 < 0 || r.x1 > s.width || r.y1 > s.height) {
            DSM_USAGE("--region " << r.x0 << " " << r.y0 << " " << r.x1 << " " << r.y1
                                  << " is not a non-empty rectangle X0 Y0 X1 Y1 (X0 < X1, Y0 < Y1) inside the "
                                  << s.width << " x " << s.height << " map");
        }
        if (scene.light.type == LightType::Point) {
            DSM_USAGE("--region is a rectangle of one image; a point light's map has six cube faces: bake it whole");
        }
        if (maxError > 0) {
            DSM_USAGE("--region with a max_error: each part would choose its own knobs. Bake the whole map with "
                      "--max-error once, or set samples, volume step and epsilon, then bake the parts with them");
        }
        s.region = r;
        if (scene.mipmap) {
            s.metadata.emplace_back("region_mipmap", "yes"); // dsm stitch builds the levels
        }
    }
    if (s.autoVolumeStep && scene.volumes) {
        if (maxError > 0 && !(s.autoVolumeStepError > 0)) {
            s.autoVolumeStepError = maxError / 3; // the step's share, as --max-error splits it
        }
        const auto start = std::chrono::steady_clock::now();
        const std::vector<VolumeStepChoice> steps = resolveAutoVolumeSteps(scene.bakeScene(), s);
        if (!o.quiet) {
            printVolumeStepChoices(steps, autoVolumeStepBudget(s));
            std::fprintf(stderr, "dsm: volume steps chosen in %.2f s\n",
                         std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
        }
    }
    std::optional<MaxErrorChoice> choice;
    if (maxError > 0) {
        // Knobs set on the command line keep their values; so do the scene file's when the
        // scene file itself asks for max_error (a --max-error overrides the file's knobs).
        ExplicitKnobs fixed = o.maxError > 0 ? ExplicitKnobs{} : scene.explicitKnobs;
        fixed.samples = fixed.samples || o.samples > 0;
        fixed.volumeStep = fixed.volumeStep || stepGiven;
        fixed.epsilon = fixed.epsilon || o.epsilon >= 0;
        const MaxErrorLog log = [&](const std::string& line) {
            if (!o.quiet) {
                std::fprintf(stderr, "dsm: %s\n", line.c_str());
            }
        };
        choice = chooseForMaxError(scene, maxError, fixed, s.threads, log);
        s.samples = choice->settings.samples;
        s.volumeStep = choice->settings.volumeStep;
        s.volumeSteps = choice->settings.volumeSteps;
        s.epsilon = choice->settings.epsilon;
        useFloat32IfEpsilonIsBelowHalfRounding(s);
        s.metadata.emplace_back("max_error", choice->describe());
        if (!o.quiet) {
            std::fprintf(stderr, "dsm: %s\n", choice->describe().c_str());
        }
    }
    // Warnings are printed with --quiet too (it silences progress and the summary only).
    if (scene.light.type == LightType::Spot && !scene.lightFit.extent && scene.light.fov < 2.0) {
        std::fprintf(stderr, "dsm: warning: the spot light's fov is %g degrees: fov is in degrees, not radians\n",
                     scene.light.fov);
    }
    const LightDesc light = scene.lightFor(s.width, s.height);
    if (scene.lightFit.any()) {
        s.metadata.emplace_back("light_fit", describeFit(light, scene.lightFit));
    }
    for (const std::string& line : scene.objectsOutsideLight(s.width, s.height)) {
        std::fprintf(stderr, "dsm: warning: %s\n", line.c_str());
    }
    warnCoarseVolumeSteps(scene, s);
    const BakeEstimate estimate = estimateAndCheck(scene, s, o);
    if (o.estimateOnly) {
        json j = {{"rays", estimate.rays},
                  {"pixels", estimate.pixels},
                  {"sample_nodes", estimate.sampleNodes},
                  {"stored_nodes", estimate.storedNodes},
                  {"file_bytes", estimate.fileBytes},
                  {"memory_bytes", estimate.memoryBytes}};
        if (o.json) {
            std::cout << j.dump() << "\n";
        }
        return 0;
    }
    Progress progress(o.quiet || o.json);
    const double cpuBeforeBake = processCpuSeconds();
    BakeSummary summary = bake(scene.bakeScene(), s, o.output, std::ref(progress));
    const double cpuOfBake = processCpuSeconds() - cpuBeforeBake;
    std::optional<MipMapSummary> levels;
    if (scene.mipmap && s.region.empty()) {
        // The levels go into a new file that replaces the map whole: a kill in between leaves
        // the map without its levels, never a partial file.
        const std::string temporary = temporaryPathFor(o.output);
        MipMapOptions mipOptions;
        mipOptions.threads = s.threads;
        mipOptions.compression = s.compression;
        mipOptions.compressionLevel = s.compressionLevel;
        mipOptions.cancel = &gInterrupted;
        try {
            levels = writeMipMap(o.output, temporary, mipOptions);
        } catch (...) {
            std::remove(temporary.c_str());
            throw;
        }
        renameIntoPlace(temporary, o.output);
        summary.fileBytes = levels->fileBytes;
    }
    if (summary.surface.hits == 0 && summary.volume.samples == 0 && (scene.surfaces || scene.volumes)) {
        std::fprintf(stderr, "dsm: warning: no light ray met a surface or a volume: the map is empty; check the "
                             "light's from, to and %s\n",
                     scene.light.type == LightType::Spot ? "fov" : "size");
    }
    for (const std::string& stale : summary.removedStaleFiles) {
        std::fprintf(stderr, "dsm: note: removed %s, left by a bake that was killed\n", stale.c_str());
    }
    if (summary.surface.cappedRays > 0) {
        std::fprintf(stderr, "dsm: warning: %llu rays reached the cap of %zu hits; raise map.max_hits\n",
                     static_cast<unsigned long long>(summary.surface.cappedRays), s.trace.maxHitsPerRay);
    }
    if (o.json) {
        // The summary for scripts: one JSON object on standard output, instead of the lines.
        json j = {{"output", o.output},
                  {"resolution", {summary.width, summary.height}},
                  {"channels", summary.channels},
                  {"samples", s.samples},
                  {"min_samples", s.minSamples > 0 && s.minSamples < s.samples ? json(s.minSamples) : json(nullptr)},
                  {"refined_pixels", summary.refinedPixels},
                  {"epsilon", s.epsilon},
                  {"rays", summary.rays},
                  {"surface_hits", summary.surface.hits},
                  {"volume_samples", summary.volume.samples},
                  {"nodes_before_compression", summary.nodesBeforeCompression},
                  {"nodes_after_compression", summary.nodesAfterCompression},
                  {"max_compression_error", summary.maxCompressionError},
                  {"file_bytes", summary.fileBytes},
                  {"seconds", summary.seconds},
                  // CPU seconds of every thread: the bake itself, and everything before it
                  // (loading, BVH builds, estimate): what a farm job repeats for each part.
                  {"cpu_seconds", {{"bake", cpuOfBake}, {"before_bake", cpuBeforeBake}}}};
        if (scene.frame) {
            j["frame"] = *scene.frame;
            j["reused"] = {{"surfaces", scene.reusedSurfaces}, {"volumes", scene.reusedVolumes}};
        }
        if (scene.lightFit.any()) {
            j["light_fit"] = describeFit(light, scene.lightFit);
        }
        if (levels) {
            j["mipmap_levels"] = levels->sizes.size();
        }
        if (light.type == LightType::Point) {
            j["cube_faces"] = CUBE_FACES; // the resolution is each face's
        }
        if (scene.volumes) {
            j["volume_step"] = s.volumeStep;
            j["volume_steps"] = s.volumeSteps.empty() ? json(nullptr) : json(s.volumeSteps);
        }
        if (choice) {
            j["max_error"] = {{"requested", maxError},
                              {"achieved_p99", choice->achievedP99},
                              {"achieved_max", choice->achievedMax},
                              {"met", choice->met}};
        }
        std::cout << j.dump() << "\n";
    } else if (!o.quiet) {
        std::printf("baked %s: %s%d x %d, %d channel%s\n", o.output.c_str(),
                    light.type == LightType::Point ? "a point light's 6 cube faces of " : "", summary.width,
                    summary.height, summary.channels, summary.channels > 1 ? "s" : "");
        if (!s.region.empty()) {
            std::printf("region [%d, %d) x [%d, %d) only (%llu pixels), a part for dsm stitch\n", s.region.x0,
                        s.region.x1, s.region.y0, s.region.y1, static_cast<unsigned long long>(summary.pixels));
        }
        if (scene.lightFit.any()) {
            std::printf("light fitted to the objects: %s\n", describeFit(light, scene.lightFit).c_str());
        }
        if (scene.volumes) {
            for (const std::string& line : scene.volumes->describe()) {
                std::printf("volume %s\n", line.c_str());
            }
        }
        std::printf("rays %llu, surface hits %llu, volume samples %llu\n",
                    static_cast<unsigned long long>(summary.rays), static_cast<unsigned long long>(summary.surface.hits),
                    static_cast<unsigned long long>(summary.volume.samples));
        if (s.minSamples > 0 && s.minSamples < s.samples) {
            std::printf("adaptive samples %dx%d to %dx%d: %llu of %llu pixels refined (%.1f%%)\n", s.minSamples,
                        s.minSamples, s.samples, s.samples, static_cast<unsigned long long>(summary.refinedPixels),
                        static_cast<unsigned long long>(summary.pixels),
                        summary.pixels ? 100.0 * double(summary.refinedPixels) / double(summary.pixels) : 0.0);
        }
        std::printf("nodes %llu before compression, %llu after (%.1f%%), largest compression error %.3g (epsilon %g)\n",
                    static_cast<unsigned long long>(summary.nodesBeforeCompression),
                    static_cast<unsigned long long>(summary.nodesAfterCompression),
                    summary.nodesBeforeCompression
                        ? 100.0 * double(summary.nodesAfterCompression) / double(summary.nodesBeforeCompression)
                        : 100.0,
                    summary.maxCompressionError, double(s.epsilon));
        if (levels) {
            std::printf("mip-mapped: %zu levels down to 1 x 1, largest level error %.3g, %.2f s\n",
                        levels->sizes.size(), levels->maxError, levels->seconds);
        }
        std::printf("file %s, time %.2f s\n", formatBytes(summary.fileBytes).c_str(), summary.seconds);
        if (choice) {
            std::printf("max error %g: map error p99 %.4g (max %.4g) on the pilot tiles, %s\n", maxError,
                        choice->achievedP99, choice->achievedMax, choice->met ? "met" : "NOT met");
        }
    }
    if (choice && !choice->met) {
        std::fprintf(stderr, "dsm: warning: the map error %.4g is above the requested %g even at %dx%d samples\n",
                     choice->achievedP99, maxError, s.samples, s.samples);
    }
    return 0;
}

// The shortest decimal that reads back as the same float: 0.01, not 0.009999999776482582.
double cleanFloat(float value)
{
    char text[32];
    for (int digits = 6; digits <= 9; ++digits) {
        std::snprintf(text, sizeof text, "%.*g", digits, double(value));
        if (std::strtof(text, nullptr) == value) {
            break;
        }
    }
    return std::strtod(text, nullptr);
}

json headerJson(const DeepShadowMap& map)
{
    const DtexHeader& h = map.header();
    json j;
    j["file"] = map.path();
    j["version"] = std::to_string(h.versionMajor) + "." + std::to_string(h.versionMinor);
    j["resolution"] = {h.width, h.height};
    j["tile_size"] = {h.tileWidth, h.tileHeight};
    j["tiles"] = h.tileCount;
    j["channels"] = h.channels;
    j["encoding"] = h.valueEncoding == ValueEncoding::Float16 ? "float16" : "float32";
    j["interpretation"] = toString(h.interpretation);
    j["epsilon"] = cleanFloat(h.epsilon);
    j["file_size"] = h.fileSize;
    j["data_size"] = h.dataSize;
    json m = json::array();
    for (int r = 0; r < 4; ++r) {
        m.push_back({h.worldToLight.m[r][0], h.worldToLight.m[r][1], h.worldToLight.m[r][2], h.worldToLight.m[r][3]});
    }
    j["world_to_light"] = m;
    m = json::array();
    for (int r = 0; r < 4; ++r) {
        m.push_back(
            {h.lightToRaster.m[r][0], h.lightToRaster.m[r][1], h.lightToRaster.m[r][2], h.lightToRaster.m[r][3]});
    }
    j["light_to_raster"] = m;
    json meta = json::object();
    for (const auto& [k, v] : h.metadata) {
        meta[k] = v;
    }
    j["metadata"] = meta;
    return j;
}

// --image of the commands that read a map: which image of an image set.
std::string gImage;

DeepShadowMapOptions mapOptions()
{
    DeepShadowMapOptions options;
    options.image = gImage;
    return options;
}

int runStitch(const std::vector<std::string>& parts, const std::string& output, int threads, bool quiet, bool asJson,
              bool removeParts)
{
    checkOutput(output, {".dtex"}, "maps");
    MapStitchOptions options;
    options.threads = threads;
    options.cancel = &gInterrupted;
    const MapStitchSummary s = stitchMaps(parts, output, options);
    if (removeParts) { // only once the whole map is in place, and never the map itself
        std::error_code ec;
        const std::filesystem::path map = std::filesystem::weakly_canonical(output, ec);
        for (const std::string& part : parts) {
            std::error_code partError;
            if (std::filesystem::weakly_canonical(part, partError) == map) {
                continue;
            }
            if (std::remove(part.c_str()) != 0) {
                std::fprintf(stderr, "dsm: warning: cannot remove %s: %s\n", part.c_str(), std::strerror(errno));
            }
        }
    }
    if (asJson) {
        std::cout << json{{"output", output},
                          {"parts", parts},
                          {"resolution", {s.width, s.height}},
                          {"channels", s.channels},
                          {"tiles_copied", s.tilesCopied},
                          {"tiles_encoded", s.tilesEncoded},
                          {"nodes", s.nodes},
                          {"mipmapped", s.mipmapped},
                          {"file_bytes", s.fileBytes},
                          {"seconds", s.seconds}}
                         .dump()
                  << "\n";
    } else if (!quiet) {
        std::printf("stitched %zu parts into %s: %d x %d, %d %s%s\n", s.parts, output.c_str(), s.width, s.height,
                    s.channels, s.channels == 1 ? "channel" : "channels", s.mipmapped ? ", with mip levels" : "");
        std::printf("tiles %llu copied whole, %llu shared by parts and encoded again; nodes %llu; file %llu bytes, "
                    "%.2f s\n",
                    static_cast<unsigned long long>(s.tilesCopied), static_cast<unsigned long long>(s.tilesEncoded),
                    static_cast<unsigned long long>(s.nodes), static_cast<unsigned long long>(s.fileBytes), s.seconds);
    }
    return 0;
}

struct MergeArgs
{
    std::vector<std::string> inputs;
    std::string output;
    float epsilon = -1.0f;
    int threads = 0;
    std::string compression = "zstd";
    bool quiet = false;
    bool asJson = false;
};

int runMerge(const MergeArgs& a)
{
    checkOutput(a.output, {".dtex"}, "maps");
    MapMergeOptions options;
    options.epsilon = a.epsilon;
    options.threads = a.threads;
    options.compression = a.compression == "none"   ? TileCompression::None
                          : a.compression == "zlib" ? TileCompression::Zlib
                                                    : TileCompression::Zstd;
    options.cancel = &gInterrupted;
    const MapMergeSummary s = mergeMaps(a.inputs, a.output, options);
    for (const std::string& w : s.warnings) {
        std::fprintf(stderr, "dsm: warning: %s\n", w.c_str());
    }
    if (a.asJson) {
        std::cout << json{{"output", a.output},
                          {"inputs", a.inputs},
                          {"resolution", {s.width, s.height}},
                          {"channels", s.channels},
                          {"interpretation", toString(s.interpretation)},
                          {"epsilon", s.epsilon},
                          {"error_bound", s.errorBound},
                          {"max_error", s.maxError},
                          {"input_nodes", s.inputNodes},
                          {"product_nodes", s.productNodes},
                          {"nodes", s.nodes},
                          {"file_bytes", s.fileBytes},
                          {"seconds", s.seconds},
                          {"warnings", s.warnings}}
                         .dump()
                  << "\n";
    } else if (!a.quiet) {
        std::printf("merged %zu maps into %s: %d x %d, %d %s, %s\n", a.inputs.size(), a.output.c_str(), s.width,
                    s.height, s.channels, s.channels == 1 ? "channel" : "channels", toString(s.interpretation));
        std::printf("nodes %llu in the inputs, %llu in their products, %llu after compression within %g "
                    "(largest error %.3g)\n",
                    static_cast<unsigned long long>(s.inputNodes), static_cast<unsigned long long>(s.productNodes),
                    static_cast<unsigned long long>(s.nodes), s.epsilon, s.maxError);
        std::printf("within %g of the product of the inputs' exact visibilities (its epsilon plus theirs)\n",
                    s.errorBound);
        std::printf("file %llu bytes, %.2f s\n", static_cast<unsigned long long>(s.fileBytes), s.seconds);
    }
    return 0;
}

int runInfo(const std::string& path, bool asJson)
{
    const std::vector<DtexImageEntry> images = readDtexImages(path);
    const bool imageSet = !(images.size() == 1 && images[0].offset == 0 && images[0].name.empty());
    const DeepShadowMap map(path, mapOptions());
    map.validateAllTiles(); // info promises the whole file is sound
    const DtexHeader& h = map.header();
    std::uint64_t emptyTiles = 0, nodes = 0, emptyPixels = 0, litPixels = 0, maxNodes = 0;
    std::uint64_t decodedBytes = 0, storedBytes = 0;
    std::map<std::string, std::uint32_t> compressions; // tiles per codec, for stored tiles
    double minDepth = INFINITY, maxDepth = -INFINITY;
    // Walk the pixels of stored tiles only: an empty tile's pixels are all empty, and a legal
    // map can have 2^40 of them.
    for (std::uint32_t t = 0; t < h.tileCount; ++t) {
        const TileTableEntry& e = map.source().entry(static_cast<int>(t));
        const int x0 = static_cast<int>(e.tileX * h.tileWidth), y0 = static_cast<int>(e.tileY * h.tileHeight);
        const int x1 = std::min(map.width(), x0 + static_cast<int>(h.tileWidth));
        const int y1 = std::min(map.height(), y0 + static_cast<int>(h.tileHeight));
        nodes += e.nodeCount;
        if (e.empty()) {
            ++emptyTiles;
            const std::uint64_t n = static_cast<std::uint64_t>(x1 - x0) * static_cast<std::uint64_t>(y1 - y0);
            emptyPixels += n;
            litPixels += n;
            continue;
        }
        ++compressions[toString(e.compression)];
        storedBytes += e.storedSize;
        decodedBytes += e.uncompressedSize;
        for (int j = y0; j < y1; ++j) {
            for (int i = x0; i < x1; ++i) {
                const VisibilityFunction f = map.pixelFunction(i, j);
                emptyPixels += f.empty();
                maxNodes = std::max<std::uint64_t>(maxNodes, f.size());
                // Fully lit: V = 1 at every depth (the deep EXR export's pixels without samples).
                bool lit = true;
                for (std::size_t k = 0; k < f.size() && lit; ++k) {
                    for (int c = 0; c < f.channels(); ++c) {
                        lit = lit && f.value(k, c) >= 1.0f;
                    }
                }
                litPixels += lit;
                if (!f.empty()) {
                    minDepth = std::min(minDepth, double(f.depth(0)));
                    maxDepth = std::max(maxDepth, double(f.depth(f.size() - 1)));
                }
            }
        }
    }
    const double pixels = double(h.width) * h.height;
    // The lookup defaults a reader gets: the recommended filter, and the self-shadowing bias
    // for a surface at 45 degrees on the light's axis at the nearest and farthest stored depth.
    const PixelFilter lookupFilter = map.recommendedLookupFilter();
    const bool anyNodes = minDepth <= maxDepth;
    double biasNear = 0.0, biasFar = 0.0;
    if (anyNodes) {
        const Matrix4 lightToWorld = map.worldToLight().inverse();
        biasNear = map.selfShadowBias(lightToWorld.transformPoint(Vec3(0, 0, minDepth)), nullptr, lookupFilter);
        biasFar = map.selfShadowBias(lightToWorld.transformPoint(Vec3(0, 0, maxDepth)), nullptr, lookupFilter);
    }
    const std::string depthOrigin = h.metadataValue("depth_origin", "0");
    std::string compression;
    for (const auto& [name, count] : compressions) {
        compression += (compression.empty() ? "" : ", ") + name + " (" + std::to_string(count) + " tiles)";
    }
    if (compression.empty()) {
        compression = "no stored tiles";
    }
    if (asJson) {
        json j = headerJson(map);
        j["empty_tiles"] = emptyTiles;
        j["nodes"] = nodes;
        j["empty_pixels"] = emptyPixels;
        j["fully_lit_pixels"] = litPixels;
        j["nodes_per_pixel"] = {{"mean", double(nodes) / pixels}, {"max", maxNodes}};
        json codecs = json::object();
        for (const auto& [name, count] : compressions) {
            codecs[name] = count;
        }
        j["compression"] = {{"tiles", codecs}, {"stored_bytes", storedBytes}, {"decoded_bytes", decodedBytes}};
        j["depth_range"] = anyNodes ? json{minDepth, maxDepth} : json(nullptr);
        j["depth_origin"] = std::strtod(depthOrigin.c_str(), nullptr);
        j["lookup_defaults"] = {{"filter", lookupFilter.name()},
                                {"bias_45_degrees", anyNodes ? json{biasNear, biasFar} : json(nullptr)}};
        if (imageSet) {
            json list = json::array();
            for (const DtexImageEntry& e : images) {
                list.push_back({{"name", e.name}, {"offset", e.offset}, {"bytes", e.size}});
            }
            j["images"] = list;
            j["image"] = images[findDtexImage(images, gImage, path)].name;
        }
        std::cout << j.dump(2) << "\n";
        return 0;
    }
    if (imageSet) {
        std::printf("%s: an image set (DTEX 1.1) of %zu images:\n", path.c_str(), images.size());
        for (std::size_t k = 0; k < images.size(); ++k) {
            std::printf("  %zu '%s': %llu bytes at byte %llu\n", k, images[k].name.c_str(),
                        static_cast<unsigned long long>(images[k].size),
                        static_cast<unsigned long long>(images[k].offset));
        }
        std::printf("image %zu '%s' (--image picks another):\n", findDtexImage(images, gImage, path),
                    images[findDtexImage(images, gImage, path)].name.c_str());
    }
    std::printf("%s: DTEX %u.%u, %u x %u pixels, %u channel%s, %s values, %s interpretation, epsilon %g\n",
                path.c_str(), h.versionMajor, h.versionMinor, h.width, h.height, unsigned(h.channels),
                h.channels > 1 ? "s" : "", h.valueEncoding == ValueEncoding::Float16 ? "float16" : "float32",
                toString(h.interpretation), cleanFloat(h.epsilon));
    std::printf("tiles: %u (%u x %u of %u x %u pixels), %llu empty; compression %s\n", h.tileCount, h.tilesX,
                h.tilesY, h.tileWidth, h.tileHeight, static_cast<unsigned long long>(emptyTiles), compression.c_str());
    std::printf("nodes: %llu, %.2f per pixel on average, %llu at most\n", static_cast<unsigned long long>(nodes),
                double(nodes) / pixels, static_cast<unsigned long long>(maxNodes));
    std::printf("pixels: %llu empty (no nodes), %llu fully lit (V = 1 at every depth, as in the deep EXR export)\n",
                static_cast<unsigned long long>(emptyPixels), static_cast<unsigned long long>(litPixels));
    if (anyNodes) {
        std::printf("depths: %.7g to %.7g%s\n", minDepth, maxDepth,
                    depthOrigin == "0" ? "" : (" from the depth origin " + depthOrigin).c_str());
        char bias[64];
        if (std::abs(biasFar - biasNear) <= 1e-3 * std::max(biasNear, biasFar)) {
            std::snprintf(bias, sizeof bias, "%.3g", biasNear); // a directional light's is constant
        } else {
            std::snprintf(bias, sizeof bias, "%.3g to %.3g", biasNear, biasFar);
        }
        std::printf("lookup defaults: %s filter, self-shadowing bias %s (a surface at 45 degrees; a surface "
                    "normal scales it)\n",
                    lookupFilter.name().c_str(), bias);
    } else {
        std::printf("depths: none (every pixel is fully lit)\n");
    }
    std::printf("size: %s (deep data %s, %s decoded)\n", formatBytes(h.fileSize).c_str(),
                formatBytes(h.dataSize).c_str(), formatBytes(decodedBytes).c_str());
    for (const auto& [k, v] : h.metadata) {
        std::printf("%s: %s\n", k.c_str(), v.c_str());
    }
    return 0;
}

// One pixel's nodes: given by --pixel I J, or the pixel a world point (--world X Y Z) falls in,
// with the point's raster position and depth.
// The pixel --pixel I J names, or the one world point --world X Y Z falls in (with its
// raster position and depth in @a at); for dump and plot.
std::array<int, 2> choosePixel(const DeepShadowMap& map, const char* command, const std::vector<int>& pixel,
                               const std::vector<double>& world, RasterPoint& at)
{
    if (pixel.empty() == world.empty()) {
        DSM_USAGE(command << " needs --pixel I J or --world X Y Z (one of them)");
    }
    std::array<int, 2> ij{};
    if (!world.empty()) {
        if (!std::isfinite(world[0] + world[1] + world[2])) {
            DSM_USAGE("--world is " << world[0] << " " << world[1] << " " << world[2]
                                    << "; expected three finite numbers");
        }
        at = map.worldToRaster(Vec3(world[0], world[1], world[2]));
        if (!at.valid || !(at.x >= 0 && at.y >= 0 && at.x < map.width() && at.y < map.height())) {
            DSM_THROW(ValueError, "the point (" << world[0] << ", " << world[1] << ", " << world[2]
                                                << ") is outside the " << map.width() << " x " << map.height()
                                                << " map (raster " << at.x << ", " << at.y << ")");
        }
        ij = {static_cast<int>(std::floor(at.x)), static_cast<int>(std::floor(at.y))};
    } else {
        ij = {pixel[0], pixel[1]};
    }
    if (ij[0] < 0 || ij[1] < 0 || ij[0] >= map.width() || ij[1] >= map.height()) {
        DSM_THROW(ValueError, "pixel (" << ij[0] << ", " << ij[1] << ") is outside the " << map.width() << " x "
                                        << map.height() << " map");
    }
    return ij;
}

// dsm plot: the pixel's V(z) drawn by scripts/plot_vz.py (matplotlib), written to a
// temporary name and renamed into place.
int runPlot(const std::string& path, const std::vector<int>& pixel, const std::vector<double>& world,
            const std::string& output)
{
    checkOutput(output, {".png", ".pdf", ".svg"}, "plots");
    const DeepShadowMap map(path, mapOptions());
    RasterPoint at;
    const std::array<int, 2> ij = choosePixel(map, "plot", pixel, world, at);
    const VisibilityFunction f = map.pixelFunction(ij[0], ij[1]);
    json j;
    std::ostringstream title;
    title << std::filesystem::path(path).filename().string() << ", pixel (" << ij[0] << ", " << ij[1] << "): "
          << f.size() << " node" << (f.size() == 1 ? "" : "s") << ", " << toString(map.header().interpretation)
          << ", epsilon " << cleanFloat(map.header().epsilon);
    j["title"] = title.str();
    j["interpretation"] = toString(map.header().interpretation);
    j["channels"] = f.empty() ? map.channels() : f.channels();
    json depths = json::array(), values = json::array();
    for (std::size_t k = 0; k < f.size(); ++k) {
        depths.push_back(f.depth(k));
        json v = json::array();
        for (int c = 0; c < f.channels(); ++c) {
            v.push_back(f.value(k, c));
        }
        values.push_back(v);
    }
    j["depths"] = depths;
    j["values"] = values;
    if (!world.empty()) {
        float v[3];
        LookupContext context;
        map.pixelVisibility(ij[0], ij[1], at.depth, v, context);
        j["point"] = {{"depth", at.depth}, {"visibility", std::vector<float>(v, v + map.channels())}};
    }
    const std::string script = findScript("plot_vz.py", "DSM_PLOT_VZ_SCRIPT");
    if (script.empty()) {
        DSM_THROW(IoError, "dsm plot draws with scripts/plot_vz.py, which is not installed beside dsm "
                           "(share/dsm) nor in the source tree; set DSM_PLOT_VZ_SCRIPT");
    }
    const std::string temp = temporaryPathFor(output) + std::filesystem::path(output).extension().string();
    const std::string data = temporaryPathFor(output) + ".json";
    {
        std::ofstream out(data);
        out << j.dump() << "\n";
        if (!out) {
            DSM_THROW(IoError, "cannot write '" << data << "'");
        }
    }
    const int status = runPython(script, {data, temp});
    std::remove(data.c_str());
    if (status != 0) {
        std::remove(temp.c_str());
        DSM_THROW(IoError, "cannot draw " << output << ": " << script << " exited with status " << status
                                          << (status == 3 ? " (matplotlib is missing: on Debian, apt-get install "
                                                            "python3-matplotlib)"
                                                          : status == 127 ? " (Python 3 did not start; set DSM_PYTHON)"
                                                                          : ""));
    }
    renameIntoPlace(temp, output);
    std::printf("plotted %s: pixel (%d, %d), %zu node%s\n", output.c_str(), ij[0], ij[1], f.size(),
                f.size() == 1 ? "" : "s");
    return 0;
}

int runDump(const std::string& path, const std::vector<int>& pixel, const std::vector<double>& world, bool asJson)
{
    const DeepShadowMap map(path, mapOptions());
    RasterPoint at;
    const std::array<int, 2> ij = choosePixel(map, "dump", pixel, world, at);
    const int i = ij[0], j = ij[1];
    const VisibilityFunction f = map.pixelFunction(i, j);
    if (asJson) {
        json nodes = json::array();
        for (std::size_t k = 0; k < f.size(); ++k) {
            json v = json::array();
            for (int c = 0; c < f.channels(); ++c) {
                v.push_back(f.value(k, c));
            }
            nodes.push_back({{"z", f.depth(k)}, {"v", v}});
        }
        json j2 = {{"pixel", {i, j}}, {"channels", f.channels()}, {"nodes", nodes}};
        if (!world.empty()) {
            j2["point"] = {{"world", world}, {"raster", {at.x, at.y}}, {"depth", at.depth}};
        }
        std::cout << j2.dump(2) << "\n";
        return 0;
    }
    if (!world.empty()) {
        std::printf("point (%g, %g, %g): raster (%.6g, %.6g), depth %.9g\n", world[0], world[1], world[2], at.x, at.y,
                    at.depth);
    }
    std::printf("pixel (%d, %d): %zu node%s%s\n", i, j, f.size(), f.size() == 1 ? "" : "s",
                f.empty() ? " (fully lit)" : "");
    for (std::size_t k = 0; k < f.size(); ++k) {
        std::printf("  z %.9g:", double(f.depth(k)));
        for (int c = 0; c < f.channels(); ++c) {
            std::printf(" %.9g", double(f.value(k, c)));
        }
        std::printf("\n");
    }
    return 0;
}

struct LookupArgs
{
    std::string map, points;
    std::vector<double> world, normal;
    std::string filter;          ///< empty: the map's recommended lookup filter
    double width = -1;           ///< < 0: that filter's width (or 2 for a named filter)
    std::optional<double> bias;  ///< unset: the map's self-shadowing bias for each point
    double footprint = 0.0;      ///< world radius of the lookup, for mip-mapped maps
    bool json = false;
};

// A lookup filter from --filter/--width, defaulting to the map's recommended one.
PixelFilter lookupFilterFor(const DeepShadowMap* map, const std::string& name, double width)
{
    const PixelFilter recommended = map ? map->recommendedLookupFilter() : PixelFilter(FilterType::Triangle, 2.0);
    if (name.empty()) {
        return width > 0 ? PixelFilter(recommended.type(), width) : recommended;
    }
    return PixelFilter::parse(name, width > 0 ? width : 2.0);
}

void checkBias(double bias)
{
    if (!(bias >= 0.0) || !std::isfinite(bias)) {
        DSM_USAGE("--bias is " << bias << "; expected a finite depth >= 0");
    }
}

int runLookup(const LookupArgs& a)
{
    const DeepShadowMap map(a.map, mapOptions());
    LookupOptions options;
    options.filter = lookupFilterFor(&map, a.filter, a.width);
    options.footprint = a.footprint;
    if (a.bias) {
        checkBias(*a.bias);
        options.bias = *a.bias;
    } else {
        options.autoBias = true; // the map's estimate, slope-scaled by --normal when given
    }
    if (!a.normal.empty()) {
        options.normal = Vec3(a.normal[0], a.normal[1], a.normal[2]);
        if (!(std::isfinite(length(options.normal)) && length(options.normal) > 0.0)) {
            DSM_USAGE("--normal is " << a.normal[0] << " " << a.normal[1] << " " << a.normal[2]
                                                 << "; expected a finite non-zero vector");
        }
    }
    LookupContext context;
    auto print = [&](const Vec3& p) {
        const auto v = map.visibilityRgb(p, options, context);
        if (a.json) {
            json j = {{"point", {p.x, p.y, p.z}}};
            if (map.channels() == 3) {
                j["visibility"] = {v[0], v[1], v[2]};
            } else {
                j["visibility"] = v[0];
            }
            std::cout << j.dump() << "\n";
        } else if (map.channels() == 3) {
            std::printf("%.6g %.6g %.6g\n", double(v[0]), double(v[1]), double(v[2]));
        } else {
            std::printf("%.6g\n", double(v[0]));
        }
    };
    if (!a.world.empty()) {
        if (!std::isfinite(a.world[0] + a.world[1] + a.world[2])) {
            DSM_USAGE("--world is " << a.world[0] << " " << a.world[1] << " " << a.world[2]
                                    << "; expected three finite numbers");
        }
        print({a.world[0], a.world[1], a.world[2]});
        return 0;
    }
    std::ifstream file;
    std::istream* in = &std::cin;
    if (a.points != "-") {
        file.open(a.points);
        if (!file) {
            DSM_THROW(IoError, "cannot open points file '" << a.points << "': " << std::strerror(errno));
        }
        in = &file;
    }
    std::string line;
    for (int number = 1; std::getline(*in, line); ++number) {
        if (line.find_first_not_of(" \t\r") == std::string::npos || line[line.find_first_not_of(" \t")] == '#') {
            continue;
        }
        std::istringstream ss(line);
        double x, y, z;
        std::string rest;
        if (!(ss >> x >> y >> z) || (ss >> rest) || !std::isfinite(x + y + z)) {
            DSM_THROW(ValueError, (a.points == "-" ? std::string("standard input") : a.points)
                                      << ": line " << number << ": expected three numbers \"x y z\", got \"" << line
                                      << "\"");
        }
        print({x, y, z});
    }
    return 0;
}

struct RenderArgs
{
    std::string scene, map, output, shadows = "dsm", filter; ///< filter empty: the map's lookup_filter
    double width = -1, step = -1, cacheMb = -1;
    std::optional<double> bias; ///< unset: each surface point's own (DeepShadowMap::selfShadowBias)
    std::vector<int> resolution; ///< empty: the camera's
    std::string saveDiff;        ///< --compare: a folder for the other image and the difference
    int threads = 0;
    bool compare = false, json = false, noMip = false;
};

// The difference of two renders: signed (first - second) per channel as a float EXR, and
// |first - second| x 10 as a PNG to look at.
void writeDifference(const Image& first, const Image& second, const std::string& folder)
{
    Image signedDiff = first, shown = first;
    for (std::size_t i = 0; i < first.rgb.size(); ++i) {
        signedDiff.rgb[i] = first.rgb[i] - second.rgb[i];
        shown.rgb[i] = std::min(1.0f, 10.0f * std::abs(signedDiff.rgb[i]));
    }
    writeImage(signedDiff, folder + "/difference.exr");
    writeImage(shown, folder + "/difference.png");
}

int runRender(const RenderArgs& a)
{
    checkOutput(a.output, {".png", ".exr"}, "images");
    if (!a.saveDiff.empty()) {
        if (!a.compare) {
            DSM_USAGE("--save-diff keeps what --compare renders; add --compare");
        }
        std::error_code ec;
        if (!std::filesystem::is_directory(a.saveDiff, ec)) {
            DSM_THROW(IoError, "cannot save the difference into '" << a.saveDiff << "': not a folder");
        }
    }
    Scene scene = loadScene(a.scene);
    if (!a.resolution.empty()) {
        if (!scene.camera) {
            DSM_THROW(SceneError, a.scene << ": has no camera to render from (docs/SCENE.md, camera)");
        }
        scene.camera->width = a.resolution[0];
        scene.camera->height = a.resolution[1];
    }
    RenderSettings settings;
    settings.threads = a.threads;
    settings.mipFootprints = !a.noMip;
    settings.volumeStep = scene.settings.volumeStep;
    if (a.step > 0) {
        settings.volumeStep = a.step;
    } else if (scene.settings.autoVolumeStep && scene.volumes) {
        // The camera's and traced shadow rays march at the finest of the volumes' own steps.
        BakeSettings steps = scene.settings;
        resolveAutoVolumeSteps(scene.bakeScene(), steps);
        settings.volumeStep = steps.volumeStep;
    }
    if (a.bias) {
        checkBias(*a.bias);
        settings.lookup.bias = *a.bias;
        settings.raytraceBias = *a.bias;
    } else {
        settings.lookup.autoBias = true; // per surface point, slope-scaled by its normal
    }
    if (a.shadows != "dsm" && a.shadows != "raytrace") {
        DSM_USAGE("--shadows is '" << a.shadows << "'; expected dsm or raytrace");
    }
    const bool needMap = a.shadows == "dsm" || a.compare;
    std::unique_ptr<DeepShadowMap> map;
    if (needMap) {
        if (a.map.empty()) {
            DSM_USAGE("rendering with deep shadow map shadows needs --map MAP.dtex");
        }
        DeepShadowMapOptions options = mapOptions();
        if (a.cacheMb >= 0) {
            options.cacheBytes = static_cast<std::size_t>(a.cacheMb * 1048576.0);
        }
        map = std::make_unique<DeepShadowMap>(a.map, options);
    }
    settings.lookup.filter = lookupFilterFor(map.get(), a.filter, a.width);
    if (map) {
        // A map baked for another light (moved, turned, resized since) renders without error
        // but its shadows do not line up: say so. The scene's light as the bake would place
        // it, compared matrix entry by matrix entry (relative to each matrix's largest).
        const TracedLight sceneLight(scene, map->width(), map->height());
        auto differs = [](const Matrix4& x, const Matrix4& y) {
            double scale = 0.0, diff = 0.0;
            for (int r = 0; r < 4; ++r) {
                for (int c = 0; c < 4; ++c) {
                    scale = std::max(scale, std::abs(x.m[r][c]));
                    diff = std::max(diff, std::abs(x.m[r][c] - y.m[r][c]));
                }
            }
            return diff > 1e-6 * std::max(scale, 1.0);
        };
        if (differs(sceneLight.light().worldToLight(), map->worldToLight()) ||
            differs(sceneLight.light().lightToRaster(), map->lightToRaster())) {
            std::fprintf(stderr, "dsm: warning: %s was baked for another light than %s's (moved, turned or resized "
                                 "since): its shadows will not line up; bake it again\n",
                         a.map.c_str(), a.scene.c_str());
        }
    }
    auto one = [&](ShadowMode mode, RenderStats& stats) {
        settings.shadows = mode;
        return render(scene, map.get(), settings, stats);
    };
    RenderStats stats;
    const ShadowMode mode = a.shadows == "dsm" ? ShadowMode::Dsm : ShadowMode::Raytrace;
    const Image image = one(mode, stats);
    writeImage(image, a.output);
    json summary = {{"output", a.output},
                    {"resolution", {image.width, image.height}},
                    {"shadows", a.shadows},
                    {"seconds", stats.seconds},
                    {"shading_points", stats.shadingPoints}};
    if (map && map->mipLevels() > 0) {
        summary["mip_footprints"] = settings.mipFootprints;
    }
    if (!a.json) {
        std::printf("rendered %s: %d x %d, %s shadows, %.2f s (%llu shading points)\n", a.output.c_str(),
                    image.width, image.height, a.shadows.c_str(), stats.seconds,
                    static_cast<unsigned long long>(stats.shadingPoints));
    }
    if (map) {
        // A point light's map: all six faces' caches together.
        TileCache::Stats cs;
        int tiles = 0;
        std::size_t budget = 0;
        for (int f = 0; f < (map->isCubeMap() ? CUBE_FACES : 1); ++f) {
            const DeepShadowMap& face = map->cubeFace(f);
            const TileCache::Stats fs = face.cache().stats();
            cs.loads += fs.loads;
            cs.evictions += fs.evictions;
            cs.bytes += fs.bytes;
            tiles += face.source().tileCount();
            budget += face.cache().budget();
        }
        summary["map_tiles"] = {{"decodes", cs.loads},
                                {"tiles", tiles},
                                {"evictions", cs.evictions},
                                {"cache_bytes", cs.bytes},
                                {"cache_budget", budget}};
        if (!a.json) {
            std::printf("map tiles: %llu decodes of %d tiles, %llu evictions, cache %.1f of %.1f MiB\n",
                        static_cast<unsigned long long>(cs.loads), tiles,
                        static_cast<unsigned long long>(cs.evictions), static_cast<double>(cs.bytes) / 1048576.0,
                        static_cast<double>(budget) / 1048576.0);
        }
    }
    if (a.compare) {
        RenderStats other;
        const ShadowMode otherMode = mode == ShadowMode::Dsm ? ShadowMode::Raytrace : ShadowMode::Dsm;
        const Image second = one(otherMode, other);
        double rms, maxAbs;
        compareImages(image, second, rms, maxAbs);
        const RenderStats& dsmStats = mode == ShadowMode::Dsm ? stats : other;
        const RenderStats& rayStats = mode == ShadowMode::Dsm ? other : stats;
        summary["compare"] = {{"dsm_seconds", dsmStats.seconds},
                              {"raytrace_seconds", rayStats.seconds},
                              {"difference_rms", rms},
                              {"difference_max", maxAbs}};
        const char* otherName = otherMode == ShadowMode::Dsm ? "/dsm.exr" : "/raytrace.exr";
        if (!a.saveDiff.empty()) {
            // The other render, and the map's difference from the traced one.
            writeImage(second, a.saveDiff + otherName);
            writeDifference(mode == ShadowMode::Dsm ? image : second, mode == ShadowMode::Dsm ? second : image,
                            a.saveDiff);
            summary["compare"]["saved"] = {a.saveDiff + otherName, a.saveDiff + "/difference.exr",
                                           a.saveDiff + "/difference.png"};
        }
        if (!a.json) {
            std::printf("compare: dsm %.2f s, raytrace %.2f s (%.1fx), difference rms %.4g, max %.4g\n",
                        dsmStats.seconds, rayStats.seconds, rayStats.seconds / std::max(1e-9, dsmStats.seconds), rms,
                        maxAbs);
            if (!a.saveDiff.empty()) {
                std::printf("saved %s%s and %s/difference.exr, difference.png (dsm - raytrace; the PNG 10x)\n",
                            a.saveDiff.c_str(), otherName, a.saveDiff.c_str());
            }
        }
    }
    if (a.json) {
        std::cout << summary.dump() << "\n";
    }
    return 0;
}

struct StudyArgs
{
    std::string scene;
    StudyOptions options;
    std::string filter = "triangle";
    double width = 2.0;
    bool quiet = false;
};

int runStudyCommand(StudyArgs& a)
{
    Scene scene = loadScene(a.scene);
    scene.settings.cancel = &gInterrupted;
    for (const std::string& note : scene.notes) {
        std::fprintf(stderr, "dsm: note: %s\n", note.c_str());
    }
    a.options.lookupFilter = PixelFilter::parse(a.filter, a.width);
    const StudyLog log = [&](const std::string& line) {
        if (!a.quiet) {
            std::fprintf(stderr, "study: %s\n", line.c_str());
        }
    };
    const StudyResult result = runStudy(scene, a.options, log);
    writeStudy(result, a.options, log);
    if (!a.quiet) {
        std::printf("%s", studyTable(result).c_str());
        std::printf("wrote %s/study.json and study.csv\n", a.options.outputDir.c_str());
    }
    return 0;
}

// A number option's check: finite and in [lo, hi]. CLI::Range lets NaN through (every
// comparison with it is false), and a NaN epsilon or width would then be used or ignored.
CLI::Validator finiteRange(double lo, double hi)
{
    std::ostringstream range;
    range << "in [" << lo << ", " << hi << "]";
    const std::string description = range.str();
    return CLI::Validator(
        [lo, hi, description](std::string& text) -> std::string {
            char* end = nullptr;
            const double v = std::strtod(text.c_str(), &end);
            if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v) || v < lo || v > hi) {
                return "expected a finite number " + description + ", got " + text;
            }
            return "";
        },
        "NUMBER " + description);
}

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

    int samples = 4;
    float epsilon = 0.01f;
    float step = 0.25f;
    CLI::App* demo = app.add_subcommand("demo", "Print one pixel's visibility before and after compression");
    demo->add_option("--samples", samples, "N: N x N sample rays")->check(CLI::Range(1, 64));
    demo->add_option("--epsilon", epsilon, "compression tolerance")->check(finiteRange(0.0, 1.0));
    demo->add_option("--step", step, "volume step")->check(finiteRange(1e-3, 10.0));

    BakeOptions bakeOptions;
    CLI::App* bakeCmd = app.add_subcommand("bake", "Bake a scene's deep shadow map");
    bakeCmd->add_option("scene", bakeOptions.scene, "scene file (JSON, see docs/SCENE.md), or - for standard input")
        ->required();
    bakeCmd->add_option("-o,--output", bakeOptions.output, "the map to write (.dtex)")->required();
    bakeCmd->add_option("--resolution", bakeOptions.resolution, "W H: map resolution (default: the scene's, or 512 512)")
        ->expected(2)
        ->check(CLI::Range(1, 65536));
    bakeCmd->add_option("--frames", bakeOptions.frames,
                        "A-B[:STEP] or A: bake each frame, $F (and $F4, zero-padded) in the scene's paths and in -o "
                        "replaced by its number");
    bakeCmd->add_option("--part", bakeOptions.part,
                        "K/N: bake part K of N, the map cut along tile edges into N nearly square regions (dsm farm)");
    bakeCmd->add_option("--region", bakeOptions.region,
                        "X0 Y0 X1 Y1: bake only the pixels [X0, X1) x [Y0, Y1), a part of the map for dsm stitch")
        ->expected(4)
        ->check(CLI::Range(0, 1 << 20));
    bakeCmd->add_option("--samples", bakeOptions.samples, "N: N x N samples per pixel (default: the scene's, or 4)")
        ->check(CLI::Range(1, 64));
    bakeCmd->add_option("--min-samples", bakeOptions.minSamples,
                        "M: adaptive, M x M per pixel, N x N where samples disagree (0: uniform)")
        ->check(CLI::Range(0, 63));
    bakeCmd->add_option("--epsilon", bakeOptions.epsilon, "compression tolerance (default: the scene's, or 0.01)")
        ->check(finiteRange(0.0, 1.0));
    bakeCmd->add_option("--step", bakeOptions.step,
                        "volume step, world units, or auto: each volume's own (default: the scene's, or 0.05; "
                        "docs/ACCURACY.md)");
    bakeCmd->add_option("--threads", bakeOptions.threads, "worker threads (0: all)")->check(CLI::Range(0, 1024));
    bakeCmd->add_option("--seed", bakeOptions.seed, "sample jitter seed (default: the scene's, or 0)")
        ->check(CLI::Range(0LL, 2147483647LL));
    bakeCmd->add_option("--max-error", bakeOptions.maxError,
                        "choose samples, step and epsilon for this map error (p99; docs/ACCURACY.md)")
        ->check(finiteRange(1e-4, 0.5));
    bakeCmd->add_flag("-q,--quiet", bakeOptions.quiet, "print nothing but errors and warnings");
    bakeCmd->add_flag("--json", bakeOptions.json, "print the summary as one JSON object (no progress)");
    bakeCmd->add_flag("--estimate", bakeOptions.estimateOnly,
                      "print the estimate of rays, nodes, file size and memory, and bake nothing");

    std::string mapPath;
    bool asJson = false;
    CLI::App* info = app.add_subcommand("info", "Describe a map: header, tiles, nodes per pixel, size");
    info->add_option("map", mapPath, "a .dtex map")->required();
    info->add_flag("--json", asJson, "print JSON");

    std::vector<int> pixel;
    CLI::App* dump = app.add_subcommand("dump", "Print one pixel's nodes");
    dump->add_option("map", mapPath, "a .dtex map")->required();
    std::vector<double> dumpWorld;
    auto* dumpPixel = dump->add_option("--pixel", pixel, "I J: the pixel")->expected(2);
    dump->add_option("--world", dumpWorld, "X Y Z: the pixel this world point falls in")->expected(3)->excludes(dumpPixel);
    dump->add_flag("--json", asJson, "print JSON");

    std::vector<int> plotPixel;
    std::vector<double> plotWorld;
    std::string plotOutput;
    CLI::App* plot = app.add_subcommand("plot", "Draw one pixel's V(z), like RenderMan's dsview (matplotlib)");
    plot->add_option("map", mapPath, "a .dtex map")->required();
    auto* plotPixelOpt = plot->add_option("--pixel", plotPixel, "I J: the pixel")->expected(2);
    plot->add_option("--world", plotWorld, "X Y Z: the pixel this world point falls in (marked at its depth)")
        ->expected(3)
        ->excludes(plotPixelOpt);
    plot->add_option("-o,--output", plotOutput, "picture to write (.png, .pdf or .svg)")->required();

    LookupArgs lookupArgs;
    CLI::App* lookup = app.add_subcommand("lookup", "Filtered visibility at world points");
    lookup->add_option("map", lookupArgs.map, "a .dtex map")->required();
    auto* worldOpt = lookup->add_option("--world", lookupArgs.world, "X Y Z: one world point")->expected(3);
    auto* pointsOpt = lookup->add_option("--points", lookupArgs.points, "file of 'x y z' lines, or - for stdin");
    worldOpt->excludes(pointsOpt);
    const auto filterNames = CLI::IsMember({"box", "triangle", "gaussian"});
    lookup->add_option("--filter", lookupArgs.filter,
                       "box, triangle (bilinear) or gaussian (default: the map's lookup_filter, triangle 2)")
        ->check(filterNames);
    lookup->add_option("--width", lookupArgs.width, "filter width in pixels (default: the map's, or 2)")
        ->check(finiteRange(1e-3, 1024.0));
    lookup->add_option("--bias", lookupArgs.bias,
                       "depth bias against self-shadowing (default: the map's own for each point, for a surface at "
                       "45 degrees or along --normal; 0 for points inside volumes)");
    lookup->add_option("--normal", lookupArgs.normal, "NX NY NZ: the surface normal at the points, for the bias")
        ->expected(3);
    lookup->add_option("--footprint", lookupArgs.footprint,
                       "R: the world radius each lookup stands for; a mip-mapped map (dsm mipmap) reads the "
                       "levels that fit it")
        ->check(finiteRange(0.0, 1e30));
    lookup->add_flag("--json", lookupArgs.json, "print JSON, one object a line");

    RenderArgs renderArgs;
    CLI::App* renderCmd = app.add_subcommand("render", "Render the scene's camera view with its shadows");
    renderCmd->add_option("scene", renderArgs.scene, "scene file")->required();
    renderCmd->add_option("--map", renderArgs.map, "the baked map (.dtex)");
    renderCmd->add_option("-o,--output", renderArgs.output, "image to write (.exr or .png)")->required();
    renderCmd->add_option("--shadows", renderArgs.shadows, "dsm (map lookups, the default) or raytrace (trace every shadow ray)")
        ->check(CLI::IsMember({"dsm", "raytrace"}));
    renderCmd->add_flag("--compare", renderArgs.compare, "render both ways; print times and the difference");
    renderCmd->add_option("--save-diff", renderArgs.saveDiff,
                          "DIR: with --compare, keep the other render and the difference (EXR, and a 10x PNG)");
    renderCmd->add_option("--resolution", renderArgs.resolution, "W H: image size (default: the camera's)")
        ->expected(2)
        ->check(CLI::Range(1, 16384));
    renderCmd->add_flag("--json", renderArgs.json, "print the summary as one JSON object");
    renderCmd->add_flag("--no-mip", renderArgs.noMip,
                        "a mip-mapped map: read its base level only (default: the levels that fit each camera "
                        "pixel's footprint)");
    renderCmd->add_option("--filter", renderArgs.filter,
                          "lookup filter: box, triangle or gaussian (default: the map's lookup_filter, triangle 2)")
        ->check(filterNames);
    renderCmd->add_option("--width", renderArgs.width, "lookup filter width in pixels (default: the map's, or 2)")
        ->check(finiteRange(1e-3, 64.0));
    renderCmd->add_option("--bias", renderArgs.bias,
                          "shadow depth bias (default: each surface point's own from the map, slope-scaled by its "
                          "normal; traced shadows 0.001)");
    renderCmd->add_option("--step", renderArgs.step, "volume step for camera and shadow rays")
        ->check(finiteRange(1e-9, 1e9));
    renderCmd->add_option("--threads", renderArgs.threads, "worker threads (0: all)")->check(CLI::Range(0, 1024));
    renderCmd->add_option("--cache-mb", renderArgs.cacheMb,
                          "tile cache budget in MiB (default: the decoded map, 256 MiB to 1 GiB)")
        ->check(finiteRange(0.0, 1e7));

    double depth = 0;
    int sliceBits = 8;
    std::string output;
    CLI::App* slice = app.add_subcommand("slice", "A picture of V at one depth");
    slice->add_option("map", mapPath, "a .dtex map")->required();
    slice->add_option("--depth", depth, "light-space depth")->required()->check(finiteRange(-1e30, 1e30));
    slice->add_option("-o,--output", output, "picture to write: .png (linear V) or .exr (float V)")->required();
    slice->add_option("--bits", sliceBits, "bits per channel of a PNG: 8 or 16")
        ->capture_default_str()
        ->check(CLI::IsMember({8, 16}));

    CLI::App* exportCmd = app.add_subcommand("export", "Write a map as a deep scanline OpenEXR");
    exportCmd->add_option("map", mapPath, "a .dtex map")->required();
    exportCmd->add_option("-o,--output", output, "deep EXR to write")->required();
    exportCmd->add_flag("--json", asJson, "print the summary as one JSON object");

    for (CLI::App* reader : {info, dump, plot, lookup, renderCmd, slice, exportCmd}) {
        reader->add_option("--image", gImage, "which image of an image set: its name or index (default: the first)");
    }

    std::string mipInput, mipOutput;
    MipMapOptions mipOptions;
    CLI::App* mipCmd = app.add_subcommand("mipmap", "Add prefiltered levels to a map, for lookups with a footprint");
    mipCmd->add_option("map", mipInput, "a .dtex map")->required();
    mipCmd->add_option("-o,--output", mipOutput, "mip-mapped map to write (.dtex, an image set)")->required();
    mipCmd->add_option("--epsilon", mipOptions.epsilon, "compression tolerance of the levels (default: the map's)")
        ->check(finiteRange(0.0, 1.0));
    mipCmd->add_option("--threads", mipOptions.threads, "threads (0: all)")->check(CLI::Range(0, 1024));

    std::vector<std::string> packInputs, packNames;
    std::string packOutput;
    CLI::App* packCmd = app.add_subcommand("pack", "Put several maps into one file, an image set (DTEX 1.1)");
    packCmd->add_option("maps", packInputs, "the .dtex maps, one image each")->required()->expected(1, 4096);
    packCmd->add_option("-o,--output", packOutput, "image set to write (.dtex)")->required();
    packCmd->add_option("--names", packNames, "one name per map (default: the file names without .dtex)");

    MergeArgs mergeArgs;
    CLI::App* mergeCmd =
        app.add_subcommand("merge", "Multiply maps of one light baked separately into one map (like dsmmerge)");
    mergeCmd->add_option("maps", mergeArgs.inputs, "two or more .dtex maps of the same light and resolution")
        ->required()
        ->expected(2, 1 << 16);
    mergeCmd->add_option("-o,--output", mergeArgs.output, "merged map to write (.dtex)")->required();
    mergeCmd->add_option("--epsilon", mergeArgs.epsilon,
                         "compression tolerance of the merged map (default: the largest of the inputs')")
        ->check(finiteRange(0.0, 1.0));
    mergeCmd->add_option("--threads", mergeArgs.threads, "threads (0: all)")->check(CLI::Range(0, 1024));
    mergeCmd->add_option("--compression", mergeArgs.compression, "tile compression: zstd, zlib or none")
        ->capture_default_str()
        ->check(CLI::IsMember({"zstd", "zlib", "none"}));
    mergeCmd->add_flag("-q,--quiet", mergeArgs.quiet, "print nothing but errors and warnings");
    mergeCmd->add_flag("--json", mergeArgs.asJson, "print the summary as one JSON object");

    std::vector<std::string> stitchParts;
    std::string stitchOutput;
    int stitchThreads = 0;
    bool stitchQuiet = false, stitchJson = false, stitchRemove = false;
    CLI::App* stitchCmd = app.add_subcommand(
        "stitch", "Assemble region bakes (dsm bake --region) into the whole map, byte for byte one bake's");
    stitchCmd->add_option("parts", stitchParts, "the parts' .dtex files, in any order")->required()->expected(1, 1 << 20);
    stitchCmd->add_option("-o,--output", stitchOutput, "the map to write (.dtex)")->required();
    stitchCmd->add_option("--threads", stitchThreads, "threads for mip levels (0: all)")->check(CLI::Range(0, 1024));
    stitchCmd->add_flag("-q,--quiet", stitchQuiet, "print nothing but errors and warnings");
    stitchCmd->add_flag("--json", stitchJson, "print the summary as one JSON object");
    stitchCmd->add_flag("--remove-parts", stitchRemove, "remove the parts once the map is written");

    FarmOptions farmOptions;
    std::string farmJobs, farmSbatchArgs;
    bool farmSlurm = false, farmDryRun = false;
    CLI::App* farmCmd = app.add_subcommand(
        "farm", "Cut a bake into jobs for a farm: Slurm job arrays, or shell commands (docs/FARM.md)");
    farmCmd->add_option("scene", farmOptions.scene, "scene file, on a file system every node shares")->required();
    farmCmd->add_option("-o,--output", farmOptions.output, "the map ($F or $F4 in it for several frames)")->required();
    farmCmd->add_option("--frames", farmOptions.frames, "A-B[:STEP] or A: the frames to bake");
    farmCmd->add_option("--regions", farmOptions.regions, "N: parts per frame, stitched by a job of their own")
        ->capture_default_str()
        ->check(CLI::Range(1, 65536));
    farmCmd->add_option("--threads", farmOptions.threads,
                        "threads per task (0: the CPUs Slurm gives the task, or all)")
        ->check(CLI::Range(0, 1024));
    farmCmd->add_flag("--slurm", farmSlurm, "submit a Slurm job array and a stitch job per frame (sbatch)");
    farmCmd->add_option("--partition", farmOptions.partition, "the Slurm partition");
    farmCmd->add_option("--sbatch-args", farmSbatchArgs, "more sbatch options for every job, e.g. \"--mem=8G\"");
    farmCmd->add_flag("--dry-run", farmDryRun, "print the batch scripts and sbatch commands, submit nothing");
    farmCmd->add_option("--jobs", farmJobs, "write one shell command per line (bakes, then stitches) to this file");

    StudyArgs studyArgs;
    CLI::App* studyCmd =
        app.add_subcommand("study", "Measure what samples, volume step and epsilon cost and buy on a scene");
    studyCmd->add_option("scene", studyArgs.scene, "scene file")->required();
    studyCmd->add_option("-o,--output", studyArgs.options.outputDir, "folder for study.json, study.csv, pareto.png")
        ->required();
    studyCmd->add_flag("--quick", studyArgs.options.quick, "each knob alone, no joint grid");
    studyCmd->add_option("--threads", studyArgs.options.threads, "bake threads (0: all)")->check(CLI::Range(0, 1024));
    studyCmd->add_option("--probes", studyArgs.options.probes, "probe points")
        ->capture_default_str()
        ->check(CLI::Range(10, 10000000));
    studyCmd->add_option("--reference-samples", studyArgs.options.referenceSamples, "N: the reference's N x N samples")
        ->capture_default_str()
        ->check(CLI::Range(1, 64));
    studyCmd->add_option("--reference-step-divisor", studyArgs.options.referenceStepDivisor,
                         "the reference's volume step is the scene's divided by this")
        ->capture_default_str()
        ->check(CLI::Range(1, 1024));
    studyCmd->add_option("--reference-epsilon", studyArgs.options.referenceEpsilon,
                         "the reference's compression tolerance (0: keep every node)")
        ->capture_default_str()
        ->check(finiteRange(0.0, 0.01));
    studyCmd->add_option("--filter", studyArgs.filter, "lookup filter: box, triangle or gaussian (default triangle)")
        ->check(filterNames)
        ->capture_default_str();
    studyCmd->add_option("--width", studyArgs.width, "lookup filter width in pixels")
        ->capture_default_str()
        ->check(finiteRange(1e-3, 64.0));
    studyCmd->add_flag("--keep-maps", studyArgs.options.keepMaps, "keep every run's map in DIR/maps");
    studyCmd->add_option("--reference", studyArgs.options.referenceMap,
                         "MAP: measure against this map of the same light instead of baking a reference");
    studyCmd->add_flag("--scene-only", studyArgs.options.sceneOnly, "one run: the scene's own settings");
    studyCmd->add_flag("-q,--quiet", studyArgs.quiet, "print nothing but errors");

    std::string exampleDir = "example";
    CLI::App* example = app.add_subcommand("example", "Write the built-in example scene (procedural smoke)");
    example->add_option("-o,--output", exampleDir, "folder to write it into");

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
    installSignalHandlers();
    gCooperative = bakeCmd->parsed() || studyCmd->parsed() || mergeCmd->parsed() || mipCmd->parsed() ||
                   stitchCmd->parsed();
    try {
        if (demo->parsed()) {
            return runDemo(samples, epsilon, step);
        }
        if (bakeCmd->parsed()) {
            return runBake(bakeOptions);
        }
        if (info->parsed()) {
            return runInfo(mapPath, asJson);
        }
        if (plot->parsed()) {
            return runPlot(mapPath, plotPixel, plotWorld, plotOutput);
        }
        if (dump->parsed()) {
            return runDump(mapPath, pixel, dumpWorld, asJson);
        }
        if (lookup->parsed()) {
            if (lookupArgs.world.empty() && lookupArgs.points.empty()) {
                DSM_USAGE("lookup needs --world X Y Z or --points FILE");
            }
            return runLookup(lookupArgs);
        }
        if (renderCmd->parsed()) {
            return runRender(renderArgs);
        }
        if (studyCmd->parsed()) {
            return runStudyCommand(studyArgs);
        }
        if (mergeCmd->parsed()) {
            return runMerge(mergeArgs);
        }
        if (stitchCmd->parsed()) {
            return runStitch(stitchParts, stitchOutput, stitchThreads, stitchQuiet, stitchJson, stitchRemove);
        }
        if (farmCmd->parsed()) {
            if (int(farmSlurm) + int(farmDryRun) + int(!farmJobs.empty()) != 1) {
                DSM_USAGE("dsm farm needs one of --slurm, --dry-run or --jobs FILE");
            }
            farmOptions.mode = farmSlurm    ? FarmOptions::Mode::Slurm
                               : farmDryRun ? FarmOptions::Mode::DryRun
                                            : FarmOptions::Mode::Jobs;
            farmOptions.jobsFile = farmJobs;
            std::istringstream words(farmSbatchArgs);
            for (std::string w; words >> w;) {
                farmOptions.sbatchArgs.push_back(w);
            }
            std::error_code ec;
            farmOptions.dsm = std::filesystem::read_symlink("/proc/self/exe", ec).string();
            if (ec || farmOptions.dsm.empty()) {
                farmOptions.dsm = std::filesystem::absolute(argv[0]).string();
            }
            std::string line;
            for (int i = 0; i < argc; ++i) {
                std::string a = i == 0 ? std::string("dsm") : std::string(argv[i]);
                const bool plain = !a.empty() && a.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                                                     "0123456789-_./=:,+") == std::string::npos;
                std::string word = "'";
                for (const char c : a) {
                    word += c == '\'' ? std::string("'\\''") : std::string(1, c);
                }
                line += (i ? " " : "") + (plain ? a : word + "'");
            }
            farmOptions.commandLine = "cd '" + std::filesystem::current_path().string() + "' && " + line;
            if (!farmOptions.jobsFile.empty()) {
                checkOutput(farmOptions.jobsFile, {".sh", ".txt", ".jobs"}, "job lists");
            }
            // The maps' folder, now rather than in every task.
            checkOutput(farmOptions.frames.empty()
                            ? farmOptions.output
                            : substituteFrame(farmOptions.output, parseFrameRange(farmOptions.frames).first),
                        {".dtex"}, "maps");
            return runFarm(farmOptions);
        }
        if (mipCmd->parsed()) {
            checkOutput(mipOutput, {".dtex"}, "maps");
            mipOptions.cancel = &gInterrupted;
            const MipMapSummary m = writeMipMap(mipInput, mipOutput, mipOptions);
            std::printf("wrote %s: %zu levels (", mipOutput.c_str(), m.sizes.size());
            for (std::size_t l = 0; l < m.sizes.size(); ++l) {
                std::printf("%s%d x %d", l ? ", " : "", m.sizes[l].first, m.sizes[l].second);
            }
            std::printf("), %llu nodes above level 0, largest error %.3g, %llu bytes, %.2f s\n",
                        static_cast<unsigned long long>(m.nodes), m.maxError,
                        static_cast<unsigned long long>(m.fileBytes), m.seconds);
            return 0;
        }
        if (packCmd->parsed()) {
            checkOutput(packOutput, {".dtex"}, "maps");
            if (!packNames.empty() && packNames.size() != packInputs.size()) {
                DSM_USAGE("--names gives " << packNames.size() << " names for " << packInputs.size() << " maps");
            }
            std::vector<std::pair<std::string, std::string>> images;
            for (std::size_t k = 0; k < packInputs.size(); ++k) {
                images.emplace_back(packNames.empty() ? std::filesystem::path(packInputs[k]).stem().string()
                                                      : packNames[k],
                                    packInputs[k]);
            }
            writeDtexImageSet(packOutput, images);
            std::printf("wrote %s: %zu images\n", packOutput.c_str(), images.size());
            return 0;
        }
        if (slice->parsed()) {
            checkOutput(output, {".png", ".exr"}, "slices");
            writeSlice(DeepShadowMap(mapPath, mapOptions()), depth, output, sliceBits);
            return 0;
        }
        if (exportCmd->parsed()) {
            checkOutput(output, {".exr"}, "deep images");
            const DeepShadowMap map(mapPath, mapOptions());
            const DeepExrStats stats = exportDeepExr(map, output);
            if (asJson) {
                const std::uint64_t pixels = std::uint64_t(map.width()) * std::uint64_t(map.height());
                std::cout << json{{"output", output},
                                  {"samples", stats.samples},
                                  {"pixels_with_samples", stats.pixels},
                                  {"pixels_without_samples", pixels - stats.pixels}}
                                 .dump()
                          << "\n";
            } else {
                std::printf("exported %s: %llu deep samples in %llu pixels\n", output.c_str(),
                            static_cast<unsigned long long>(stats.samples),
                            static_cast<unsigned long long>(stats.pixels));
            }
            return 0;
        }
        if (example->parsed()) {
            const std::string scene = writeExample(exampleDir);
            std::printf("wrote the example scene %s\n", scene.c_str());
            return 0;
        }
    } catch (const InterruptedError&) {
        std::fprintf(stderr, "dsm: interrupted\n");
        return 128 + (gSignal ? int(gSignal) : SIGINT);
    } catch (const UsageError& e) {
        std::fprintf(stderr, "dsm: %s (%s)\n", e.what(), hint.c_str());
        return 2;
    } catch (const dsm::Error& e) {
        std::fprintf(stderr, "dsm: %s\n", e.what());
        return 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "dsm: unexpected error: %s\n", e.what());
        return 1;
    }
    return 0;
}
