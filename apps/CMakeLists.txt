# The dsm command line: a shell over the libraries. main.cpp parses and dispatches; each
# command's file declares its options, calls the library (pipeline/, tune/, render/, io/) and
# prints; Console.cpp holds the signals, the progress bar and the message lines.
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 CONFIG REQUIRED)

add_executable(dsm main.cpp Console.cpp Options.cpp BakeCommand.cpp InfoCommand.cpp PixelCommands.cpp
  LookupCommand.cpp RenderCommand.cpp ImageCommands.cpp MapFileCommands.cpp FarmCommand.cpp StudyCommand.cpp
  ExampleCommands.cpp)
target_include_directories(dsm PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(dsm PRIVATE dsm::pipeline dsm::tune dsm::render dsm::scene dsm::io CLI11::CLI11
  nlohmann_json::nlohmann_json dsm_warnings)
install(TARGETS dsm RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# `dsm study` and `dsm plot` draw their pictures with these scripts (installed beside the binary's share/).
install(PROGRAMS ${PROJECT_SOURCE_DIR}/scripts/plot_study.py ${PROJECT_SOURCE_DIR}/scripts/plot_vz.py
  DESTINATION ${CMAKE_INSTALL_DATADIR}/dsm)
