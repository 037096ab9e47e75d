#include "core/Error.h"
#include "core/InputFile.h"

#include <catch2/catch.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <sys/stat.h>
#include <thread>
#include <unistd.h>

using namespace dsm;

namespace {

namespace fs = std::filesystem;

// A scratch folder of this process, removed at the end of the case.
struct Scratch
{
    fs::path dir = fs::path(DSM_TEST_TMP_DIR) / ("input_" + std::to_string(::getpid()));
    Scratch()
    {
        fs::remove_all(dir);
        fs::create_directories(dir);
    }
    ~Scratch() { fs::remove_all(dir); }
    std::string file(const std::string& name, const std::string& content) const
    {
        const std::string path = (dir / name).string();
        std::ofstream(path, std::ios::binary) << content;
        return path;
    }
};

template <class F> std::string ioErrorOf(F&& f)
{
    try {
        f();
    } catch (const IoError& e) {
        return e.what();
    }
    return "(no IoError)";
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

} // namespace

TEST_CASE("Input files: a regular file or a symlink to one is read whole", "[core][files]")
{
    Scratch s;
    const std::string path = s.file("scene.json", "{\"light\": 1}");
    CHECK(checkInputFile(path, "scene file") == 12);
    CHECK(readInputFile(path, "scene file", 1000) == "{\"light\": 1}");
    const std::string link = (s.dir / "link.json").string();
    fs::create_symlink(path, link);
    CHECK(readInputFile(link, "scene file", 1000) == "{\"light\": 1}");
    CHECK(readInputFile(s.file("empty.json", ""), "scene file", 1000).empty());
}

TEST_CASE("Input files: missing files, directories and devices are named, before any read", "[core][files]")
{
    Scratch s;
    const std::string missing = (s.dir / "none.obj").string();
    for (const std::string& msg : {ioErrorOf([&] { checkInputFile(missing, "mesh"); }),
                                   ioErrorOf([&] { readInputFile(missing, "mesh", 100); })}) {
        CHECK(contains(msg, "cannot open mesh '" + missing + "': No such file"));
    }
    const std::string dir = s.dir.string();
    CHECK(contains(ioErrorOf([&] { checkInputFile(dir, "mesh"); }), "it is a directory"));
    CHECK(contains(ioErrorOf([&] { readInputFile(dir, "scene file", 100); }), "it is a directory"));
    // A device would be read forever: /dev/zero is refused, not opened.
    CHECK(contains(ioErrorOf([&] { checkInputFile("/dev/zero", "volume file"); }), "not a regular file"));
    CHECK(contains(ioErrorOf([&] { readInputFile("/dev/zero", "scene file", 100); }), "not a regular file or pipe"));
    const std::string link = (s.dir / "zero.vdb").string();
    fs::create_symlink("/dev/zero", link);
    CHECK(contains(ioErrorOf([&] { checkInputFile(link, "volume file"); }), "not a regular file"));
}

TEST_CASE("Input files: a size limit is enforced on files and on pipes", "[core][files]")
{
    Scratch s;
    const std::string big = s.file("big.json", std::string(2000, ' '));
    CHECK(contains(ioErrorOf([&] { checkInputFile(big, "scene file", 1000); }), "more than the"));
    CHECK(contains(ioErrorOf([&] { readInputFile(big, "scene file", 1000); }), "more than the"));

    // A pipe cannot be opened by the loaders whose library reads the file itself (they
    // would block), but a scene may come through one, up to the limit.
    const std::string fifo = (s.dir / "scene.fifo").string();
    REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
    CHECK(contains(ioErrorOf([&] { checkInputFile(fifo, "mesh"); }), "not a regular file"));
    for (const std::size_t bytes : {std::size_t(20), std::size_t(150)}) {
        // Few bytes: the pipe's buffer takes them all, so the writer never waits on the reader.
        std::thread writer([&] { std::ofstream(fifo, std::ios::binary) << std::string(bytes, 'x'); });
        std::string text, msg;
        try {
            text = readInputFile(fifo, "scene file", 100);
        } catch (const IoError& e) {
            msg = e.what();
        }
        writer.join();
        if (bytes <= 100) {
            CHECK(text == std::string(bytes, 'x'));
        } else {
            CHECK(contains(msg, "more than the"));
        }
    }
}

TEST_CASE("Input files: an unreadable file is named with the reason", "[core][files]")
{
    if (::geteuid() == 0) {
        SUCCEED("running as root: permissions do not stop reading");
        return;
    }
    Scratch s;
    const std::string path = s.file("locked.obj", "v 0 0 0\n");
    fs::permissions(path, fs::perms::none);
    CHECK(contains(ioErrorOf([&] { checkInputFile(path, "mesh"); }), "Permission denied"));
}
