# `import dsm`: the Python module (pybind11, NumPy), built into build/python/ (PYTHONPATH) and
# installed into the prefix's site-packages (Debian's Python: lib/python3.X/dist-packages).
# Debian's /usr/bin/python3 by default, whatever else is first on PATH.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python 3 COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 CONFIG QUIET)
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  message(STATUS "dsm: no Python 3 development files or pybind11 (Debian: python3-dev pybind11-dev): "
                 "the Python module is not built")
  return()
endif()
pybind11_add_module(dsm_python MODULE NO_EXTRAS DsmPython.cpp) # NO_EXTRAS: no LTO (its link-time warnings)
set_target_properties(dsm_python PROPERTIES OUTPUT_NAME dsm LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
target_link_libraries(dsm_python PRIVATE dsm::pipeline dsm::scene dsm::io dsm_warnings)
target_compile_definitions(dsm_python PRIVATE DSM_VERSION_STRING="${PROJECT_VERSION}")

execute_process(COMMAND ${Python_EXECUTABLE} -c
  "import sysconfig; print('dist-packages' if sysconfig.get_default_scheme() == 'posix_local' else 'site-packages')"
  OUTPUT_VARIABLE dsm_packages OUTPUT_STRIP_TRAILING_WHITESPACE)
set(DSM_PYTHON_INSTALL_DIR
  "${CMAKE_INSTALL_LIBDIR}/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/${dsm_packages}"
  CACHE STRING "where cmake --install puts the Python module, under the prefix")
install(TARGETS dsm_python LIBRARY DESTINATION ${DSM_PYTHON_INSTALL_DIR})
set(DSM_PYTHON_EXECUTABLE ${Python_EXECUTABLE} PARENT_SCOPE)

