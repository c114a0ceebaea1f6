ptzmr_add_library(io DEPS ptzmr_util ptzmr_geometry ${OpenCV_LIBS})
