# libFuzzer targets, one per parser (built on demand with clang: -DDSM_BUILD_FUZZ=ON):
# dsm_fuzz_dtex (DTEX reader), dsm_fuzz_merge (dsm merge), dsm_fuzz_mipmap (dsm mipmap), dsm_fuzz_stitch (dsm stitch), dsm_fuzz_hair (.hair), dsm_fuzz_embree_xml (Embree XML curves),
# dsm_fuzz_ply (the native PLY reader), dsm_fuzz_vdb (OpenVDB files as volumes),
# dsm_fuzz_scene (scene JSON; needs the apps, on by default), dsm_fuzz_exr_export (a map
# through dsm export and OpenEXR's checker).
#   CXX=clang++ cmake -S . -B build-fuzz -DDSM_BUILD_FUZZ=ON -DDSM_BUILD_TESTS=OFF
#   cmake --build build-fuzz --target dsm_fuzz_dtex && build-fuzz/fuzz/dsm_fuzz_dtex -max_total_time=60
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "DSM_BUILD_FUZZ needs clang (libFuzzer): configure with CXX=clang++")
endif()
set(fuzz_flags -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer)
function(dsm_add_fuzz_target name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_compile_options(${name} PRIVATE ${fuzz_flags})
  target_link_options(${name} PRIVATE ${fuzz_flags})
endfunction()
dsm_add_fuzz_target(dsm_fuzz_dtex FuzzDtexReader.cpp dsm::io)
dsm_add_fuzz_target(dsm_fuzz_merge FuzzMapMerge.cpp dsm::io)
dsm_add_fuzz_target(dsm_fuzz_mipmap FuzzMipMap.cpp dsm::io)
dsm_add_fuzz_target(dsm_fuzz_stitch FuzzMapStitch.cpp dsm::io)
if(TARGET dsm_surface)
  dsm_add_fuzz_target(dsm_fuzz_hair FuzzHairFile.cpp dsm::surface)
  dsm_add_fuzz_target(dsm_fuzz_embree_xml FuzzEmbreeXml.cpp dsm::surface)
  dsm_add_fuzz_target(dsm_fuzz_ply FuzzPlyFile.cpp dsm::surface)
endif()
if(TARGET dsm_volume)
  dsm_add_fuzz_target(dsm_fuzz_vdb FuzzVdbFile.cpp dsm::volume)
endif()
if(TARGET dsm_scene) # needs surfaces and volumes
  dsm_add_fuzz_target(dsm_fuzz_scene FuzzSceneFile.cpp dsm::scene)
  find_package(OpenEXR 3 CONFIG REQUIRED)
  dsm_add_fuzz_target(dsm_fuzz_exr_export FuzzDeepExrExport.cpp dsm::render OpenEXR::OpenEXRUtil)
endif()
