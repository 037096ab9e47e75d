# dsm_bake: the parallel bake from a light. Sees surfaces and volumes through core's
# interfaces, so it includes neither Embree nor OpenVDB. detail/ holds its internals, which
# only these files include (and which are not installed).
find_package(TBB CONFIG REQUIRED COMPONENTS tbb)
add_library(dsm_bake
  Bake.cpp
  BakeSettings.cpp
  Baker.cpp
  Buckets.cpp
  TraceBatch.cpp
  BucketKernel.cpp
  AdaptiveSampling.cpp
  CostProbes.cpp
  MapMetadata.cpp
  Estimate.cpp
  CubeBake.cpp
)
add_library(dsm::bake ALIAS dsm_bake)
target_link_libraries(dsm_bake PUBLIC dsm::core dsm::io PRIVATE TBB::tbb dsm_warnings)
