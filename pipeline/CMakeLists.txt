# dsm_pipeline: from a scene and a caller's overrides to a finished map (output checks, volume
# steps, the max_error choice, the bake, mip levels, the atomic replace) and a summary; and a
# bake cut into farm jobs. The command line, Python and C call it; none has a copy.
find_package(nlohmann_json 3 CONFIG REQUIRED)
add_library(dsm_pipeline STATIC BakePipeline.cpp RenderPipeline.cpp OutputPath.cpp Farm.cpp)
add_library(dsm::pipeline ALIAS dsm_pipeline)
target_link_libraries(dsm_pipeline PUBLIC dsm::tune dsm::render dsm::scene dsm::bake dsm::io PRIVATE nlohmann_json::nlohmann_json
  dsm_warnings)
