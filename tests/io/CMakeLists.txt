dsm_add_test_executable(dsm_io_tests
  SOURCES
    TestHalf.cpp
    TestCrc32.cpp
    TestDeepTile.cpp
    TestDtexWriter.cpp
    TestDtexBytes.cpp
    TestTileSource.cpp
    TestTileCache.cpp
    TestDeepShadowMap.cpp
    TestMapMerge.cpp
    TestDtexImageSet.cpp
    TestCubeMap.cpp
    TestMipMap.cpp
    TestMapStatistics.cpp
  LIBS dsm::io
  LABELS io)
find_package(Threads REQUIRED)
target_link_libraries(dsm_io_tests PRIVATE Threads::Threads)
