find_package(Catch2 2 REQUIRED)
include(Catch)

# One Catch2 executable per module; each test case becomes a ctest test.
# dsm_add_test_executable(NAME SOURCES... LIBS ... [LABELS ...])
function(dsm_add_test_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${PROJECT_SOURCE_DIR}/tests/TestMain.cpp ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE Catch2::Catch2 dsm_warnings ${ARG_LIBS})
  target_compile_definitions(${name} PRIVATE
    DSM_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data"
    DSM_TEST_TMP_DIR="${CMAKE_CURRENT_BINARY_DIR}/tmp")
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/tmp)
  if(ARG_LABELS)
    catch_discover_tests(${name} PROPERTIES LABELS "${ARG_LABELS}")
  else()
    catch_discover_tests(${name})
  endif()
endfunction()

add_subdirectory(core)
foreach(module io bake surface volume apps)
  if(TARGET dsm_${module} OR (module STREQUAL "apps" AND TARGET dsm))
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
      add_subdirectory(${module})
    endif()
  endif()
endforeach()
