# libdsm_c: the C API (include/dsm/dsm.h) over dsm::io, a shared library exporting only its
# dsm_* functions (dsm::io is linked in, its symbols kept inside).
add_library(dsm_c SHARED DsmC.cpp)
add_library(dsm::c ALIAS dsm_c)
set_target_properties(dsm_c PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
  VERSION ${PROJECT_VERSION} SOVERSION ${DSM_C_SOVERSION} EXPORT_NAME c)
target_compile_definitions(dsm_c PRIVATE DSM_C_BUILD)
target_include_directories(dsm_c PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(dsm_c PRIVATE dsm::io dsm_warnings)
target_link_options(dsm_c PRIVATE -Wl,--exclude-libs,ALL -Wl,--no-undefined)
