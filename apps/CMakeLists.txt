# The dsm command line: scene files, bake, inspect, look up, render, export.
# dsm_app holds everything but main(), so tests/apps can test its parts.
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 CONFIG REQUIRED)
find_package(OpenEXR 3 CONFIG REQUIRED)
find_package(PNG REQUIRED)

add_library(dsm_app STATIC SceneFile.cpp TracedLight.cpp Renderer.cpp MapExport.cpp Example.cpp Probes.cpp Study.cpp
  MaxError.cpp Python.cpp)
target_link_libraries(dsm_app
  PUBLIC dsm::bake dsm::io dsm::surface dsm::volume nlohmann_json::nlohmann_json
  PRIVATE OpenEXR::OpenEXR PNG::PNG dsm_warnings)

add_executable(dsm dsm.cpp)
target_link_libraries(dsm PRIVATE dsm_app CLI11::CLI11 dsm_warnings)
install(TARGETS dsm RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# `dsm study` and `dsm plot` draw their pictures with these scripts (installed beside the binary's share/).
target_compile_definitions(dsm_app PRIVATE DSM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
install(PROGRAMS ${PROJECT_SOURCE_DIR}/scripts/plot_study.py ${PROJECT_SOURCE_DIR}/scripts/plot_vz.py
  DESTINATION ${CMAKE_INSTALL_DATADIR}/dsm)
