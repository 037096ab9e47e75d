# pipeline/: the bake pipeline through the library, as Python and C++ pipelines call it.
find_package(nlohmann_json 3 CONFIG REQUIRED)
dsm_add_test_executable(dsm_pipeline_tests
  SOURCES TestBakePipeline.cpp
  LIBS dsm::pipeline nlohmann_json::nlohmann_json
  LABELS pipeline)
