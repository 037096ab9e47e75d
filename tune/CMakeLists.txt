# dsm_tune: what the accuracy knobs cost and buy on a scene. Probe points where shadows matter
# and a map's errors at them, `dsm study`'s measured trade, `max_error`'s choice of samples,
# volume step and epsilon from pilot bakes, and the matplotlib scripts that draw the results.
find_package(nlohmann_json 3 CONFIG REQUIRED)
add_library(dsm_tune STATIC Probes.cpp Study.cpp MaxError.cpp MaxErrorCache.cpp PlotScripts.cpp)
add_library(dsm::tune ALIAS dsm_tune)
target_link_libraries(dsm_tune PUBLIC dsm::render dsm::scene dsm::bake dsm::io PRIVATE nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS}
  dsm_warnings)
# The plotting scripts: $DSM_*, else share/dsm beside the installed binary, else the source tree.
target_compile_definitions(dsm_tune PRIVATE DSM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
