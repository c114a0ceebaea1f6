# Lower layers are linked where they exist (a layer with no code yet has no target).
set(PTZMR_CALIB_LAYER_DEPS)
foreach(dep ptzmr_estimators ptzmr_io ptzmr_geometry ptzmr_util)
  if(TARGET ${dep})
    list(APPEND PTZMR_CALIB_LAYER_DEPS ${dep})
  endif()
endforeach()
ptzmr_add_library(calib DEPS ${PTZMR_CALIB_LAYER_DEPS}
  ${OpenCV_LIBS} Ceres::ceres nlohmann_json::nlohmann_json)
