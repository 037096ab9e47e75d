# The dsm command line: bake, inspect, look up, render, export, study. Scene files and the
# renderer are libraries of their own (scene/, render/); dsm_app holds the commands' parts
# (the example, probes, the study, max_error's choice) and everything but main(), so
# tests/apps can test them.
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 CONFIG REQUIRED)

add_library(dsm_app STATIC Example.cpp Farm.cpp Probes.cpp Study.cpp MaxError.cpp Python.cpp)
target_link_libraries(dsm_app
  PUBLIC dsm::render dsm::scene dsm::bake dsm::io dsm::surface dsm::volume nlohmann_json::nlohmann_json
  PRIVATE dsm_warnings)

add_executable(dsm dsm.cpp)
target_link_libraries(dsm PRIVATE dsm_app CLI11::CLI11 dsm_warnings)
install(TARGETS dsm RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# `dsm study` and `dsm plot` draw their pictures with these scripts (installed beside the binary's share/).
target_compile_definitions(dsm_app PRIVATE DSM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
install(PROGRAMS ${PROJECT_SOURCE_DIR}/scripts/plot_study.py ${PROJECT_SOURCE_DIR}/scripts/plot_vz.py
  DESTINATION ${CMAKE_INSTALL_DATADIR}/dsm)
