// The benches' CPU clock: CPU seconds of the whole process (every thread, OpenCV's and Ceres' pools
// included), beside the wall time, so that a figure taken on a loaded machine still tells the work.
#pragma once

#include <ctime>

namespace ptzmr::bench {

inline double ProcessCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

} // namespace ptzmr::bench
