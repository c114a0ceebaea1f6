ptzmr_add_library(map DEPS ptzmr_features ptzmr_estimators ptzmr_io ptzmr_geometry ptzmr_util
  ${OpenCV_LIBS} Ceres::ceres SQLite::SQLite3 nlohmann_json::nlohmann_json Threads::Threads)
