# render/: the preview renderer, the traced light and the map's exports, called through the
# library (no binary); images and deep EXRs read back with OpenEXR and libpng themselves.
find_package(OpenEXR 3 CONFIG REQUIRED)
find_package(PNG REQUIRED)
dsm_add_test_executable(dsm_render_tests
  SOURCES TestTracedLight.cpp TestRenderer.cpp TestMapExport.cpp
  LIBS dsm::render dsm::io OpenEXR::OpenEXR PNG::PNG
  LABELS render)
