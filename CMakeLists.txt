cmake_minimum_required(VERSION 3.20)
project(dsm VERSION 0.1.0 LANGUAGES CXX)

# Deep shadow map toolkit. Modules and what they may depend on (arrows point toward core;
# docs/ARCHITECTURE.md):
#   core    <- io <- bake <- scene <- render <- tune <- pipeline <- apps (the dsm command line)
#   core    <- io <- capi (the C API, libdsm_c)
#   pipeline, io <- python (import dsm)
#   core    <- surface (Embree), volume (OpenVDB) <- scene
option(DSM_BUILD_TESTS "Build the Catch2 test suite" ON)
option(DSM_BUILD_BENCH "Build the Google Benchmark programs in bench/" OFF)
option(DSM_BUILD_APPS "Build the dsm command line" ON)
option(DSM_WERROR "Treat compiler warnings as errors (CI)" OFF)
option(DSM_WITH_SURFACE "Build surface/ (Embree meshes and hair)" ON)
option(DSM_WITH_VOLUME "Build volume/ (OpenVDB density grids)" ON)
option(DSM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(DSM_BUILD_FUZZ "Build the libFuzzer targets in fuzz/ (clang only)" OFF)
option(DSM_BUILD_PYTHON "Build the Python module (import dsm) when Python 3 and pybind11 are found" ON)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Warnings apply to the project's own targets only (never to dependency headers).
add_library(dsm_warnings INTERFACE)
target_compile_options(dsm_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
  -Wno-sign-conversion $<$<BOOL:${DSM_WERROR}>:-Werror>
  # GCC's -Wmaybe-uninitialized misfires in the standard library (std::regex, std::function)
  # under AddressSanitizer's instrumentation.
  $<$<BOOL:${DSM_SANITIZE}>:-Wno-maybe-uninitialized>)
if(DSM_BUILD_FUZZ)
  # Coverage instrumentation for libFuzzer in every library the fuzz targets link.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_compile_definitions(FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION) # io skips its checksums
  add_link_options(-fsanitize=address,undefined)
endif()
if(DSM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

include(GNUInstallDirs)
add_subdirectory(core)
add_subdirectory(io)
add_subdirectory(bake)
set(DSM_C_SOVERSION 1) # DSM_API_VERSION of include/dsm/dsm.h
add_subdirectory(capi)
if(DSM_WITH_SURFACE AND EXISTS ${PROJECT_SOURCE_DIR}/surface/CMakeLists.txt)
  add_subdirectory(surface)
endif()
if(DSM_WITH_VOLUME AND EXISTS ${PROJECT_SOURCE_DIR}/volume/CMakeLists.txt)
  add_subdirectory(volume)
endif()
if(TARGET dsm_surface AND TARGET dsm_volume)
  add_subdirectory(scene)
  add_subdirectory(render)
  add_subdirectory(tune)
  add_subdirectory(pipeline)
  if(DSM_BUILD_APPS)
    add_subdirectory(apps)
  endif()
  if(DSM_BUILD_PYTHON)
    add_subdirectory(python)
  endif()
endif()
if(DSM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(DSM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(DSM_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()

# The installed package: headers under include/dsm/<module>/, dsm::core and dsm::io, and a
# config so that another renderer can find_package(dsm) and link dsm::io alone.
include(CMakePackageConfigHelpers)
set_target_properties(dsm_core PROPERTIES EXPORT_NAME core)
set_target_properties(dsm_io PROPERTIES EXPORT_NAME io)
set_target_properties(dsm_warnings PROPERTIES EXPORT_NAME warnings)
install(TARGETS dsm_core dsm_io dsm_warnings dsm_c EXPORT dsmTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
# The C API: its header, and a pkg-config file (relocatable: paths from its own folder).
install(FILES ${PROJECT_SOURCE_DIR}/include/dsm/dsm.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/dsm)
configure_file(cmake/dsm_c.pc.in ${CMAKE_CURRENT_BINARY_DIR}/dsm_c.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/dsm_c.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
foreach(module core io)
  file(GLOB module_headers ${PROJECT_SOURCE_DIR}/${module}/*.h)
  install(FILES ${module_headers} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/dsm/${module})
endforeach()
install(EXPORT dsmTargets NAMESPACE dsm:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dsm)
# The pipeline's half, for find_package(dsm COMPONENTS pipeline): the bake pipeline, scene
# files, the bake, the preview renderer and the accuracy tools (dsm::pipeline, dsm::scene,
# dsm::render, dsm::tune) with surface/ and volume/ under them. These are
# static libraries, so a consumer also needs their dependencies (Embree, OpenVDB, TBB, ...),
# which the package config finds only when the component is asked for.
if(TARGET dsm_scene AND TARGET dsm_render AND TARGET dsm_pipeline)
  foreach(module bake surface volume scene render tune pipeline)
    set_target_properties(dsm_${module} PROPERTIES EXPORT_NAME ${module})
    file(GLOB module_headers ${PROJECT_SOURCE_DIR}/${module}/*.h)
    install(FILES ${module_headers} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/dsm/${module})
  endforeach()
  install(TARGETS dsm_bake dsm_surface dsm_volume dsm_scene dsm_render dsm_tune dsm_pipeline EXPORT dsmSceneTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(EXPORT dsmSceneTargets NAMESPACE dsm:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dsm)
  install(FILES cmake/DsmFindOpenVDB.cmake DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dsm)
endif()
configure_package_config_file(cmake/dsmConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/dsmConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dsm)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/dsmConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/dsmConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/dsmConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dsm)
