ptzmr_add_library(io
  SRCS atomic_file.cc csv.cc dataset.cc
  DEPS ptzmr_util)
