# scene/: scene files parsed into scenes through the library (parseScene), no binary.
dsm_add_test_executable(dsm_scene_tests
  SOURCES TestSceneFile.cpp TestSceneObjects.cpp
  LIBS dsm::scene dsm::io
  LABELS scene)
