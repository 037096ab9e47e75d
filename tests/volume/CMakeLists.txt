# Volume tests generate their grids in code (TestGrids.cpp; with TestTrilinearSampler.cpp the
# only test files that include OpenVDB) and load them through the public API. Tests reading
# ../shared/data are a separate executable labelled realdata.
include(${PROJECT_SOURCE_DIR}/cmake/DsmFindOpenVDB.cmake)
dsm_find_openvdb()
find_package(Threads REQUIRED)

add_library(dsm_volume_testgrids STATIC TestGrids.cpp)
target_include_directories(dsm_volume_testgrids PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dsm_volume_testgrids PUBLIC dsm::core PRIVATE OpenVDB::openvdb dsm_warnings)
target_compile_definitions(dsm_volume_testgrids PRIVATE DSM_TEST_TMP_DIR="${CMAKE_CURRENT_BINARY_DIR}/tmp")

dsm_add_test_executable(dsm_volume_tests
  SOURCES
    TestVdbVolumes.cpp
    TestVolumeMarching.cpp
    TestVolumeSteps.cpp
    TestTrilinearSampler.cpp
  LIBS dsm::volume dsm_volume_testgrids OpenVDB::openvdb Threads::Threads
  LABELS volume)

# Tests that read ../shared/data, which users do not have.
dsm_add_test_executable(dsm_volume_realdata_tests
  SOURCES TestVolumeRealData.cpp
  LIBS dsm::volume
  LABELS realdata)
