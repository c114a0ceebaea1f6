# `cmake --install` of this build into a temporary prefix, then a small user project that finds the
# package (find_package(ptzmr)), links ptzmr::geometry and ptzmr::ptzmr and runs (issue 2, part 1).
add_test(NAME install.find_package_consumer
  COMMAND ${CMAKE_COMMAND}
    -DPTZMR_BUILD_DIR=${CMAKE_BINARY_DIR}
    -DCONSUMER_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DWORK_DIR=${CMAKE_BINARY_DIR}/test_tmp/install_consumer
    -DGENERATOR=${CMAKE_GENERATOR}
    -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_install_test.cmake)
set_tests_properties(install.find_package_consumer PROPERTIES TIMEOUT 600 LABELS install RUN_SERIAL TRUE)
