# dsm_find_openvdb(): makes OpenVDB::openvdb available in the calling directory.
#
# OpenVDB ships only a find module, in a folder that also holds old FindOpenEXR/FindTBB
# modules, and that module sets BUILD_SHARED_LIBS ON in its caller's scope. So it is called
# inside a function: the module path and its variables stay there, while the imported targets
# it creates are visible in the calling directory. TBB's own config is found first, so that
# OpenVDB's old FindTBB reuses its targets. Imported targets are per directory: every
# directory that links OpenVDB::openvdb directly calls this.
function(dsm_find_openvdb)
  if(TARGET OpenVDB::openvdb)
    return()
  endif()
  find_package(TBB CONFIG REQUIRED COMPONENTS tbb)
  list(APPEND CMAKE_MODULE_PATH /usr/lib/x86_64-linux-gnu/cmake/OpenVDB)
  find_package(OpenVDB REQUIRED)
endfunction()
