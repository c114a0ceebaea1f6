# The project's CMake helpers: one way to declare a layer library and one way to declare a test.

# Compiler warnings for every ptzmr target.
function(ptzmr_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
    -Wold-style-cast -Wcast-align -Woverloaded-virtual -Wconversion -Wno-sign-conversion
    -Wnull-dereference -Wdouble-promotion -Wformat=2 -Wimplicit-fallthrough)
  # GCC 12 reports false -Wrestrict on `"literal" + std::string` (GCC bug 105329).
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    target_compile_options(${target} PRIVATE -Wno-restrict)
  endif()
  if(PTZMR_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# ptzmr_add_library(<layer> [SRCS a.cc b.cc] [DEPS <targets linked PUBLIC>] [PRIVATE_DEPS <targets>])
# Declares the static library ptzmr_<layer> (alias ptzmr::<layer>), public headers in include/ptzmr/<layer>/.
# A layer links only layers below it: geometry -> features -> estimators -> map -> tracking -> render.
function(ptzmr_add_library layer)
  cmake_parse_arguments(ARG "" "" "SRCS;DEPS;PRIVATE_DEPS" ${ARGN})
  set(target ptzmr_${layer})
  if(NOT ARG_SRCS)
    # Every .cc of src/<layer>/ (several people add modules to a layer at once; no shared list to edit).
    file(GLOB ARG_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
    if(NOT ARG_SRCS)
      return()  # a layer with no code yet
    endif()
  endif()
  add_library(${target} STATIC ${ARG_SRCS})
  add_library(ptzmr::${layer} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${layer})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${target} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  ptzmr_set_warnings(${target})
  install(TARGETS ${target} EXPORT ptzmrTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
  set_property(GLOBAL APPEND PROPERTY PTZMR_LAYERS ${target})
endfunction()

# ptzmr_add_test(<name> SRCS <files> [LIBS <targets>] [LABELS <labels>] [TIMEOUT <s>])
# One GoogleTest executable per module (tests/<layer>/<module>_test.cc); every TEST() is its own CTest
# test so `ctest -j` spreads them over the cores. Tests find the shared data through the environment
# defaults compiled into ptzmr_testing (environment variables PTZMR_SHARED_DATA, PTZMR_TEST_TMP and
# PTZMR_BIN override them); see tests/testing/testing.h.
function(ptzmr_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SRCS;LIBS;LABELS" ${ARGN})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  add_executable(${name} ${ARG_SRCS})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} ptzmr_testing GTest::gtest GTest::gtest_main GTest::gmock)
  ptzmr_set_warnings(${name})
  set(props TIMEOUT ${ARG_TIMEOUT})
  if(ARG_LABELS)
    list(APPEND props LABELS "${ARG_LABELS}")
  endif()
  # Tests that run the ptzmr program need it built.
  add_dependencies(${name} ptzmr_cli)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ${props})
endfunction()

# ptzmr_add_layer_tests(<layer> LIBS <targets> [LABELS ...] [TIMEOUT s]): one test executable per
# tests/<layer>/<module>_test.cc, named <module>_test.
function(ptzmr_add_layer_tests)
  cmake_parse_arguments(ARG "" "TIMEOUT" "LIBS;LABELS" ${ARGN})
  file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
  foreach(test_source IN LISTS tests)
    get_filename_component(name ${test_source} NAME_WE)
    set(extra)
    if(ARG_TIMEOUT)
      list(APPEND extra TIMEOUT ${ARG_TIMEOUT})
    endif()
    if(ARG_LABELS)
      list(APPEND extra LABELS ${ARG_LABELS})
    endif()
    ptzmr_add_test(${name} SRCS ${test_source} LIBS ${ARG_LIBS} ${extra})
  endforeach()
endfunction()
