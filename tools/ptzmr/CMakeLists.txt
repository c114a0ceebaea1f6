# The ptzmr program: main.cc plus one cmd_<name>.cc per subcommand (each registers itself, see
# command.h), so adding a subcommand touches no shared file.
file(GLOB PTZMR_COMMAND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cc)
add_executable(ptzmr_cli main.cc ${PTZMR_COMMAND_SOURCES})
set_target_properties(ptzmr_cli PROPERTIES OUTPUT_NAME ptzmr)
target_include_directories(ptzmr_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ptzmr_cli PRIVATE ptzmr CLI11::CLI11 ${OpenCV_LIBS})
ptzmr_set_warnings(ptzmr_cli)
install(TARGETS ptzmr_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
