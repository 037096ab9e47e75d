// The C API (include/dsm/dsm.h) over io/'s DeepShadowMap: handles own the C++ objects, and
// every exception becomes a status and this thread's last error message.

#include "dsm/dsm.h"

#include "core/Error.h"
#include "core/Threads.h"
#include "io/DeepShadowMap.h"
#include "io/LookupRequest.h"

#include <array>
#include <atomic>
#include <cmath>
#include <exception>
#include <memory>
#include <mutex>
#include <new>
#include <string>
#include <vector>

struct dsm_map
{
    std::unique_ptr<dsm::DeepShadowMap> map;
};

struct dsm_context
{
    dsm::LookupContext context;
};

namespace {

thread_local std::string gLastError;

dsm_status fail(dsm_status status, const std::string& message)
{
    gLastError = message;
    return status;
}

// Runs @a body, turning what it throws into a status and this thread's message.
template <class Body> dsm_status guarded(const Body& body)
{
    try {
        gLastError.clear();
        body();
        return DSM_OK;
    } catch (const dsm::IoError& e) {
        return fail(DSM_ERROR_IO, e.what());
    } catch (const dsm::FormatError& e) {
        return fail(DSM_ERROR_FORMAT, e.what());
    } catch (const dsm::ValueError& e) {
        return fail(DSM_ERROR_VALUE, e.what());
    } catch (const std::bad_alloc&) {
        return fail(DSM_ERROR_MEMORY, "out of memory");
    } catch (const std::exception& e) {
        return fail(DSM_ERROR_INTERNAL, e.what());
    } catch (...) {
        return fail(DSM_ERROR_INTERNAL, "an unknown error");
    }
}

void require(bool ok, const char* what)
{
    if (!ok) {
        DSM_THROW(ValueError, what);
    }
}

dsm::LookupOptions toLookup(const dsm_map& map, const dsm_lookup_options* options, const double* normal)
{
    dsm::LookupOptions lookup;
    if (!options) {
        lookup.filter = map.map->recommendedLookupFilter();
        lookup.autoBias = true;
    } else {
        require(options->filter >= DSM_FILTER_BOX && options->filter <= DSM_FILTER_GAUSSIAN,
                "lookup options: filter is not DSM_FILTER_BOX, DSM_FILTER_TRIANGLE or DSM_FILTER_GAUSSIAN");
        const dsm::FilterType type = options->filter == DSM_FILTER_BOX      ? dsm::FilterType::Box
                                     : options->filter == DSM_FILTER_TRIANGLE ? dsm::FilterType::Triangle
                                                                              : dsm::FilterType::Gaussian;
        lookup.filter = dsm::PixelFilter(type, options->width); // checks the width
        require(std::isfinite(options->bias), "lookup options: bias is not finite");
        require(std::isfinite(options->footprint) && options->footprint >= 0.0,
                "lookup options: footprint is not a finite radius >= 0");
        lookup.bias = options->bias;
        lookup.autoBias = options->auto_bias != 0;
        lookup.normal = dsm::Vec3(options->normal[0], options->normal[1], options->normal[2]);
        lookup.footprint = options->footprint;
    }
    if (normal) {
        lookup.normal = dsm::Vec3(normal[0], normal[1], normal[2]);
    }
    require(std::isfinite(lookup.normal.x) && std::isfinite(lookup.normal.y) && std::isfinite(lookup.normal.z),
            "lookup options: the normal is not finite");
    return lookup;
}

} // namespace

extern "C" {

int dsm_api_version(void) { return DSM_API_VERSION; }

const char* dsm_last_error(void) { return gLastError.c_str(); }

dsm_status dsm_map_open(const char* path, const char* image, size_t cacheBytes, dsm_map** out)
{
    return guarded([&] {
        require(path && out, "dsm_map_open: path and out must not be NULL");
        *out = nullptr;
        dsm::DeepShadowMapOptions options;
        options.cacheBytes = cacheBytes == 0 ? dsm::DeepShadowMapOptions::AUTO_CACHE : cacheBytes;
        options.image = image ? image : "";
        auto handle = std::make_unique<dsm_map>();
        handle->map = std::make_unique<dsm::DeepShadowMap>(path, options);
        *out = handle.release();
    });
}

void dsm_map_close(dsm_map* map) { delete map; }

dsm_status dsm_map_info_get(const dsm_map* map, dsm_map_info* out)
{
    return guarded([&] {
        require(map && out, "dsm_map_info_get: map and out must not be NULL");
        const dsm::DeepShadowMap& m = *map->map;
        dsm_map_info info{};
        info.width = m.width();
        info.height = m.height();
        info.channels = m.channels();
        info.tile_width = static_cast<int>(m.header().tileWidth);
        info.tile_height = static_cast<int>(m.header().tileHeight);
        info.interpretation = m.interpretation() == dsm::Interpretation::Discrete ? DSM_DISCRETE : DSM_CONTINUOUS;
        info.epsilon = m.epsilon();
        for (int r = 0; r < 4; ++r) {
            for (int c = 0; c < 4; ++c) {
                info.world_to_light[4 * r + c] = m.worldToLight().m[r][c];
                info.light_to_raster[4 * r + c] = m.lightToRaster().m[r][c];
            }
        }
        info.cube_map = m.isCubeMap() ? 1 : 0;
        info.mip_levels = m.mipLevels();
        info.metadata_count = m.metadata().size();
        *out = info;
    });
}

dsm_status dsm_map_metadata(const dsm_map* map, size_t index, const char** key, const char** value)
{
    return guarded([&] {
        require(map && key && value, "dsm_map_metadata: map, key and value must not be NULL");
        const dsm::DtexMetadata& records = map->map->metadata();
        require(index < records.size(), "dsm_map_metadata: no record of that index (see metadata_count)");
        *key = records[index].first.c_str();
        *value = records[index].second.c_str();
    });
}

dsm_status dsm_map_validate(const dsm_map* map)
{
    return guarded([&] {
        require(map, "dsm_map_validate: map must not be NULL");
        map->map->validateAllTiles();
    });
}

dsm_status dsm_map_recommended_options(const dsm_map* map, dsm_lookup_options* out)
{
    return guarded([&] {
        require(out, "dsm_map_recommended_options: out must not be NULL");
        // The defaults of dsm lookup and Python's Map.visibility (io/LookupRequest.h).
        const dsm::LookupOptions defaults = dsm::lookupOptionsFor(map ? map->map.get() : nullptr, {});
        const dsm::PixelFilter& filter = defaults.filter;
        dsm_lookup_options o{};
        o.filter = filter.type() == dsm::FilterType::Box        ? DSM_FILTER_BOX
                   : filter.type() == dsm::FilterType::Triangle ? DSM_FILTER_TRIANGLE
                                                                : DSM_FILTER_GAUSSIAN;
        o.width = filter.width();
        o.auto_bias = defaults.autoBias ? 1 : 0;
        *out = o;
    });
}

dsm_status dsm_context_create(dsm_context** out)
{
    return guarded([&] {
        require(out, "dsm_context_create: out must not be NULL");
        *out = new dsm_context();
    });
}

void dsm_context_destroy(dsm_context* context) { delete context; }

dsm_status dsm_visibility(const dsm_map* map, dsm_context* context, const dsm_lookup_options* options,
                          const double p[3], const double normal[3], float* out)
{
    return guarded([&] {
        require(map && context && p && out, "dsm_visibility: map, context, p and out must not be NULL");
        require(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]), "dsm_visibility: p is not finite");
        const dsm::LookupOptions lookup = toLookup(*map, options, normal);
        const auto rgb = map->map->visibilityRgb(dsm::Vec3(p[0], p[1], p[2]), lookup, context->context);
        for (int c = 0; c < map->map->channels(); ++c) {
            out[c] = rgb[static_cast<std::size_t>(c)];
        }
    });
}

dsm_status dsm_visibility_array(const dsm_map* map, const dsm_lookup_options* options, size_t count,
                                const double* points, int rgb, int threads, float* out)
{
    return guarded([&] {
        require(map && (count == 0 || (points && out)), "dsm_visibility_array: map, points and out must not be NULL");
        const dsm::LookupOptions lookup = toLookup(*map, options, nullptr);
        // A NaN point is a caller's bug (an uninitialised buffer, a division by zero), not a
        // lit point: refused before any lookup, naming it.
        for (std::size_t k = 0; k < 3 * count; ++k) {
            if (!std::isfinite(points[k])) {
                DSM_THROW(ValueError, "dsm_visibility_array: point " << k / 3 << " is not finite");
            }
        }
        // Chunks of 4096 points handed out in order; each thread its own context.
        constexpr std::size_t CHUNK = 4096;
        std::atomic<std::size_t> next{0};
        std::mutex mutex;
        std::exception_ptr error;
        const int workers = static_cast<int>(std::min<std::size_t>(
            static_cast<std::size_t>(dsm::threadsFor(threads)), (count + CHUNK - 1) / CHUNK + (count == 0)));
        dsm::runOnThreads(workers, [&] {
            try {
                dsm::LookupContext context;
                for (std::size_t begin = next.fetch_add(CHUNK); begin < count; begin = next.fetch_add(CHUNK)) {
                    const std::size_t end = std::min(count, begin + CHUNK);
                    for (std::size_t k = begin; k < end; ++k) {
                        const double* p = points + 3 * k;
                        const std::array<float, 3> v =
                            map->map->visibilityRgb(dsm::Vec3(p[0], p[1], p[2]), lookup, context);
                        if (rgb) {
                            out[3 * k] = v[0];
                            out[3 * k + 1] = v[1];
                            out[3 * k + 2] = v[2];
                        } else {
                            out[k] = map->map->channels() == 1 ? v[0] : (v[0] + v[1] + v[2]) / 3.0f;
                        }
                    }
                }
            } catch (...) {
                std::lock_guard<std::mutex> lock(mutex);
                if (!error) {
                    error = std::current_exception();
                }
                next = count; // the others stop at their next chunk
            }
        });
        if (error) {
            std::rethrow_exception(error);
        }
    });
}

dsm_status dsm_visibility_raster(const dsm_map* map, dsm_context* context, const dsm_lookup_options* options,
                                 double x, double y, double depth, float* out)
{
    return guarded([&] {
        require(map && context && out, "dsm_visibility_raster: map, context and out must not be NULL");
        require(std::isfinite(x) && std::isfinite(y) && std::isfinite(depth),
                "dsm_visibility_raster: x, y and depth must be finite");
        dsm::LookupOptions lookup = toLookup(*map, options, nullptr);
        lookup.autoBias = false; // a raster position has no world point to estimate it for
        map->map->lookupRaster(x, y, depth, lookup, context->context, out);
    });
}

dsm_status dsm_pixel_function(const dsm_map* map, int i, int j, size_t capacity, float* depths, float* values,
                              size_t* count)
{
    return guarded([&] {
        require(map && count, "dsm_pixel_function: map and count must not be NULL");
        const dsm::VisibilityFunction f = map->map->pixelFunction(i, j); // checks the pixel
        *count = f.size();
        if (capacity < f.size()) {
            return;
        }
        const int channels = map->map->channels();
        for (std::size_t k = 0; k < f.size(); ++k) {
            if (depths) {
                depths[k] = f.depth(k);
            }
            if (values) {
                for (int c = 0; c < channels; ++c) {
                    values[k * static_cast<std::size_t>(channels) + static_cast<std::size_t>(c)] = f.value(k, c);
                }
            }
        }
    });
}

} // extern "C"
