# A C program's view of dsm: the installed package's C API (find_package(dsm), dsm::c), built
# from tests/capi/TestCapi.c, compiled as C.
cmake_minimum_required(VERSION 3.20)
project(dsm_c_consumer LANGUAGES C)
find_package(dsm 0.1 REQUIRED)
add_executable(c_consumer ${DSM_TEST_SOURCE})
set_target_properties(c_consumer PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON)
target_link_libraries(c_consumer PRIVATE dsm::c m)
