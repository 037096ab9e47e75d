find_package(ZLIB REQUIRED) # TestEmbreeXmlReader writes gzipped Embree binaries itself
dsm_add_test_executable(dsm_surface_tests
  SOURCES TestSurfaceScene.cpp TestGeometry.cpp TestMeshLoader.cpp TestPlyReader.cpp TestCyHairReader.cpp
    TestEmbreeXmlReader.cpp
  LIBS dsm::surface ZLIB::ZLIB
  LABELS surface)
dsm_add_test_executable(dsm_surface_realdata_tests
  SOURCES TestLoadersRealData.cpp
  LIBS dsm::surface
  LABELS realdata)
