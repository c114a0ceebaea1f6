configure_file(version.cc.in ${CMAKE_CURRENT_BINARY_DIR}/version.cc @ONLY)
ptzmr_add_library(util SRCS progress.cc ${CMAKE_CURRENT_BINARY_DIR}/version.cc)
