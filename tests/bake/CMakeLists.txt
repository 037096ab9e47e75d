if(TARGET dsm_surface)
  dsm_add_test_executable(dsm_bake_tests
    SOURCES TestBake.cpp
    LIBS dsm::bake dsm::surface
    LABELS bake)
endif()
