# Benchmarks: built with -DDSM_BUILD_BENCH=ON, never run as tests. Each prints throughput
# side by side with its baseline from the same process.
find_package(benchmark REQUIRED)

add_executable(dsm_bench_core BenchCore.cpp)
target_link_libraries(dsm_bench_core PRIVATE dsm::core benchmark::benchmark dsm_warnings)

add_executable(dsm_bench_io BenchDtex.cpp)
target_link_libraries(dsm_bench_io PRIVATE dsm::io benchmark::benchmark dsm_warnings)

if(TARGET dsm_surface)
  find_package(embree 3.13 REQUIRED)
  add_executable(dsm_bench_surface BenchSurface.cpp)
  target_link_libraries(dsm_bench_surface PRIVATE dsm::surface embree benchmark::benchmark dsm_warnings)
endif()

# Volume marching (volume/) on the real smoke plume, beside a raw OpenVDB march. OpenVDB's find
# module is called inside a function: it changes CMAKE_MODULE_PATH and BUILD_SHARED_LIBS,
# which must not leak into the rest of this file.
if(TARGET dsm_volume)
  function(dsm_add_volume_bench)
    find_package(TBB CONFIG REQUIRED COMPONENTS tbb)
    list(APPEND CMAKE_MODULE_PATH /usr/lib/x86_64-linux-gnu/cmake/OpenVDB)
    find_package(OpenVDB REQUIRED)
    add_executable(dsm_bench_volume BenchVolume.cpp)
    target_link_libraries(dsm_bench_volume PRIVATE dsm::volume OpenVDB::openvdb benchmark::benchmark
      dsm_warnings)
    target_compile_definitions(dsm_bench_volume PRIVATE
      DSM_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
  endfunction()
  dsm_add_volume_bench()
endif()
