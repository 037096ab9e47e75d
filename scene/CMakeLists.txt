# Scene files (docs/SCENE.md): JSON to a light, a camera, map settings and objects, loaded
# through surface/ and volume/ (whose headers include neither Embree nor OpenVDB). The command
# line, the renderer and the bindings share it.
find_package(nlohmann_json 3 CONFIG REQUIRED)
add_library(dsm_scene SceneFile.cpp SceneObjects.cpp DuplicateKeys.cpp Example.cpp)
add_library(dsm::scene ALIAS dsm_scene)
target_link_libraries(dsm_scene PUBLIC dsm::bake dsm::surface dsm::volume PRIVATE nlohmann_json::nlohmann_json
  dsm_warnings)
