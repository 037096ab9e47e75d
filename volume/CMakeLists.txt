# dsm_volume: OpenVDB density grids and analytic boxes, ray-marched into core transmittance.
# The only module that includes OpenVDB; its public header (VdbVolumes.h) does not.

include(${PROJECT_SOURCE_DIR}/cmake/DsmFindOpenVDB.cmake)
dsm_find_openvdb()

add_library(dsm_volume
  VdbVolumes.cpp
  SceneMarcher.cpp
  StepChoice.cpp
  ProceduralSmoke.cpp
)
add_library(dsm::volume ALIAS dsm_volume)
target_link_libraries(dsm_volume PUBLIC dsm::core PRIVATE OpenVDB::openvdb dsm_warnings)
