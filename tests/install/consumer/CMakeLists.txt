# A user's own program built against an installed ptzmr.
cmake_minimum_required(VERSION 3.25)
project(ptzmr_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(ptzmr 0.1 REQUIRED)
add_executable(ptzmr_consumer main.cc)
target_link_libraries(ptzmr_consumer PRIVATE ptzmr::geometry)
# The umbrella target must resolve as well.
add_executable(ptzmr_consumer_all main.cc)
target_link_libraries(ptzmr_consumer_all PRIVATE ptzmr::ptzmr)
