find_package(Catch2 2 REQUIRED)
include(Catch)

# One Catch2 executable per module; each test case becomes a ctest test.
# dsm_add_test_executable(NAME SOURCES... LIBS ... [LABELS label])
function(dsm_add_test_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${PROJECT_SOURCE_DIR}/tests/TestMain.cpp ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE Catch2::Catch2 dsm_warnings ${ARG_LIBS})
  target_compile_definitions(${name} PRIVATE
    DSM_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data"
    DSM_FUZZ_CORPUS_DIR="${PROJECT_SOURCE_DIR}/fuzz/corpus"
    DSM_TEST_TMP_DIR="${CMAKE_CURRENT_BINARY_DIR}/tmp")
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/tmp)
  # The cases of one executable share its tmp folder's file names, so they never run at the
  # same time (RESOURCE_LOCK); different executables still run in parallel.
  # One label per executable: discovery passes properties through a generated script that
  # would split a list of labels into separate property names.
  if(ARG_LABELS)
    catch_discover_tests(${name} PROPERTIES LABELS ${ARG_LABELS} RESOURCE_LOCK ${name})
  else()
    catch_discover_tests(${name} PROPERTIES RESOURCE_LOCK ${name})
  endif()
endfunction()

add_subdirectory(core)
add_subdirectory(capi)
foreach(module io bake surface volume scene render tune pipeline apps)
  if(TARGET dsm_${module} OR (module STREQUAL "apps" AND TARGET dsm))
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
      add_subdirectory(${module})
    endif()
  endif()
endforeach()

# import dsm: pytest (Debian's python3-pytest) on the module in the build tree, with the real
# dsm binary for the C++ results it is compared with.
if(TARGET dsm_python AND TARGET dsm AND NOT DSM_SANITIZE)
  add_test(NAME python_pytest COMMAND ${DSM_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider
    ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python_pytest PROPERTIES LABELS python TIMEOUT 300
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;DSM_EXE=$<TARGET_FILE:dsm>;DSM_C_LIBRARY=$<TARGET_FILE:dsm_c>")
  # The pipeline example runs as users run it (its own data, matplotlib's files).
  add_test(NAME python_example COMMAND ${DSM_PYTHON_EXECUTABLE}
    ${PROJECT_SOURCE_DIR}/examples/point_cloud_shadows.py ${CMAKE_CURRENT_BINARY_DIR}/python-example)
  set_tests_properties(python_example PROPERTIES LABELS python TIMEOUT 300
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python")
endif()

# dsm's man page (man -l) and bash completion, as the build generated them.
if(TARGET dsm AND NOT DSM_SANITIZE)
  add_test(NAME dsm_man_page_and_bash_completion COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/apps/manual_test.sh
           $<TARGET_FILE:dsm> ${PROJECT_BINARY_DIR}/apps)
  set_tests_properties(dsm_man_page_and_bash_completion PROPERTIES LABELS apps TIMEOUT 120 SKIP_RETURN_CODE 77)
endif()

# dsm farm on a real Slurm started for the test (needs root and slurm-wlm; skipped otherwise).
if(TARGET dsm AND NOT DSM_SANITIZE)
  add_test(NAME slurm_farm COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/farm/slurm_farm_test.sh $<TARGET_FILE:dsm>
           ${CMAKE_CURRENT_BINARY_DIR}/slurm-farm)
  set_tests_properties(slurm_farm PROPERTIES LABELS slurm SKIP_RETURN_CODE 77 TIMEOUT 600)
endif()

# The installed package, used the way another renderer would: find_package(dsm), dsm::io.
# (Not in sanitizer builds: the consumer would link instrumented libraries without the runtime.)
if(NOT DSM_SANITIZE)
  add_test(NAME install_package_find_package_dsm_io
    COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
            -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install-test "-DPYTHON=${DSM_PYTHON_EXECUTABLE}"
            "-DPYTHON_DIR=${DSM_PYTHON_INSTALL_DIR}" -P ${CMAKE_CURRENT_SOURCE_DIR}/install/RunInstallTest.cmake)
  set_tests_properties(install_package_find_package_dsm_io PROPERTIES LABELS install TIMEOUT 300)
endif()

# Every fuzz target's kept corpus and crash reproducers (fuzz/corpus/<target>/), run through
# the same entry points in the normal build (gcc, no libFuzzer): CorpusRunner's main.
function(dsm_add_corpus_test target source)
  set(dir ${PROJECT_SOURCE_DIR}/fuzz/corpus/${target})
  if(NOT EXISTS ${dir})
    return()
  endif()
  add_executable(dsm_corpus_${target} ${PROJECT_SOURCE_DIR}/fuzz/CorpusRunner.cpp ${PROJECT_SOURCE_DIR}/fuzz/${source})
  target_link_libraries(dsm_corpus_${target} PRIVATE dsm_warnings ${ARGN})
  add_test(NAME fuzz_corpus_${target} COMMAND dsm_corpus_${target} ${dir})
  set_tests_properties(fuzz_corpus_${target} PROPERTIES LABELS fuzz TIMEOUT 600)
endfunction()
dsm_add_corpus_test(dtex FuzzDtexReader.cpp dsm::io)
dsm_add_corpus_test(merge FuzzMapMerge.cpp dsm::io)
dsm_add_corpus_test(mipmap FuzzMipMap.cpp dsm::io)
dsm_add_corpus_test(stitch FuzzMapStitch.cpp dsm::io)
if(TARGET dsm_surface)
  dsm_add_corpus_test(hair FuzzHairFile.cpp dsm::surface)
  dsm_add_corpus_test(embree_xml FuzzEmbreeXml.cpp dsm::surface)
  dsm_add_corpus_test(ply FuzzPlyFile.cpp dsm::surface)
endif()
if(TARGET dsm_volume)
  dsm_add_corpus_test(vdb FuzzVdbFile.cpp dsm::volume)
endif()
if(TARGET dsm_scene)
  dsm_add_corpus_test(scene FuzzSceneFile.cpp dsm::scene)
  find_package(OpenEXR 3 CONFIG REQUIRED)
  dsm_add_corpus_test(exr_export FuzzDeepExrExport.cpp dsm::render OpenEXR::OpenEXRUtil)
endif()
