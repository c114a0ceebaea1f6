ptzmr_add_library(eval DEPS ptzmr_io ptzmr_geometry nlohmann_json::nlohmann_json)
