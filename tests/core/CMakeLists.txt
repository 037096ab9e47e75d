dsm_add_test_executable(dsm_core_tests
  SOURCES
    TestTransmittanceFunction.cpp
    TestSurfaceTransmittance.cpp
    TestVolumeTransmittance.cpp
    TestProductMerge.cpp
    TestVisibilityMerge.cpp
    TestBucketFilter.cpp
    TestCompressor.cpp
    TestMath.cpp
    TestLightProjection.cpp
    TestLightFit.cpp
    TestDepthOrigin.cpp
    TestSamplePattern.cpp
    TestPixelFilter.cpp
    TestInputFile.cpp
    TestThreads.cpp
    TestStrings.cpp
  LIBS dsm::core
  LABELS core)
