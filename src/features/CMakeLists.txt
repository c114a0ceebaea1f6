ptzmr_add_library(features DEPS ptzmr_geometry ptzmr_util ${OpenCV_LIBS})
