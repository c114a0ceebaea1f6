ptzmr_add_library(estimators DEPS ptzmr_geometry ptzmr_util Eigen3::Eigen)
