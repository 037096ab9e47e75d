# The dsm command line end to end: the real binary, real scene files, real maps.
find_package(nlohmann_json 3 CONFIG REQUIRED)
find_package(OpenEXR 3 CONFIG REQUIRED)
dsm_add_test_executable(dsm_apps_tests
  SOURCES CliFixtures.cpp TestBakeCommand.cpp TestInfoCommand.cpp TestPixelCommands.cpp TestLookupCommand.cpp
          TestImageCommands.cpp TestRenderCommand.cpp TestCommandErrors.cpp TestExampleCommand.cpp
          TestFaults.cpp TestMerge.cpp TestPointLight.cpp TestStitch.cpp TestFrames.cpp TestFarm.cpp TestMotionBlur.cpp
  LIBS dsm::pipeline nlohmann_json::nlohmann_json OpenEXR::OpenEXR OpenEXR::OpenEXRUtil
  LABELS apps)
# DSM_SOURCE_DIR: where dsm finds scripts/plot_vz.py in the build tree, which its messages name.
target_compile_definitions(dsm_apps_tests PRIVATE DSM_EXE="$<TARGET_FILE:dsm>" DSM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(dsm_apps_tests dsm)

# dsm study: the real binary on an analytic VDB written with the volume tests' grid writer.
dsm_add_test_executable(dsm_study_tests
  SOURCES TestStudy.cpp StudySlab.cpp
  LIBS dsm::pipeline nlohmann_json::nlohmann_json dsm_volume_testgrids
  LABELS apps)
target_compile_definitions(dsm_study_tests PRIVATE DSM_EXE="$<TARGET_FILE:dsm>")
add_dependencies(dsm_study_tests dsm)

# Embree's own models (Debian's embree-tools) through the real binary.
dsm_add_test_executable(dsm_apps_realdata_tests
  SOURCES TestEmbreeModels.cpp
  LIBS dsm::pipeline nlohmann_json::nlohmann_json
  LABELS realdata)
target_compile_definitions(dsm_apps_realdata_tests PRIVATE DSM_EXE="$<TARGET_FILE:dsm>")
add_dependencies(dsm_apps_realdata_tests dsm)
