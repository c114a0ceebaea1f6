ptzmr_add_library(synth DEPS ptzmr_geometry ptzmr_io ptzmr_util ${OpenCV_LIBS} PRIVATE_DEPS nlohmann_json::nlohmann_json)
