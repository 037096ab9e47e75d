/* dsm.h: the C API of the deep shadow map reader (libdsm_c).
 *
 * Opens DTEX maps written by dsm (docs/FORMAT.md) and looks up filtered visibility, for
 * renderers written in C, Rust, Go or anything else with a C FFI. Opaque handles; no C++ type
 * and no exception crosses the boundary. Every call that can fail returns a dsm_status, and
 * dsm_last_error() gives that failure's one-line message (the same as the command line's),
 * per thread.
 *
 *   dsm_map* map = NULL;
 *   if (dsm_map_open("key.dtex", NULL, 0, &map) != DSM_OK) {
 *       fprintf(stderr, "%s\n", dsm_last_error());
 *       return 1;
 *   }
 *   dsm_lookup_options options;
 *   dsm_map_recommended_options(map, &options);      // the map's own lookup filter, auto bias
 *   dsm_context* context = NULL;
 *   dsm_context_create(&context);                    // one per render thread, never shared
 *   const double p[3] = {0.1, 0.5, -0.2};
 *   float v[3];
 *   dsm_visibility(map, context, &options, p, NULL, v);   // v[0..channels-1]
 *   dsm_context_destroy(context);
 *   dsm_map_close(map);
 *
 * Thread safety: a map may be used from many threads at once; a context by one thread at a
 * time. Close a map only after its lookups have returned; destroy its contexts before or
 * after, either way.
 */
#ifndef DSM_DSM_H
#define DSM_DSM_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The API's version: a program built against this header checks dsm_api_version() ==
 * DSM_API_VERSION at run time. Additions keep the version; any change to an existing call or
 * struct raises it. */
#define DSM_API_VERSION 1

#if defined(DSM_C_BUILD)
#define DSM_C_EXPORT __attribute__((visibility("default")))
#else
#define DSM_C_EXPORT
#endif

typedef enum dsm_status {
    DSM_OK = 0,
    DSM_ERROR_IO = 1,        /* a file cannot be read */
    DSM_ERROR_FORMAT = 2,    /* not a valid DTEX map, or a corrupt tile */
    DSM_ERROR_VALUE = 3,     /* a bad argument: a null pointer, a pixel outside the map, ... */
    DSM_ERROR_MEMORY = 4,    /* out of memory */
    DSM_ERROR_INTERNAL = 5   /* anything else (a bug: please report it) */
} dsm_status;

typedef enum dsm_filter {
    DSM_FILTER_BOX = 0,
    DSM_FILTER_TRIANGLE = 1, /* width 2: bilinear */
    DSM_FILTER_GAUSSIAN = 2
} dsm_filter;

typedef enum dsm_interpretation {
    DSM_CONTINUOUS = 0, /* linear between nodes */
    DSM_DISCRETE = 1    /* a staircase */
} dsm_interpretation;

/* An open map (one image of a file, or a point light's cube map). */
typedef struct dsm_map dsm_map;
/* One thread's lookup state (recent tiles and pixels). */
typedef struct dsm_context dsm_context;

/* What a map is. Matrices are row-major: m[4 * row + column], applied to column vectors
 * (world to light camera space, light camera to raster; docs/FORMAT.md, "Coordinates"). */
typedef struct dsm_map_info {
    int width, height;        /* pixels (a cube map: each face's) */
    int channels;             /* 1 (grey) or 3 (RGB) */
    int tile_width, tile_height;
    dsm_interpretation interpretation;
    float epsilon;            /* the compression tolerance the map was written with */
    double world_to_light[16];
    double light_to_raster[16];
    int cube_map;             /* 1: a point light's six faces, looked up by direction */
    int mip_levels;           /* prefiltered levels above the map (0: none) */
    size_t metadata_count;    /* records for dsm_map_metadata */
} dsm_map_info;

/* How a lookup filters and biases (LookupOptions in io/DeepShadowMap.h). */
typedef struct dsm_lookup_options {
    int filter;        /* a dsm_filter (an int, so that any value a caller stores is checked, not UB) */
    double width;      /* the filter's footprint in map pixels, in (0, 1024] */
    double bias;       /* subtracted from the point's depth; ignored when auto_bias is set */
    int auto_bias;     /* 1: the map's own self-shadowing bias for the point (and normal) */
    double normal[3];  /* the surface normal for auto_bias; (0, 0, 0): a surface at 45 degrees */
    double footprint;  /* a world radius for a mip-mapped map's levels; 0: the map as it is */
} dsm_lookup_options;

/* The version of the library that is loaded. */
DSM_C_EXPORT int dsm_api_version(void);
/* The message of this thread's last failed call ("" if none). Valid until its next call. */
DSM_C_EXPORT const char* dsm_last_error(void);

/* Opens the map at @path; @image names an image of an image set, by name or index ("2"),
 * or NULL for the default (the first, or a point light's cube). @cache_bytes: the tile
 * cache's budget, 0 for one sized to the map. On success *out holds the map. */
DSM_C_EXPORT dsm_status dsm_map_open(const char* path, const char* image, size_t cache_bytes, dsm_map** out);
/* Closes a map (NULL is ignored). */
DSM_C_EXPORT void dsm_map_close(dsm_map* map);
DSM_C_EXPORT dsm_status dsm_map_info_get(const dsm_map* map, dsm_map_info* out);
/* Metadata record @index (< info.metadata_count): pointers valid while the map is open. */
DSM_C_EXPORT dsm_status dsm_map_metadata(const dsm_map* map, size_t index, const char** key, const char** value);
/* Checks every stored tile now (lookups otherwise check each tile when they first load it). */
DSM_C_EXPORT dsm_status dsm_map_validate(const dsm_map* map);

/* Lookup options as the map recommends them: its lookup filter (a width-2 triangle for maps
 * that record none), auto bias on, no normal, no footprint. @map may be NULL: the defaults. */
DSM_C_EXPORT dsm_status dsm_map_recommended_options(const dsm_map* map, dsm_lookup_options* out);

DSM_C_EXPORT dsm_status dsm_context_create(dsm_context** out);
DSM_C_EXPORT void dsm_context_destroy(dsm_context* context);

/* Filtered visibility at world point p[0..2] into out[0 .. channels-1] (1: lit, 0: in
 * shadow). @options NULL: the map's recommended ones. @normal overrides options->normal when
 * not NULL. A non-finite p is DSM_ERROR_VALUE. */
DSM_C_EXPORT dsm_status dsm_visibility(const dsm_map* map, dsm_context* context, const dsm_lookup_options* options,
                                       const double p[3], const double normal[3], float* out);
/* Grey or RGB visibility of @count points (points[3 k .. 3 k + 2]) into out[k] (@rgb 0: the
 * channels' mean) or out[3 k .. 3 k + 2] (@rgb 1), on @threads threads (0: every core), each
 * with its own context. A non-finite coordinate is DSM_ERROR_VALUE naming the point, and
 * nothing is written. */
DSM_C_EXPORT dsm_status dsm_visibility_array(const dsm_map* map, const dsm_lookup_options* options, size_t count,
                                             const double* points, int rgb, int threads, float* out);
/* Filtered visibility at raster (x, y) and light-space depth @depth, for renderers that
 * project points themselves (a cube map: face +x's raster). */
DSM_C_EXPORT dsm_status dsm_visibility_raster(const dsm_map* map, dsm_context* context,
                                              const dsm_lookup_options* options, double x, double y, double depth,
                                              float* out);

/* Pixel (i, j)'s stored function: *count nodes; when @capacity >= *count, its depths into
 * depths[0 .. count-1] and values into values[0 .. count x channels - 1] (either may be NULL
 * to ask for the count first). */
DSM_C_EXPORT dsm_status dsm_pixel_function(const dsm_map* map, int i, int j, size_t capacity, float* depths,
                                           float* values, size_t* count);

#ifdef __cplusplus
}
#endif

#endif /* DSM_DSM_H */
