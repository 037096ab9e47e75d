find_package(CLI11 CONFIG REQUIRED)
add_executable(dsm dsm.cpp)
target_link_libraries(dsm PRIVATE dsm::core CLI11::CLI11 dsm_warnings)
install(TARGETS dsm RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
