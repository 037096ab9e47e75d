# A renderer's view of dsm: the installed package, dsm::io alone (no Embree, no OpenVDB).
cmake_minimum_required(VERSION 3.20)
project(dsm_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(dsm 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE dsm::io)
