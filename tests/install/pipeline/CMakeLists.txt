# A pipeline's view of dsm: the installed package's bake pipeline, scene files and renderer
# (find_package(dsm COMPONENTS pipeline render)), which bring Embree and OpenVDB with them.
cmake_minimum_required(VERSION 3.20)
project(dsm_pipeline LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(dsm 0.1 REQUIRED COMPONENTS pipeline render)
add_executable(pipeline main.cpp)
target_link_libraries(pipeline PRIVATE dsm::pipeline dsm::render)
