ptzmr_add_library(geometry
  SRCS angles.cc rotation.cc distortion.cc camera.cc equirect.cc
  DEPS Eigen3::Eigen)
