# dsm_surface: meshes and hair in Embree, traced from the light with every hit collected.
# The only module that includes Embree.
find_package(embree 3.13 REQUIRED)
include(${CMAKE_CURRENT_SOURCE_DIR}/GeometrySources.cmake) # DSM_GEOMETRY_SOURCES, DSM_GEOMETRY_LIBS

add_library(dsm_surface SurfaceScene.cpp ${DSM_GEOMETRY_SOURCES})
add_library(dsm::surface ALIAS dsm_surface)
target_link_libraries(dsm_surface PUBLIC dsm::core PRIVATE embree ${DSM_GEOMETRY_LIBS} dsm_warnings)
