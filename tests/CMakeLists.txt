# Shared test helpers (temporary folders, shared-data paths, running the ptzmr program).
add_library(ptzmr_testing STATIC testing/testing.cc testing/child_process.cc testing/rtsp_server.cc)
target_include_directories(ptzmr_testing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ptzmr_testing PUBLIC GTest::gtest ${OpenCV_LIBS})
target_compile_definitions(ptzmr_testing PRIVATE
  PTZMR_DEFAULT_SHARED_DATA="${PTZMR_SHARED_DATA_DIR}"
  PTZMR_DEFAULT_TEST_TMP="${CMAKE_BINARY_DIR}/test_tmp"
  PTZMR_DEFAULT_BIN="$<TARGET_FILE:ptzmr_cli>"
  PTZMR_DEFAULT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
ptzmr_set_warnings(ptzmr_testing)

foreach(layer util geometry io features estimators synth eval map tracking render calib steer ptu cli install)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/CMakeLists.txt)
    add_subdirectory(${layer})
  endif()
endforeach()
