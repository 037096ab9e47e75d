# Installs the build into a scratch prefix, builds tests/install/consumer (dsm::io alone),
# tests/install/pipeline (COMPONENTS pipeline render) and the C API's test program (dsm::c, and
# again with the C compiler and pkg-config alone) against it, and runs them. Arguments:
# BUILD_DIR, SOURCE_DIR, WORK_DIR.
file(REMOVE_RECURSE ${WORK_DIR})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${WORK_DIR}/prefix
  RESULT_VARIABLE rc OUTPUT_QUIET)
if(rc)
  message(FATAL_ERROR "cmake --install failed: ${rc}")
endif()
# The command line's manual and completion, where man and bash-completion look for them.
foreach(installed share/man/man1/dsm.1 share/bash-completion/completions/dsm)
  if(NOT EXISTS ${WORK_DIR}/prefix/${installed})
    message(FATAL_ERROR "cmake --install did not install ${installed}")
  endif()
endforeach()
# Runs a command; a non-zero exit fails the test with @a what.
function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc)
  if(rc)
    message(FATAL_ERROR "${what} failed: ${rc}")
  endif()
endfunction()

# Configures and builds tests/install/<project> against the prefix (extra -D arguments after
# the name), then runs its program <program> with <argument>.
function(build_and_run project program argument)
  run("configuring ${project} against the installed package" ${CMAKE_COMMAND} -S ${SOURCE_DIR}/tests/install/${project}
      -B ${WORK_DIR}/${project} -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix -DCMAKE_BUILD_TYPE=Release ${ARGN})
  run("building ${project}" ${CMAKE_COMMAND} --build ${WORK_DIR}/${project})
  run("running ${project} (its checks)" ${WORK_DIR}/${project}/${program} ${argument})
endfunction()

# dsm::io alone, as a renderer; the pipeline's COMPONENTS scene render (bake, lookup, render).
build_and_run(consumer consumer ${WORK_DIR}/consumer.dtex)
build_and_run(pipeline pipeline ${WORK_DIR})

# The C API: the C test program against the installed header and libdsm_c, on the maps the
# build tree's writer makes.
run("writing the C API test's maps" ${BUILD_DIR}/tests/capi/dsm_capi_write_maps ${WORK_DIR})
build_and_run(c_consumer c_consumer ${WORK_DIR} -DDSM_TEST_SOURCE=${SOURCE_DIR}/tests/capi/TestCapi.c)
# And as a Makefile would: the C compiler with pkg-config's flags, nothing of CMake.
find_program(PKG_CONFIG pkg-config REQUIRED)
find_program(CC NAMES cc gcc REQUIRED)
set(ENV{PKG_CONFIG_PATH} ${WORK_DIR}/prefix/lib/pkgconfig)
execute_process(COMMAND ${PKG_CONFIG} --cflags --libs dsm_c OUTPUT_VARIABLE flags RESULT_VARIABLE rc
  OUTPUT_STRIP_TRAILING_WHITESPACE)
if(rc)
  message(FATAL_ERROR "pkg-config does not know dsm_c: ${rc}")
endif()
separate_arguments(flags UNIX_COMMAND "${flags}")
run("compiling the C test with pkg-config's flags (${flags})"
    ${CC} -std=c11 ${SOURCE_DIR}/tests/capi/TestCapi.c ${flags} -lm -o ${WORK_DIR}/c_pkgconfig)
# Run as it was built, with no LD_LIBRARY_PATH: pkg-config's flags carry the library's rpath.
run("the C test built with pkg-config" ${CMAKE_COMMAND} -E env --unset=LD_LIBRARY_PATH ${WORK_DIR}/c_pkgconfig ${WORK_DIR})

# import dsm from the installed prefix's site-packages, with one PYTHONPATH.
if(PYTHON AND PYTHON_DIR)
  run("import dsm from ${WORK_DIR}/prefix/${PYTHON_DIR}"
      ${CMAKE_COMMAND} -E env PYTHONPATH=${WORK_DIR}/prefix/${PYTHON_DIR} ${PYTHON}
      ${SOURCE_DIR}/tests/install/import_dsm.py ${WORK_DIR}/grey.dtex)
endif()
