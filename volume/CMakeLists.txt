# dsm_volume: OpenVDB density grids and analytic boxes, ray-marched into core transmittance.
# The only module that includes OpenVDB; its public header (VdbVolumes.h) does not.
#
# OpenVDB ships only a find module, in a folder that also holds old FindOpenEXR/FindTBB
# modules, and that module sets BUILD_SHARED_LIBS ON in its caller's scope. So it is called
# inside a function: the module path and its variables stay there, while the imported
# targets it creates (OpenVDB::openvdb) are visible in this directory.
function(dsm_find_openvdb)
  # TBB's own config first: OpenVDB's old FindTBB then reuses its targets, and a later
  # find_package(TBB CONFIG) in this directory finds them all defined.
  find_package(TBB CONFIG REQUIRED COMPONENTS tbb)
  list(APPEND CMAKE_MODULE_PATH /usr/lib/x86_64-linux-gnu/cmake/OpenVDB)
  find_package(OpenVDB REQUIRED)
endfunction()
if(NOT TARGET OpenVDB::openvdb)
  dsm_find_openvdb()
endif()

add_library(dsm_volume
  VdbVolumes.cpp
  SceneMarcher.cpp
  ProceduralSmoke.cpp
)
add_library(dsm::volume ALIAS dsm_volume)
target_link_libraries(dsm_volume PUBLIC dsm::core PRIVATE OpenVDB::openvdb dsm_warnings)
