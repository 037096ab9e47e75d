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
  # Mesh loading against reading the file and building the BVH; one mode per process, since
  # it reports the peak resident size (dsm_bench_mesh_load MESH read|native|assimp|native+bvh).
  add_executable(dsm_bench_mesh_load BenchMeshLoad.cpp)
  target_link_libraries(dsm_bench_mesh_load PRIVATE dsm::surface dsm_warnings)
endif()

# Volume marching (volume/) on the real smoke plume, beside a raw OpenVDB march.
if(TARGET dsm_volume)
  include(${PROJECT_SOURCE_DIR}/cmake/DsmFindOpenVDB.cmake)
  dsm_find_openvdb()
  add_executable(dsm_bench_volume BenchVolume.cpp)
  target_link_libraries(dsm_bench_volume PRIVATE dsm::volume OpenVDB::openvdb benchmark::benchmark dsm_warnings)
  target_compile_definitions(dsm_bench_volume PRIVATE DSM_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
endif()

# The whole bake against its trace-only floor, on the built-in example (needs the apps).
if(TARGET dsm_pipeline AND TARGET dsm)
  add_executable(dsm_bench_bake BenchBake.cpp)
  target_link_libraries(dsm_bench_bake PRIVATE dsm::pipeline dsm_warnings)
  # --memory runs the real command line in child processes.
  target_compile_definitions(dsm_bench_bake PRIVATE DSM_BINARY="$<TARGET_FILE:dsm>")
  add_dependencies(dsm_bench_bake dsm)
endif()
