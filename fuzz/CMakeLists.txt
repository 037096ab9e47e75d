# libFuzzer targets, one per parser (built on demand with clang: -DDSM_BUILD_FUZZ=ON).
#   CXX=clang++ cmake -S . -B build-fuzz -DDSM_BUILD_FUZZ=ON -DDSM_BUILD_TESTS=OFF
#   cmake --build build-fuzz --target dsm_fuzz_dtex && build-fuzz/fuzz/dsm_fuzz_dtex -max_total_time=60
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "DSM_BUILD_FUZZ needs clang (libFuzzer): configure with CXX=clang++")
endif()
set(fuzz_flags -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer)
add_executable(dsm_fuzz_dtex FuzzDtexReader.cpp)
target_link_libraries(dsm_fuzz_dtex PRIVATE dsm::io)
target_compile_options(dsm_fuzz_dtex PRIVATE ${fuzz_flags})
target_link_options(dsm_fuzz_dtex PRIVATE ${fuzz_flags})
if(TARGET dsm_surface)
  add_executable(dsm_fuzz_hair FuzzHairFile.cpp)
  target_link_libraries(dsm_fuzz_hair PRIVATE dsm::surface)
  target_compile_options(dsm_fuzz_hair PRIVATE ${fuzz_flags})
  target_link_options(dsm_fuzz_hair PRIVATE ${fuzz_flags})
endif()
