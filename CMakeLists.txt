cmake_minimum_required(VERSION 3.20)
project(dsm VERSION 0.1.0 LANGUAGES CXX)

# Deep shadow map toolkit. Modules and what they may depend on (arrows point toward core):
#   core    <- io <- apps
#   core    <- surface (Embree) , volume (OpenVDB)
option(DSM_BUILD_TESTS "Build the Catch2 test suite" ON)
option(DSM_BUILD_BENCH "Build the Google Benchmark programs in bench/" OFF)
option(DSM_BUILD_APPS "Build the dsm command line" ON)
option(DSM_WERROR "Treat compiler warnings as errors (CI)" OFF)
option(DSM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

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
  -Wno-sign-conversion $<$<BOOL:${DSM_WERROR}>:-Werror>)
if(DSM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

include(GNUInstallDirs)
add_subdirectory(core)
add_subdirectory(io)
if(DSM_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(DSM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(DSM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
