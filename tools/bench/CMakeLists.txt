# Benchmark programs: tools/bench/<name>_bench.cc -> build/tools/bench/ptzmr_<name>_bench.
# Each prints its figures beside a baseline measured in the same run (a ratio); build Release.
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
foreach(source IN LISTS bench_sources)
  get_filename_component(name ${source} NAME_WE)
  add_executable(ptzmr_${name} ${source})
  target_link_libraries(ptzmr_${name} PRIVATE ptzmr CLI11::CLI11 ${OpenCV_LIBS})
  target_compile_definitions(ptzmr_${name} PRIVATE PTZMR_DEFAULT_SHARED_DATA="${PTZMR_SHARED_DATA_DIR}")
  ptzmr_set_warnings(ptzmr_${name})
endforeach()
# The map bench's Hugin column (hugin-tools run as child processes).
target_sources(ptzmr_map_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/hugin_runner.cc)
# The tracker bench's parts (sequences, the table, the (b)/(c) baselines, ptzmr's variants).
target_sources(ptzmr_tracker_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tracker_bench_sequence.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/tracker_bench_report.cc ${CMAKE_CURRENT_SOURCE_DIR}/tracker_bench_baselines.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/tracker_bench_variants.cc)
