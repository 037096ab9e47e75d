if(TARGET dsm_surface)
  dsm_add_test_executable(dsm_bake_tests
    SOURCES TestBake.cpp
    LIBS dsm::bake dsm::surface
    LABELS bake)
endif()
if(TARGET dsm_surface AND TARGET dsm_volume)
  dsm_add_test_executable(dsm_bake_volume_tests
    SOURCES TestBakeVolume.cpp
    LIBS dsm::bake dsm::surface dsm::volume
    LABELS bake)
  dsm_add_test_executable(dsm_bake_realdata_tests
    SOURCES TestBakeRealData.cpp
    LIBS dsm::bake dsm::volume
    LABELS realdata)
endif()
if(TARGET dsm_surface)
  dsm_add_test_executable(dsm_bake_far_surface_tests
    SOURCES TestBakeFarSurfaces.cpp
    LIBS dsm::bake dsm::surface
    LABELS bake)
endif()
