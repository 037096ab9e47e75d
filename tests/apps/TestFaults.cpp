// Faults during a bake, end to end with the real dsm binary: killed at any point, interrupted,
// a full disk, an unwritable destination, two bakes to one path, a reader while the map is
// replaced, and sizes that cannot fit. The destination is only ever absent, the previous
// complete map, or the new complete map.

#include "CliTestUtil.h"
#include "io/DeepShadowMap.h"

#include <catch2/catch.hpp>

#include <atomic>
#include <chrono>
#include <fcntl.h>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <sys/resource.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>
#include <vector>

using namespace dsm::test;
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

// The built-in example's smoke and sphere, baked at @a resolution: a bake of about a second
// at 192^2 on this project's 2-core machine.
std::string exampleScene(const std::string& name)
{
    const std::string dir = tmpPath(name);
    if (!fs::exists(dir + "/scene.json")) {
        fs::remove_all(dir);
        REQUIRE(runDsm("example -o '" + dir + "'").code == 0);
    }
    return dir + "/scene.json";
}

// dsm started in the background with @a args (no shell), its output to @a log.
struct Process
{
    pid_t pid = -1;

    Process(const std::vector<std::string>& args, const std::string& log, rlim_t fileSizeLimit = RLIM_INFINITY)
    {
        std::vector<std::string> all{DSM_EXE};
        all.insert(all.end(), args.begin(), args.end());
        std::vector<char*> argv;
        for (std::string& a : all) {
            argv.push_back(a.data());
        }
        argv.push_back(nullptr);
        pid = ::fork();
        if (pid == 0) {
            const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
            ::dup2(fd, 1);
            ::dup2(fd, 2);
            if (fileSizeLimit != RLIM_INFINITY) {
                const rlimit limit{fileSizeLimit, fileSizeLimit};
                ::setrlimit(RLIMIT_FSIZE, &limit);
            }
            ::execv(argv[0], argv.data());
            ::_exit(127);
        }
    }

    // The exit status as a shell reports it (128 + signal when killed).
    int wait()
    {
        int status = 0;
        ::waitpid(pid, &status, 0);
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
};

std::vector<std::string> temporariesOf(const std::string& dest)
{
    std::vector<std::string> found;
    const std::string prefix = fs::path(dest).filename().string() + ".partial-";
    for (const auto& e : fs::directory_iterator(fs::path(dest).parent_path())) {
        if (e.path().filename().string().rfind(prefix, 0) == 0) {
            found.push_back(e.path().string());
        }
    }
    return found;
}

// Waits until the bake has created its temporary file (its writer is open), at most 30 s.
bool waitForTemporary(const std::string& dest)
{
    const auto until = Clock::now() + std::chrono::seconds(30);
    while (Clock::now() < until) {
        if (!temporariesOf(dest).empty()) {
            return true;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return false;
}

void copyFile(const std::string& from, const std::string& to)
{
    fs::copy_file(from, to, fs::copy_options::overwrite_existing);
}

} // namespace

TEST_CASE("A bake interrupted with SIGINT or SIGTERM stops within a second and leaves nothing",
          "[apps][faults]")
{
    const std::string scene = exampleScene("faults-example");
    for (const int signal : {SIGINT, SIGTERM}) {
        INFO("signal " << signal);
        const std::string dest = tmpPath("interrupted.dtex"), log = tmpPath("interrupted.log");
        fs::remove(dest);
        Process bake({"bake", scene, "-o", dest, "--resolution", "384", "384"}, log);
        REQUIRE(waitForTemporary(dest));
        std::this_thread::sleep_for(std::chrono::milliseconds(150));
        const auto sent = Clock::now();
        ::kill(bake.pid, signal);
        const int code = bake.wait();
        const double seconds = std::chrono::duration<double>(Clock::now() - sent).count();
        CHECK(code == 128 + signal);
        CHECK(seconds < 1.5);
        CHECK(!fs::exists(dest));
        CHECK(temporariesOf(dest).empty());
        const std::string text = readText(log);
        CHECK(text.find("dsm: interrupted\n") != std::string::npos);
        CHECK(text.find("dsm: interrupted") == text.rfind("dsm: interrupted")); // one line
    }
}

TEST_CASE("A bake killed at any point leaves the previous map or the new one, never a partial one; the next bake "
          "removes its temporary file",
          "[apps][faults]")
{
    const std::string scene = exampleScene("faults-example");
    const std::string previous = tmpPath("killed-previous.dtex"), complete = tmpPath("killed-complete.dtex");
    REQUIRE(runDsm("bake '" + scene + "' -o '" + previous + "' --resolution 64 64 --samples 1 -q").code == 0);
    // The complete new map, and how long it takes (the kill points are fractions of it).
    const auto start = Clock::now();
    REQUIRE(runDsm("bake '" + scene + "' -o '" + complete + "' --resolution 160 160 --samples 2 -q").code == 0);
    const double solo = std::chrono::duration<double>(Clock::now() - start).count();
    const std::string previousBytes = readText(previous), completeBytes = readText(complete);
    REQUIRE(previousBytes != completeBytes);
    const std::string dest = tmpPath("killed.dtex");
    int sawPrevious = 0, sawComplete = 0;
    // Early (as soon as the writer exists), half way, near the end, and around the rename.
    for (const double fraction : {0.0, 0.5, 0.85, 0.95, 1.0, 1.05, 1.1, 1.2}) {
        INFO("killed at " << fraction << " of " << solo << " s");
        copyFile(previous, dest);
        for (const std::string& t : temporariesOf(dest)) {
            fs::remove(t);
        }
        const auto begun = Clock::now();
        Process bake({"bake", scene, "-o", dest, "--resolution", "160", "160", "--samples", "2", "-q"},
                     tmpPath("killed.log"));
        if (fraction == 0.0) {
            REQUIRE(waitForTemporary(dest));
        } else {
            std::this_thread::sleep_until(begun + std::chrono::duration<double>(fraction * solo));
        }
        ::kill(bake.pid, SIGKILL);
        bake.wait();
        const std::string now = readText(dest);
        const bool isPrevious = now == previousBytes, isComplete = now == completeBytes;
        CHECK((isPrevious || isComplete));
        sawPrevious += isPrevious;
        sawComplete += isComplete;
        // A temporary file left behind is removed, and said, by the next bake to the path.
        const bool left = !temporariesOf(dest).empty();
        const RunResult next = runDsm("bake '" + scene + "' -o '" + dest + "' --resolution 16 16 --samples 1 -q");
        CHECK(next.code == 0);
        CHECK(temporariesOf(dest).empty());
        if (left) {
            CHECK(next.err.find("left by a bake that was killed") != std::string::npos);
        }
    }
    CHECK(sawPrevious > 0); // the kill points did land before the rename
}

TEST_CASE("A bake that fills its file size limit says so, naming the file, and leaves nothing", "[apps][faults]")
{
    const std::string scene = exampleScene("faults-example");
    const std::string dest = tmpPath("too-large.dtex"), log = tmpPath("too-large.log");
    fs::remove(dest);
    // RLIMIT_FSIZE of 64 KiB: the 128^2 map is several hundred KiB.
    Process bake({"bake", scene, "-o", dest, "--resolution", "128", "128", "--samples", "2", "-q"}, log, 64 * 1024);
    CHECK(bake.wait() == 1);
    const std::string text = readText(log);
    INFO(text);
    CHECK(lineCount(text) == 1);
    CHECK(text.find("too-large.dtex") != std::string::npos);
    CHECK(text.find("File too large") != std::string::npos);
    CHECK(!fs::exists(dest));
    CHECK(temporariesOf(dest).empty());
}

TEST_CASE("An unwritable destination is refused before any ray is traced", "[apps][faults]")
{
    const std::string scene = exampleScene("faults-example");
    const std::string folderAsOutput = tmpPath("a-folder.dtex");
    fs::create_directories(folderAsOutput);
    RunResult r = runDsm("bake '" + scene + "' -o '" + folderAsOutput + "'");
    CHECK(r.code == 1);
    CHECK(r.err == "dsm: cannot write '" + folderAsOutput + "': it is a folder\n");
    r = runDsm("bake '" + scene + "' -o '" + tmpPath("missing/folder/map.dtex") + "'");
    CHECK(r.code == 1);
    CHECK(r.err.find("does not exist") != std::string::npos);
    {
        // Root writes into read-only folders: as root (CI), the bake runs as nobody.
        const std::string readOnly = tmpPath("read-only");
        fs::create_directories(readOnly);
        fs::permissions(readOnly, fs::perms::owner_read | fs::perms::owner_exec | fs::perms::group_read |
                                      fs::perms::group_exec | fs::perms::others_read | fs::perms::others_exec);
        const std::string launcher = ::geteuid() == 0 ? "setpriv --reuid=65534 --regid=65534 --clear-groups" : "";
        REQUIRE(runDsm("--version", "", "", launcher).code == 0); // nobody can run dsm and read the build
        r = runDsm("bake '" + scene + "' -o '" + readOnly + "/map.dtex'", "", "", launcher);
        CHECK(r.code == 1);
        CHECK(r.err.find("cannot create a file in") != std::string::npos);
        CHECK(r.out.empty());
        CHECK(fs::is_empty(readOnly));
        fs::permissions(readOnly, fs::perms::owner_all);
    }
    // A size that cannot fit is refused at once.
    const std::string wide = tmpPath("wide.json");
    writeText(wide, R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "size": [4, 4]},
        "map": {"resolution": [65536, 65536], "samples": 64, "filter": {"type": "gaussian", "width": 64}},
        "objects": [{"type": "quad", "center": [0, 0, 0], "size": [1, 1]}]})");
    const auto start = Clock::now();
    r = runDsm("bake '" + wide + "' -o '" + tmpPath("wide.dtex") + "'");
    CHECK(r.code == 1);
    CHECK(std::chrono::duration<double>(Clock::now() - start).count() < 5.0);
    CHECK(!fs::exists(tmpPath("wide.dtex")));
}

TEST_CASE("Two bakes to one path at once: the map is one of the two, whole", "[apps][faults]")
{
    const std::string scene = exampleScene("faults-example");
    // Two different scenes: the example, and the example with a fainter sphere.
    std::string text = readText(scene);
    const std::string other = fs::path(scene).parent_path().string() + "/faint-sphere.json";
    REQUIRE(text.find("\"opacity\": 0.6") != std::string::npos);
    text.replace(text.find("\"opacity\": 0.6"), 14, "\"opacity\": 0.2");
    writeText(other, text);
    const std::string a = tmpPath("solo-a.dtex"), b = tmpPath("solo-b.dtex"), both = tmpPath("both.dtex");
    const std::string args = " --resolution 128 128 --samples 2 -q";
    REQUIRE(runDsm("bake '" + scene + "' -o '" + a + "'" + args).code == 0);
    REQUIRE(runDsm("bake '" + other + "' -o '" + b + "'" + args).code == 0);
    const std::string aBytes = readText(a), bBytes = readText(b);
    REQUIRE(aBytes != bBytes);
    for (int round = 0; round < 3; ++round) {
        fs::remove(both);
        Process first({"bake", scene, "-o", both, "--resolution", "128", "128", "--samples", "2", "-q"},
                      tmpPath("both-1.log"));
        Process second({"bake", other, "-o", both, "--resolution", "128", "128", "--samples", "2", "-q"},
                       tmpPath("both-2.log"));
        CHECK(first.wait() == 0);
        CHECK(second.wait() == 0);
        const std::string now = readText(both);
        CHECK((now == aBytes || now == bBytes));
        CHECK(temporariesOf(both).empty());
    }
}

TEST_CASE("Lookups keep answering from the map they opened while a bake renames another over it",
          "[apps][faults]")
{
    const std::string scene = exampleScene("faults-example");
    const std::string a = tmpPath("reader-a.dtex"), b = tmpPath("reader-b.dtex"), live = tmpPath("reader-live.dtex");
    REQUIRE(runDsm("bake '" + scene + "' -o '" + a + "' --resolution 96 96 --samples 1 -q").code == 0);
    REQUIRE(runDsm("bake '" + scene + "' -o '" + b + "' --resolution 96 96 --samples 1 --epsilon 0 -q").code == 0);
    copyFile(a, live);
    dsm::DeepShadowMapOptions options;
    options.cacheBytes = 1; // a tile at a time: every lookup of another tile reads the file again
    const dsm::DeepShadowMap reference(a), opened(live, options);
    std::vector<dsm::Vec3> points;
    for (int i = 0; i < 400; ++i) {
        points.emplace_back(-2.5 + 5.0 * (i % 20) / 19.0, 0.05, -2.5 + 5.0 * (i / 20) / 19.0);
    }
    std::atomic<bool> stop{false};
    std::atomic<int> replaced{0};
    std::thread writer([&] {
        // What a bake does at its end: a complete file renamed over the path.
        for (int i = 0; !stop; ++i) {
            const std::string temp = live + ".partial-test";
            copyFile(i % 2 ? a : b, temp);
            fs::rename(temp, live);
            ++replaced;
        }
    });
    dsm::LookupOptions lookup;
    dsm::LookupContext context, referenceContext;
    int mismatches = 0, lookups = 0;
    const auto until = Clock::now() + std::chrono::milliseconds(1500);
    while (Clock::now() < until) {
        for (const dsm::Vec3& p : points) {
            mismatches += opened.visibility(p, lookup, context) != reference.visibility(p, lookup, referenceContext);
            ++lookups;
        }
    }
    stop = true;
    writer.join();
    INFO(lookups << " lookups while the map was replaced " << replaced << " times");
    CHECK(replaced > 10);
    CHECK(mismatches == 0);
}

TEST_CASE("A corrupt VDB whose reader asks for gigabytes is refused at once, with a small footprint", "[apps][faults]")
{
    // Found by dsm_fuzz_vdb: one garbage size field makes OpenVDB's reader allocate and clear
    // 5 GB (20 s) before it fails. The scene loader caps what the read may take.
    const std::string scene = tmpPath("hostile-vdb.json");
    writeText(scene, std::string(R"({"light": {"from": [0, 10, 0], "to": [0, 0, 0], "size": [2, 2]},
        "objects": [{"type": "vdb", "file": ")") + DSM_FUZZ_CORPUS_DIR + "/vdb/crash-openvdb-blosc-size.vdb\"}]}");
    const auto start = Clock::now();
    const RunResult r = runDsm("bake '" + scene + "' -o '" + tmpPath("hostile-vdb.dtex") + "'");
    CHECK(r.code == 1);
    CHECK(lineCount(r.err) == 1);
    CHECK(r.err.find("more than a file of its size can hold") != std::string::npos);
    CHECK(std::chrono::duration<double>(Clock::now() - start).count() < 10.0);
    CHECK(!fs::exists(tmpPath("hostile-vdb.dtex")));
}

TEST_CASE("A point light's bake killed at any point, during any face or the image set, leaves the previous map or "
          "the new one; the next bake removes every face's temporary file",
          "[apps][faults][point]")
{
    const std::string scene = tmpPath("killed-point.json");
    writeText(scene, R"({"light": {"type": "point", "from": [0.3, 0.2, -0.1]},
                         "map": {"resolution": 224, "samples": 4},
                         "objects": [{"type": "sphere", "center": [0.3, 0.2, -0.1], "radius": 1, "opacity": 0.4}]})");
    const std::string previous = tmpPath("killed-point-previous.dtex"), complete = tmpPath("killed-point-complete.dtex");
    REQUIRE(runDsm("bake '" + scene + "' -o '" + previous + "' --resolution 32 32 --samples 1 -q").code == 0);
    const auto start = Clock::now();
    REQUIRE(runDsm("bake '" + scene + "' -o '" + complete + "' -q").code == 0);
    const double solo = std::chrono::duration<double>(Clock::now() - start).count();
    const std::string previousBytes = readText(previous), completeBytes = readText(complete);
    const std::string dest = tmpPath("killed-point.dtex");
    int sawPrevious = 0, sawLeft = 0;
    // In the first face, in later ones, while the faces go into the image set, around the rename.
    for (const double fraction : {0.0, 0.2, 0.5, 0.8, 0.95, 1.0, 1.1}) {
        INFO("killed at " << fraction << " of " << solo << " s");
        copyFile(previous, dest);
        for (const std::string& t : temporariesOf(dest)) {
            fs::remove(t);
        }
        const auto begun = Clock::now();
        Process bake({"bake", scene, "-o", dest, "-q"}, tmpPath("killed-point.log"));
        if (fraction == 0.0) {
            REQUIRE(waitForTemporary(dest));
        } else {
            std::this_thread::sleep_until(begun + std::chrono::duration<double>(fraction * solo));
        }
        ::kill(bake.pid, SIGKILL);
        bake.wait();
        const std::string now = readText(dest);
        CHECK((now == previousBytes || now == completeBytes));
        sawPrevious += now == previousBytes;
        const bool left = !temporariesOf(dest).empty();
        sawLeft += left;
        const RunResult next = runDsm("bake '" + scene + "' -o '" + dest + "' --resolution 32 32 --samples 1 -q");
        CHECK(next.code == 0);
        CHECK(temporariesOf(dest).empty());
        if (left) {
            CHECK(next.err.find("left by a bake that was killed") != std::string::npos);
        }
    }
    CHECK(sawPrevious > 0);
    CHECK(sawLeft > 0); // some kills did land while faces were being written
}
