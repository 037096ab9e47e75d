# The preview renderer (a scene's camera view lit through a map, or by traced shadow rays),
# the images it writes (OpenEXR, PNG), and a map's images: depth slices and deep OpenEXR.
find_package(OpenEXR 3 CONFIG REQUIRED)
find_package(PNG REQUIRED)
add_library(dsm_render Renderer.cpp TracedLight.cpp MapExport.cpp)
add_library(dsm::render ALIAS dsm_render)
target_link_libraries(dsm_render PUBLIC dsm::scene dsm::io PRIVATE OpenEXR::OpenEXR PNG::PNG dsm_warnings)
