# dsm_core: value types and the math of transmittance. Standard library only.
add_library(dsm_core
  TransmittanceFunction.cpp
  SurfaceTransmittance.cpp
  VolumeTransmittance.cpp
  ProductMerge.cpp
  VisibilityMerge.cpp
  BucketFilter.cpp
  Compressor.cpp
  Math.cpp
  LightProjection.cpp
  LightFit.cpp
  SamplePattern.cpp
  SurfaceSource.cpp
  SceneBounds.cpp
  PixelFilter.cpp
  InputFile.cpp
  Strings.cpp
)
add_library(dsm::core ALIAS dsm_core)
target_include_directories(dsm_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/dsm>)
target_link_libraries(dsm_core PRIVATE dsm_warnings)
