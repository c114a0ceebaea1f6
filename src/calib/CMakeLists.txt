ptzmr_add_library(calib DEPS ptzmr_estimators ptzmr_io ptzmr_geometry ptzmr_util
  ${OpenCV_LIBS} Ceres::ceres nlohmann_json::nlohmann_json)
