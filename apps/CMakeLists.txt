# The dsm command line: a shell over the libraries. main.cpp parses and dispatches; each
# command's file declares its options, calls the library (pipeline/, tune/, render/, io/) and
# prints; Console.cpp holds the signals, the progress bar and the message lines.
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 CONFIG REQUIRED)

add_executable(dsm main.cpp Console.cpp Options.cpp BakeCommand.cpp InfoCommand.cpp PixelCommands.cpp
  LookupCommand.cpp RenderCommand.cpp ImageCommands.cpp MapFileCommands.cpp FarmCommand.cpp StudyCommand.cpp
  ExampleCommands.cpp ManualCommands.cpp HelpFormatter.cpp)
target_include_directories(dsm PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(dsm PRIVATE dsm::pipeline dsm::tune dsm::render dsm::scene dsm::io CLI11::CLI11
  nlohmann_json::nlohmann_json dsm_warnings)
install(TARGETS dsm RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The man page and the bash completion, generated from the binary's own option tables.
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/dsm.1 ${CMAKE_CURRENT_BINARY_DIR}/dsm.bash
  COMMAND dsm man > ${CMAKE_CURRENT_BINARY_DIR}/dsm.1
  COMMAND dsm completion bash > ${CMAKE_CURRENT_BINARY_DIR}/dsm.bash
  DEPENDS dsm COMMENT "dsm's man page and bash completion")
add_custom_target(dsm_manual ALL DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/dsm.1 ${CMAKE_CURRENT_BINARY_DIR}/dsm.bash)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/dsm.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/dsm.bash DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions
  RENAME dsm)
# `dsm study` and `dsm plot` draw their pictures with these scripts (installed beside the binary's share/).
install(PROGRAMS ${PROJECT_SOURCE_DIR}/scripts/plot_study.py ${PROJECT_SOURCE_DIR}/scripts/plot_vz.py
  DESTINATION ${CMAKE_INSTALL_DATADIR}/dsm)
