# Installs the build into a scratch prefix, builds tests/install/consumer (dsm::io alone),
# tests/install/pipeline (COMPONENTS scene render) and the C API's test program (dsm::c, and
# again with the C compiler and pkg-config alone) against it, and runs them. Arguments:
# BUILD_DIR, SOURCE_DIR, WORK_DIR.
file(REMOVE_RECURSE ${WORK_DIR})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${WORK_DIR}/prefix
  RESULT_VARIABLE rc OUTPUT_QUIET)
if(rc)
  message(FATAL_ERROR "cmake --install failed: ${rc}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR}/tests/install/consumer -B ${WORK_DIR}/consumer
  -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix -DCMAKE_BUILD_TYPE=Release RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "configuring the consumer against the installed package failed: ${rc}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${WORK_DIR}/consumer RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "building the consumer failed: ${rc}")
endif()
execute_process(COMMAND ${WORK_DIR}/consumer/consumer ${WORK_DIR}/consumer.dtex RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "the consumer's lookup was wrong: ${rc}")
endif()

execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR}/tests/install/pipeline -B ${WORK_DIR}/pipeline
  -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix -DCMAKE_BUILD_TYPE=Release RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "configuring the pipeline against the installed package (COMPONENTS scene render) failed: ${rc}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${WORK_DIR}/pipeline RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "building the pipeline failed: ${rc}")
endif()
execute_process(COMMAND ${WORK_DIR}/pipeline/pipeline ${WORK_DIR} RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "the pipeline's bake, lookup or render was wrong: ${rc}")
endif()

# The C API: the C test program against the installed header and libdsm_c, on the maps the
# build tree's writer makes.
execute_process(COMMAND ${BUILD_DIR}/tests/capi/dsm_capi_write_maps ${WORK_DIR} RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "writing the C API test's maps failed: ${rc}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR}/tests/install/c_consumer -B ${WORK_DIR}/c_consumer
  -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix -DCMAKE_BUILD_TYPE=Release
  -DDSM_TEST_SOURCE=${SOURCE_DIR}/tests/capi/TestCapi.c RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "configuring the C consumer against the installed package failed: ${rc}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${WORK_DIR}/c_consumer RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "building the C consumer failed: ${rc}")
endif()
execute_process(COMMAND ${WORK_DIR}/c_consumer/c_consumer ${WORK_DIR} RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "the C consumer's checks failed: ${rc}")
endif()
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
execute_process(COMMAND ${CC} -std=c11 ${SOURCE_DIR}/tests/capi/TestCapi.c ${flags} -lm -o ${WORK_DIR}/c_pkgconfig
  RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "compiling the C test with pkg-config's flags (${flags}) failed: ${rc}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -E env LD_LIBRARY_PATH=${WORK_DIR}/prefix/lib ${WORK_DIR}/c_pkgconfig ${WORK_DIR}
  RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "the C test built with pkg-config failed: ${rc}")
endif()

# import dsm from the installed prefix's site-packages, with one PYTHONPATH.
if(PYTHON AND PYTHON_DIR)
  execute_process(COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${WORK_DIR}/prefix/${PYTHON_DIR} ${PYTHON} -c
    "import dsm, numpy; m = dsm.Map('${WORK_DIR}/grey.dtex'); v = m.visibility(numpy.array([[-1.5, 1.5, 6.0]])); \
assert abs(v[0] - 0.05) < 1e-6, v; print('import dsm from the prefix:', dsm.__file__)"
    RESULT_VARIABLE rc)
  if(rc)
    message(FATAL_ERROR "import dsm from ${WORK_DIR}/prefix/${PYTHON_DIR} failed: ${rc}")
  endif()
endif()
