find_package(ZLIB REQUIRED) # TestLoaders writes gzipped Embree binaries itself
dsm_add_test_executable(dsm_surface_tests
  SOURCES TestSurfaceScene.cpp TestGeometry.cpp TestLoaders.cpp TestPlyReader.cpp
  LIBS dsm::surface ZLIB::ZLIB
  LABELS surface)
dsm_add_test_executable(dsm_surface_realdata_tests
  SOURCES TestLoadersRealData.cpp
  LIBS dsm::surface
  LABELS realdata)
