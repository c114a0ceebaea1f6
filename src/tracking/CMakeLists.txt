ptzmr_add_library(tracking DEPS ptzmr_map ptzmr_features ptzmr_estimators ptzmr_io ptzmr_geometry
  ${OpenCV_LIBS} nlohmann_json::nlohmann_json Threads::Threads)
