// `import dsm`: the reader (dsm.Map: info, vectorised lookups on every core, pixels, slices)
// and the bake (dsm.bake from a scene file or a dict) for Python and NumPy, with the command
// line's one-line messages as exceptions under dsm.Error. Lookups take their defaults from
// io/LookupRequest.h and bakes go through pipeline/BakePipeline.h, as the command line's do:
// the same request gives the same numbers and the same bytes (tests/python/test_parity.py).

#include "core/Error.h"
#include "core/Strings.h"
#include "core/Threads.h"
#include "io/DeepShadowMap.h"
#include "io/LookupRequest.h"
#include "pipeline/BakePipeline.h"
#include "pipeline/OutputPath.h"
#include "scene/SceneFile.h"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

namespace py = pybind11;

namespace {

using Points = py::array_t<double, py::array::c_style | py::array::forcecast>;

// A path argument: str, bytes or any os.PathLike (pathlib.Path), as open() takes.
std::string fspath(const py::object& path)
{
    const py::object p = py::module_::import("os").attr("fspath")(path);
    if (py::isinstance<py::bytes>(p)) {
        return p.cast<std::string>();
    }
    return py::str(p);
}

// The lookup the keywords ask for, with dsm lookup's defaults for what they leave out.
dsm::LookupOptions lookupOptions(const dsm::DeepShadowMap& map, const std::optional<std::string>& filter,
                                 const std::optional<double>& width, const std::optional<double>& bias,
                                 double footprint)
{
    dsm::LookupRequest request;
    request.filter = filter.value_or("");
    request.width = width.value_or(0.0);
    if (width && !(*width > 0.0 && std::isfinite(*width))) {
        throw dsm::ArgumentError(dsm::formatted("width is %g; expected a finite width > 0 in pixels", *width));
    }
    request.bias = bias;
    request.footprint = footprint;
    return dsm::lookupOptionsFor(&map, request);
}

class Map
{
public:
    Map(const py::object& path, std::optional<std::size_t> cacheBytes, const py::object& image)
    {
        dsm::DeepShadowMapOptions options;
        if (cacheBytes) {
            options.cacheBytes = *cacheBytes;
        }
        if (!image.is_none()) {
            options.image = py::str(image);
        }
        mMap = std::make_unique<dsm::DeepShadowMap>(fspath(path), options);
    }

    const dsm::DeepShadowMap& map() const { return *mMap; }

    py::dict info() const
    {
        const dsm::DeepShadowMap& m = *mMap;
        const dsm::DtexHeader& h = m.header();
        auto matrix = [](const dsm::Matrix4& x) {
            py::array_t<double> a({4, 4});
            auto r = a.mutable_unchecked<2>();
            for (int i = 0; i < 4; ++i) {
                for (int j = 0; j < 4; ++j) {
                    r(i, j) = x.m[i][j];
                }
            }
            return a;
        };
        py::dict metadata;
        for (const auto& [key, value] : m.metadata()) {
            metadata[py::str(key)] = value;
        }
        std::uint64_t nodes = 0;
        for (int t = 0; t < m.source().tileCount(); ++t) {
            nodes += m.source().entry(t).nodeCount;
        }
        py::dict d;
        d["path"] = m.path();
        d["width"] = m.width();
        d["height"] = m.height();
        d["channels"] = m.channels();
        d["tile_size"] = py::make_tuple(h.tileWidth, h.tileHeight);
        d["encoding"] = h.valueEncoding == dsm::ValueEncoding::Float16 ? "float16" : "float32";
        d["interpretation"] = m.interpretation() == dsm::Interpretation::Discrete ? "discrete" : "continuous";
        d["epsilon"] = m.epsilon();
        d["world_to_light"] = matrix(m.worldToLight());
        d["light_to_raster"] = matrix(m.lightToRaster());
        d["metadata"] = metadata;
        d["nodes"] = nodes;
        d["nodes_per_pixel"] = double(nodes) / (double(m.width()) * m.height());
        d["cube_map"] = m.isCubeMap();
        d["mip_levels"] = m.mipLevels();
        return d;
    }

    // (N, 3) world points (and normals) to (N,) or (N, 3) float32, on every core without the GIL.
    py::array visibility(const Points& points, const std::optional<Points>& normals,
                         const std::optional<std::string>& filter, const std::optional<double>& width,
                         std::optional<double> bias, double footprint, int threads,
                         const std::optional<bool>& autoBias) const
    {
        auto shapeOf = [](const Points& a) {
            std::ostringstream shape;
            for (py::ssize_t k = 0; k < a.ndim(); ++k) {
                shape << (k ? ", " : "") << a.shape(k);
            }
            return shape.str();
        };
        if (points.ndim() != 2 || points.shape(1) != 3) {
            throw py::value_error("points: expected an (N, 3) array of world points, got shape (" + shapeOf(points) +
                                  ")");
        }
        const std::size_t n = static_cast<std::size_t>(points.shape(0));
        const double* q = nullptr;
        if (normals) {
            if (normals->ndim() != 2 || normals->shape(1) != 3 || normals->shape(0) != points.shape(0)) {
                throw py::value_error("normals: expected an (N, 3) array, one normal per point, got shape (" +
                                      shapeOf(*normals) + ") for " + std::to_string(n) + " points");
            }
            q = normals->data();
            for (std::size_t k = 0; k < 3 * n; ++k) {
                if (!std::isfinite(q[k])) {
                    throw py::value_error("normals: row " + std::to_string(k / 3) + " is not finite");
                }
            }
        }
        // auto_bias (the module's first keyword for it): True, the map's own bias whatever bias
        // says; False, a fixed bias (0 unless given).
        if (autoBias) {
            bias = *autoBias ? std::nullopt : std::optional<double>(bias.value_or(0.0));
        }
        const dsm::LookupOptions options = lookupOptions(*mMap, filter, width, bias, footprint);
        const bool rgb = mMap->channels() == 3;
        py::array_t<float> out = rgb ? py::array_t<float>({py::ssize_t(n), py::ssize_t(3)})
                                     : py::array_t<float>({py::ssize_t(n)});
        const double* p = points.data();
        for (std::size_t k = 0; k < 3 * n; ++k) { // a NaN point is a bug upstream, not a lit point
            if (!std::isfinite(p[k])) {
                throw py::value_error("points: row " + std::to_string(k / 3) + " is not finite");
            }
        }
        float* o = out.mutable_data();
        {
            py::gil_scoped_release release;
            lookupAll(options, n, p, q, rgb, threads, o);
        }
        return std::move(out);
    }

    // A cube map's per-pixel calls would read face +x alone: refused, naming the way.
    void refuseCubeMap(const char* what) const
    {
        if (mMap->isCubeMap()) {
            throw dsm::ArgumentError(std::string(what) + ": " + mMap->path() +
                                     " is a point light's six cube faces: open one face with dsm.Map(path, "
                                     "image='+x') (or -x, +y, -y, +z, -z)");
        }
    }

    py::tuple pixel(int i, int j) const
    {
        refuseCubeMap("pixel");
        const dsm::VisibilityFunction f = mMap->pixelFunction(i, j);
        const int channels = mMap->channels();
        py::array_t<float> depths({py::ssize_t(f.size())});
        py::array_t<float> values = channels == 1 ? py::array_t<float>({py::ssize_t(f.size())})
                                                  : py::array_t<float>({py::ssize_t(f.size()), py::ssize_t(3)});
        float* d = depths.mutable_data();
        float* v = values.mutable_data();
        for (std::size_t k = 0; k < f.size(); ++k) {
            d[k] = f.depth(k);
            for (int c = 0; c < channels; ++c) {
                v[k * static_cast<std::size_t>(channels) + static_cast<std::size_t>(c)] = f.value(k, c);
            }
        }
        return py::make_tuple(depths, values);
    }

    // V of every pixel at one light-space depth: (H, W) or (H, W, 3).
    py::array slice(double depth, int threads) const
    {
        if (!std::isfinite(depth)) {
            throw py::value_error("depth must be finite");
        }
        refuseCubeMap("slice");
        const int w = mMap->width(), h = mMap->height(), channels = mMap->channels();
        py::array_t<float> out = channels == 1 ? py::array_t<float>({h, w}) : py::array_t<float>({h, w, 3});
        float* o = out.mutable_data();
        {
            py::gil_scoped_release release;
            std::atomic<int> nextRow{0};
            std::exception_ptr error;
            std::mutex mutex;
            dsm::runOnThreads(std::min(h, dsm::threadsFor(threads)), [&] {
                try {
                    dsm::LookupContext context;
                    for (int j = nextRow++; j < h; j = nextRow++) {
                        for (int i = 0; i < w; ++i) {
                            mMap->pixelVisibility(i, j, depth,
                                                  o + (static_cast<std::size_t>(j) * w + i) * channels, context);
                        }
                    }
                } catch (...) {
                    std::lock_guard<std::mutex> lock(mutex);
                    error = error ? error : std::current_exception();
                    nextRow = h;
                }
            });
            if (error) {
                std::rethrow_exception(error);
            }
        }
        return std::move(out);
    }

    py::object raster(double x, double y, double depth, const std::optional<std::string>& filter,
                      const std::optional<double>& width, double bias) const
    {
        if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(depth)) {
            throw py::value_error("x, y and depth must be finite");
        }
        const dsm::LookupOptions options = lookupOptions(*mMap, filter, width, bias, 0.0);
        float v[3] = {1, 1, 1};
        dsm::LookupContext context;
        mMap->lookupRaster(x, y, depth, options, context, v);
        if (mMap->channels() == 1) {
            return py::float_(v[0]);
        }
        return py::make_tuple(v[0], v[1], v[2]);
    }

private:
    void lookupAll(const dsm::LookupOptions& shared, std::size_t n, const double* p, const double* normals, bool rgb,
                   int threads, float* o) const
    {
        constexpr std::size_t CHUNK = 4096;
        std::atomic<std::size_t> next{0};
        std::exception_ptr error;
        std::mutex mutex;
        const int workers = static_cast<int>(
            std::max<std::size_t>(1, std::min<std::size_t>(dsm::threadsFor(threads), (n + CHUNK - 1) / CHUNK)));
        dsm::runOnThreads(workers, [&] {
            try {
                dsm::LookupContext context;
                dsm::LookupOptions options = shared;
                for (std::size_t begin = next.fetch_add(CHUNK); begin < n; begin = next.fetch_add(CHUNK)) {
                    for (std::size_t k = begin; k < std::min(n, begin + CHUNK); ++k) {
                        const double* q = p + 3 * k;
                        if (normals) { // a zero normal: a surface at 45 degrees, as without one
                            options.normal = dsm::Vec3(normals[3 * k], normals[3 * k + 1], normals[3 * k + 2]);
                        }
                        const std::array<float, 3> v =
                            mMap->visibilityRgb(dsm::Vec3(q[0], q[1], q[2]), options, context);
                        if (rgb) {
                            o[3 * k] = v[0], o[3 * k + 1] = v[1], o[3 * k + 2] = v[2];
                        } else {
                            o[k] = v[0];
                        }
                    }
                }
            } catch (...) {
                std::lock_guard<std::mutex> lock(mutex);
                error = error ? error : std::current_exception();
                next = n;
            }
        });
        if (error) {
            std::rethrow_exception(error);
        }
    }

    std::unique_ptr<dsm::DeepShadowMap> mMap;
};

// The scene as JSON text with @a overrides merged into its map block, its name for messages,
// and the folder its relative paths start from.
struct SceneText
{
    std::string text, name, folder;
};

SceneText sceneText(const py::object& scene, py::dict overrides)
{
    const py::module_ json = py::module_::import("json");
    SceneText s;
    py::object data;
    if (py::isinstance<py::dict>(scene)) {
        data = py::module_::import("copy").attr("deepcopy")(scene);
        s.name = "scene dict";
        s.folder = std::filesystem::current_path().string();
    } else {
        const std::string path = fspath(scene);
        std::ifstream in(path);
        if (!in) {
            throw dsm::IoError(path + ": cannot read the scene file: " + std::strerror(errno));
        }
        std::stringstream text;
        text << in.rdbuf();
        s.name = path;
        s.folder = std::filesystem::path(path).parent_path().string();
        if (overrides.empty()) {
            s.text = text.str();
            return s;
        }
        try {
            data = json.attr("loads")(text.str());
        } catch (const py::error_already_set&) {
            s.text = text.str(); // parseScene says what is wrong, with the line and column
            return s;
        }
    }
    if (!overrides.empty()) {
        if (!py::isinstance<py::dict>(data)) {
            throw dsm::SceneError(s.name + ": expected a JSON object");
        }
        py::dict top = data.cast<py::dict>();
        if (!top.contains("map")) {
            top["map"] = py::dict();
        }
        py::dict map = top["map"].cast<py::dict>();
        for (const auto& [key, value] : overrides) {
            map[key] = value;
        }
    }
    s.text = py::str(json.attr("dumps")(data));
    return s;
}

// The map-block keys among Python's keywords that a max_error choice keeps, as the command
// line keeps the knobs given as flags.
dsm::ExplicitKnobs knobsIn(const py::dict& overrides)
{
    dsm::ExplicitKnobs k;
    k.samples = overrides.contains("samples");
    k.volumeStep = overrides.contains("volume_step");
    k.epsilon = overrides.contains("epsilon");
    return k;
}

py::dict bake(const py::object& scene, const py::object& outputPath, const py::object& progress, int threads,
              const std::optional<double>& maxError, const py::object& log, py::kwargs overrides)
{
    const std::string output = fspath(outputPath);
    if (maxError && !(std::isfinite(*maxError) && *maxError >= 1e-4 && *maxError <= 0.5)) {
        throw dsm::ArgumentError(
            dsm::formatted("max_error is %g; expected a finite map error in [0.0001, 0.5]", *maxError));
    }
    dsm::checkOutputPath(output, {".dtex"}, "maps", "output");
    // A scene file as it is loads as dsm bake loads it (its messages, its folder); a dict, or
    // a file with keywords merged into its map block, is parsed from the merged text.
    const bool asFile = !py::isinstance<py::dict>(scene) && overrides.empty();
    const SceneText text = asFile ? SceneText{"", fspath(scene), ""} : sceneText(scene, overrides);
    dsm::Scene loaded = asFile ? dsm::loadScene(text.name) : dsm::parseScene(text.text, text.name, text.folder);
    dsm::BakeRequest request;
    request.output = output;
    request.sceneName = py::isinstance<py::dict>(scene) ? std::string("scene dict")
                        : text.name == "-"             ? std::string("standard input")
                                                       : std::filesystem::path(text.name).filename().string();
    request.threads = threads;
    request.maxError = maxError.value_or(0.0);
    request.fixedKnobs = knobsIn(overrides);
    std::atomic<bool> cancel{false};
    request.cancel = &cancel;

    // The bake runs on its own thread; this one keeps the GIL's turns for Ctrl-C (checked every
    // 20 ms) and calls progress with the latest report, so Python code runs on its own thread.
    std::mutex mutex;
    std::condition_variable wake;
    bool done = false, fresh = false;
    dsm::BakeProgress latest;
    std::exception_ptr error;
    dsm::BakeOutcome outcome;
    std::vector<std::string> warnings, lines; // lines: for log, on this thread
    dsm::BakeEvents events;
    auto warned = [&](const char* kind, const std::string& line) {
        std::lock_guard<std::mutex> lock(mutex);
        warnings.push_back(line);
        lines.push_back(kind + line);
    };
    events.note = [&](const std::string& line) { warned("note: ", line); };
    events.warning = [&](const std::string& line) { warned("warning: ", line); };
    if (!log.is_none()) {
        events.detail = [&](const std::string& line) {
            std::lock_guard<std::mutex> lock(mutex);
            lines.push_back(line);
        };
    }
    events.progress = [&](const dsm::BakeProgress& p) {
        std::lock_guard<std::mutex> lock(mutex);
        latest = p;
        fresh = true;
    };
    std::thread worker([&] {
        try {
            outcome = dsm::bakeScene(loaded, request, events);
        } catch (...) {
            error = std::current_exception();
        }
        std::lock_guard<std::mutex> lock(mutex);
        done = true;
        wake.notify_all();
    });
    bool interrupted = false;
    std::optional<py::error_already_set> callbackError;
    for (;;) {
        dsm::BakeProgress report;
        bool report_ = false, finished = false;
        std::vector<std::string> said;
        {
            py::gil_scoped_release release;
            std::unique_lock<std::mutex> lock(mutex);
            wake.wait_for(lock, std::chrono::milliseconds(20), [&] { return done; });
            finished = done;
            report_ = fresh;
            report = latest;
            fresh = false;
            said.swap(lines);
        }
        if (!interrupted && !callbackError && PyErr_CheckSignals() != 0) {
            interrupted = true; // KeyboardInterrupt is set; stop the bake and raise it after
            cancel = true;
        }
        for (std::size_t k = 0; k < said.size() && !log.is_none() && !interrupted && !callbackError; ++k) {
            try {
                log(said[k]);
            } catch (py::error_already_set& e) {
                callbackError = std::move(e);
                cancel = true;
            }
        }
        if (report_ && !progress.is_none() && !interrupted && !callbackError) {
            try {
                progress(report.bucketsDone, report.bucketsTotal, report.seconds);
            } catch (py::error_already_set& e) {
                callbackError = std::move(e); // the callback's own exception stops the bake
                cancel = true;
            }
        }
        if (finished) {
            break;
        }
    }
    {
        py::gil_scoped_release release;
        worker.join();
    }
    if (callbackError) {
        throw *callbackError;
    }
    if (interrupted) {
        throw py::error_already_set(); // the KeyboardInterrupt PyErr_CheckSignals set
    }
    if (error) {
        std::rethrow_exception(error);
    }
    // dsm bake --json's summary, the same keys and values.
    py::dict d = py::module_::import("json").attr("loads")(dsm::bakeSummaryJson(outcome));
    d["resolution"] = py::tuple(d["resolution"]);
    d["warnings"] = warnings;
    return d;
}

} // namespace

PYBIND11_MODULE(dsm, m)
{
    m.doc() = "Deep shadow maps: open DTEX maps and look up visibility (dsm.Map), bake scenes (dsm.bake).";
    m.attr("__version__") = DSM_VERSION_STRING;
    m.attr("CUBE_FACES") = dsm::CUBE_FACES;

    // The command line's exceptions, each with its one-line message, under dsm.Error; a bad
    // argument is also a Python ValueError, an I/O failure an OSError.
    static py::exception<dsm::Error> error(m, "Error");
    static py::exception<dsm::FormatError> formatError(m, "FormatError", error.ptr());
    static py::exception<dsm::SceneError> sceneError(m, "SceneError", error.ptr());
    static py::exception<dsm::InterruptedError> interruptedError(m, "InterruptedError", error.ptr());
    const py::object builtins = py::module_::import("builtins");
    const py::object valueType = py::reinterpret_steal<py::object>(PyErr_NewException(
        "dsm.ValueError", py::make_tuple(error, builtins.attr("ValueError")).ptr(), nullptr));
    const py::object ioType = py::reinterpret_steal<py::object>(
        PyErr_NewException("dsm.IoError", py::make_tuple(error, builtins.attr("OSError")).ptr(), nullptr));
    m.attr("ValueError") = valueType;
    m.attr("IoError") = ioType;
    static PyObject* valueError = valueType.ptr();
    static PyObject* ioError = ioType.ptr();
    Py_INCREF(valueError);
    Py_INCREF(ioError);
    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) {
                std::rethrow_exception(p);
            }
        } catch (const dsm::FormatError& e) {
            formatError(e.what());
        } catch (const dsm::SceneError& e) {
            sceneError(e.what());
        } catch (const dsm::InterruptedError& e) {
            interruptedError(e.what());
        } catch (const dsm::ValueError& e) {
            PyErr_SetString(valueError, e.what());
        } catch (const dsm::IoError& e) {
            PyErr_SetString(ioError, e.what());
        } catch (const dsm::Error& e) {
            error(e.what());
        }
    });

    py::class_<Map>(m, "Map", "An open deep shadow map (io/DeepShadowMap.h); lookups are thread-safe.")
        .def(py::init<const py::object&, std::optional<std::size_t>, const py::object&>(), py::arg("path"),
             py::arg("cache_bytes") = py::none(), py::arg("image") = py::none(),
             "Opens and validates the map at path (str or os.PathLike); image: a name or index of an image set "
             "(None: the "
             "first, or a point light's cube map).")
        .def_property_readonly("info", &Map::info, "size, channels, encoding, interpretation, epsilon, the light "
                                                   "matrices (4 x 4 arrays), metadata and node statistics")
        .def_property_readonly("width", [](const Map& self) { return self.map().width(); })
        .def_property_readonly("height", [](const Map& self) { return self.map().height(); })
        .def_property_readonly("channels", [](const Map& self) { return self.map().channels(); })
        .def("visibility", &Map::visibility, py::arg("points"), py::arg("normals") = py::none(),
             py::arg("filter") = py::none(), py::arg("width") = py::none(), py::arg("bias") = py::none(),
             py::arg("footprint") = 0.0, py::arg("threads") = 0, py::arg("auto_bias") = py::none(),
             "Filtered visibility at an (N, 3) array of world points: (N,) float32, or (N, 3) for an RGB "
             "map, with dsm lookup's defaults. normals: an (N, 3) array of surface normals that slope-scale "
             "the map's own self-shadowing bias (a zero row: a surface at 45 degrees). filter: 'box', "
             "'triangle' or 'gaussian' (default: the map's lookup filter), width in pixels (default: that "
             "filter's, or 2 for a named one). bias: a fixed depth bias; None (the default) uses the map's "
             "own bias per point, as dsm lookup does; pass 0 for points inside volumes. auto_bias=True "
             "forces the map's bias, False a fixed one. footprint: a world radius for a mip-mapped map. Runs "
             "on threads (0: every core) without the GIL. A non-finite point is a ValueError naming its row.")
        .def("pixel", &Map::pixel, py::arg("i"), py::arg("j"),
             "Pixel (i, j)'s stored function: (depths, values) float32 arrays.")
        .def("slice", &Map::slice, py::arg("depth"), py::arg("threads") = 0,
             "V of every pixel at one light-space depth: an (H, W) or (H, W, 3) float32 array.")
        .def("raster", &Map::raster, py::arg("x"), py::arg("y"), py::arg("depth"), py::arg("filter") = py::none(),
             py::arg("width") = py::none(), py::arg("bias") = 0.0,
             "Filtered visibility at raster position (x, y) and light-space depth: a float, or (r, g, b).")
        .def("__repr__", [](const Map& self) {
            std::ostringstream os;
            os << "dsm.Map('" << self.map().path() << "', " << self.map().width() << " x " << self.map().height()
               << ", " << self.map().channels() << (self.map().channels() == 1 ? " channel)" : " channels)");
            return os.str();
        });

    m.def("bake", &bake, py::arg("scene"), py::arg("output"), py::arg("progress") = py::none(),
          py::arg("threads") = 0, py::arg("max_error") = py::none(), py::arg("log") = py::none(),
          "Bakes scene (a scene file's path, or a dict in its schema) into output (str or os.PathLike), "
          "through the same pipeline as dsm bake (automatic volume steps, mip levels, the same bytes). "
          "Keyword overrides are map-block keys (samples=, epsilon=, volume_step=, resolution=, filter=, "
          "...). max_error=E chooses samples, volume step and epsilon for a map error E (p99) from pilot "
          "bakes, as dsm bake --max-error does, keeping the knobs given as keywords. progress(done, total, "
          "seconds) is called on this thread as buckets finish; log(line) with each line dsm bake prints "
          "on standard error without its 'dsm: ' (notes, warnings, volume steps, max_error's pilots). Ctrl-C stops the bake and leaves no file. "
          "Returns dsm bake --json's summary as a dict, with the warnings under 'warnings'.");
}
