/* The C API from C (compiled as C11, not C++): the maps WriteCapiMaps writes, whose values it
 * knows, looked up point by point and in arrays; pixel functions; errors and their messages.
 * Usage: dsm_capi_test FOLDER. Exit 0 when every check holds. */
#include "dsm/dsm.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int failures = 0;

#define CHECK(cond)                                                                        \
    do {                                                                                   \
        if (!(cond)) {                                                                     \
            fprintf(stderr, "%s:%d: FAILED: %s (last error: %s)\n", __FILE__, __LINE__,    \
                    #cond, dsm_last_error());                                              \
            ++failures;                                                                    \
        }                                                                                  \
    } while (0)

static float expected(int i, int j, double depth)
{
    const float v = 0.05f * (float)(1 + i + 4 * j);
    return depth < 5.0 ? 1.0f : depth < 8.0 ? v : v / 2;
}

int main(int argc, char** argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: %s FOLDER\n", argv[0]);
        return 2;
    }
    char grey[4096], rgb[4096], missing[4096], bad[4096];
    snprintf(grey, sizeof grey, "%s/grey.dtex", argv[1]);
    snprintf(rgb, sizeof rgb, "%s/rgb.dtex", argv[1]);
    snprintf(missing, sizeof missing, "%s/missing.dtex", argv[1]);
    snprintf(bad, sizeof bad, "%s/not-a-map.dtex", argv[1]);

    CHECK(dsm_api_version() == DSM_API_VERSION);
    dsm_map* map = NULL;
    CHECK(dsm_map_open(grey, NULL, 0, &map) == DSM_OK);
    if (!map) {
        return 1;
    }
    CHECK(strcmp(dsm_last_error(), "") == 0);
    CHECK(dsm_map_validate(map) == DSM_OK);
    dsm_map_info info;
    CHECK(dsm_map_info_get(map, &info) == DSM_OK);
    CHECK(info.width == 4 && info.height == 4 && info.channels == 1);
    CHECK(info.tile_width == 2 && info.interpretation == DSM_CONTINUOUS && info.epsilon == 0.0f);
    CHECK(info.light_to_raster[3] == 2.0 && info.light_to_raster[5] == -1.0 && info.world_to_light[0] == 1.0);
    CHECK(info.cube_map == 0 && info.mip_levels == 0);
    int found = 0;
    for (size_t k = 0; k < info.metadata_count; ++k) {
        const char *key = NULL, *value = NULL;
        CHECK(dsm_map_metadata(map, k, &key, &value) == DSM_OK);
        found += strcmp(key, "origin") == 0 && strcmp(value, "capi test") == 0;
    }
    CHECK(found == 1);

    /* One pixel, no bias: the stored values exactly, at every pixel and on both sides of
     * both steps. */
    dsm_lookup_options point;
    CHECK(dsm_map_recommended_options(map, &point) == DSM_OK);
    CHECK(point.filter == DSM_FILTER_TRIANGLE && point.width == 2.0 && point.auto_bias == 1);
    point.filter = DSM_FILTER_BOX;
    point.width = 1.0;
    point.auto_bias = 0;
    point.bias = 0.0;
    dsm_context* context = NULL;
    CHECK(dsm_context_create(&context) == DSM_OK);
    const double depths[4] = {4.0, 6.0, 7.9, 9.0};
    for (int j = 0; j < 4; ++j) {
        for (int i = 0; i < 4; ++i) {
            for (int d = 0; d < 4; ++d) {
                const double p[3] = {i - 1.5, 1.5 - j, depths[d]};
                float v = -1.0f;
                CHECK(dsm_visibility(map, context, &point, p, NULL, &v) == DSM_OK);
                CHECK(fabsf(v - expected(i, j, depths[d])) < 1e-6f);
            }
        }
    }
    /* A bilinear tent at the corner of four pixels: their mean. Outside the map: lit. */
    dsm_lookup_options tent = point;
    tent.filter = DSM_FILTER_TRIANGLE;
    tent.width = 2.0;
    const double corner[3] = {0.0, 0.0, 6.0};
    float v = -1.0f;
    CHECK(dsm_visibility(map, context, &tent, corner, NULL, &v) == DSM_OK);
    const float mean = (expected(1, 1, 6) + expected(2, 1, 6) + expected(1, 2, 6) + expected(2, 2, 6)) / 4;
    CHECK(fabsf(v - mean) < 1e-6f);
    const double outside[3] = {40.0, 0.0, 6.0};
    CHECK(dsm_visibility(map, context, &tent, outside, NULL, &v) == DSM_OK && v == 1.0f);
    float raster = -1.0f;
    CHECK(dsm_visibility_raster(map, context, &point, 2.5, 0.5, 6.0, &raster) == DSM_OK);
    CHECK(fabsf(raster - expected(2, 0, 6)) < 1e-6f);

    /* NULL options: the map's recommended ones (a tent, the map's own self-shadowing bias). */
    dsm_lookup_options recommended;
    CHECK(dsm_map_recommended_options(map, &recommended) == DSM_OK);
    const double far[3] = {-0.3, 0.2, 30.0};
    float byDefault = -1.0f, byRecommended = -2.0f;
    CHECK(dsm_visibility(map, context, NULL, far, NULL, &byDefault) == DSM_OK);
    CHECK(dsm_visibility(map, context, &recommended, far, NULL, &byRecommended) == DSM_OK);
    CHECK(byDefault == byRecommended && byDefault < 0.5f);

    /* Arrays on two threads: the single lookups' values, point for point. A NaN point is an
       error naming it, before any value is written. */
    enum { COUNT = 20000 };
    double* points = malloc(sizeof(double) * 3 * COUNT);
    float* values = malloc(sizeof(float) * COUNT);
    srand(5);
    for (int k = 0; k < COUNT; ++k) {
        points[3 * k] = 5.0 * rand() / RAND_MAX - 2.5;
        points[3 * k + 1] = 5.0 * rand() / RAND_MAX - 2.5;
        points[3 * k + 2] = 10.0 * rand() / RAND_MAX;
    }
    CHECK(dsm_visibility_array(map, &tent, COUNT, points, 0, 2, values) == DSM_OK);
    int same = 1;
    for (int k = 0; k < COUNT; ++k) {
        float one = -1.0f;
        dsm_visibility(map, context, &tent, points + 3 * k, NULL, &one);
        same = same && one == values[k];
    }
    CHECK(same);
    points[3 * 17 + 1] = NAN;
    values[0] = -1.0f;
    CHECK(dsm_visibility_array(map, &tent, COUNT, points, 0, 2, values) == DSM_ERROR_VALUE);
    CHECK(strcmp(dsm_last_error(), "dsm_visibility_array: point 17 is not finite") == 0);
    CHECK(values[0] == -1.0f);
    float untouched = -1.0f;
    CHECK(dsm_visibility(map, context, &tent, points + 3 * 17, NULL, &untouched) == DSM_ERROR_VALUE);
    CHECK(strcmp(dsm_last_error(), "dsm_visibility: p is not finite") == 0);
    CHECK(untouched == -1.0f);
    CHECK(dsm_visibility_array(map, &tent, 0, NULL, 0, 2, NULL) == DSM_OK);

    /* A pixel's function: the count first, then the nodes. */
    size_t count = 0;
    CHECK(dsm_pixel_function(map, 3, 2, 0, NULL, NULL, &count) == DSM_OK && count == 4);
    float nodeDepths[4], nodeValues[4];
    CHECK(dsm_pixel_function(map, 3, 2, 4, nodeDepths, nodeValues, &count) == DSM_OK);
    CHECK(nodeDepths[0] == 5.0f && nodeDepths[3] == 8.0f && nodeValues[0] == 1.0f);
    CHECK(fabsf(nodeValues[1] - expected(3, 2, 6)) < 1e-7f && fabsf(nodeValues[3] - expected(3, 2, 9)) < 1e-7f);

    /* Errors: a status and a message naming what is wrong; nothing is written on failure. */
    CHECK(dsm_pixel_function(map, 9, 0, 0, NULL, NULL, &count) == DSM_ERROR_VALUE);
    CHECK(strstr(dsm_last_error(), "outside") != NULL);
    dsm_lookup_options zero = point;
    zero.width = 0.0;
    CHECK(dsm_visibility(map, context, &zero, corner, NULL, &v) == DSM_ERROR_VALUE);
    zero = point;
    zero.filter = 7;
    CHECK(dsm_visibility(map, context, &zero, corner, NULL, &v) == DSM_ERROR_VALUE);
    CHECK(dsm_visibility(map, context, &point, corner, NULL, NULL) == DSM_ERROR_VALUE);
    CHECK(dsm_visibility(map, context, &point, corner, NULL, &v) == DSM_OK);
    CHECK(strcmp(dsm_last_error(), "") == 0); /* a success clears the message */
    dsm_map* none = (dsm_map*)1;
    CHECK(dsm_map_open(missing, NULL, 0, &none) == DSM_ERROR_IO && none == NULL);
    CHECK(strstr(dsm_last_error(), "missing.dtex") != NULL);
    CHECK(dsm_map_open(bad, NULL, 0, &none) == DSM_ERROR_FORMAT && none == NULL);
    CHECK(dsm_map_open(grey, "7", 0, &none) == DSM_ERROR_VALUE);
    CHECK(dsm_map_open(NULL, NULL, 0, &none) == DSM_ERROR_VALUE);
    dsm_map_close(NULL);

    /* An RGB map: three values a point; arrays of grey values take the channels' mean. */
    dsm_map* colour = NULL;
    CHECK(dsm_map_open(rgb, NULL, 1 << 20, &colour) == DSM_OK);
    if (colour) {
        dsm_map_info ci;
        CHECK(dsm_map_info_get(colour, &ci) == DSM_OK && ci.channels == 3);
        float c[3] = {0, 0, 0};
        const double behind[3] = {-1.5, 1.5, 4.0};
        CHECK(dsm_visibility(colour, context, &point, behind, NULL, c) == DSM_OK);
        CHECK(fabsf(c[0] - 0.2f) < 1e-6f && fabsf(c[1] - 0.5f) < 1e-6f && fabsf(c[2] - 0.8f) < 1e-6f);
        float grey3[3], mean3 = 0.0f;
        const double two[6] = {-1.5, 1.5, 4.0, -1.5, 1.5, 1.0};
        CHECK(dsm_visibility_array(colour, &point, 2, two, 0, 1, grey3) == DSM_OK);
        CHECK(fabsf(grey3[0] - 0.5f) < 1e-6f && grey3[1] == 1.0f);
        CHECK(dsm_visibility_array(colour, &point, 1, two, 1, 1, grey3) == DSM_OK);
        mean3 = grey3[0] + grey3[1] + grey3[2];
        CHECK(fabsf(mean3 - 1.5f) < 1e-6f);
        dsm_map_close(colour);
    }
    free(points);
    free(values);
    dsm_context_destroy(context);
    dsm_map_close(map);
    if (failures == 0) {
        printf("all C API checks passed\n");
    }
    return failures == 0 ? 0 : 1;
}
