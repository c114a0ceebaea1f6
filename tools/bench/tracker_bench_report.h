// The tracker bench's table: per method (row) its time, CPU and aligned errors against the pooled truth,
// over all seeds and per seed.
#pragma once

#include "ptzmr/geometry/camera.h"
#include "ptzmr/tracking/tracker.h"
#include "tracker_bench_options.h"
#include "tracker_bench_sequence.h"

#include <string>
#include <vector>

namespace ptzmr::tracker_bench {

struct Row {
  std::string name;
  double ms = 0;           // wall time, all seeds
  double cpu_ms = 0;       // tracker thread CPU time, all seeds
  double detect_ms = 0;    // detection thread time, all seeds
  double first_cpu_ms = 0; // the first frames' (one per seed: relocalisation against the whole map)
  int runs = 0;            // sequences run (first frames)
  int sift_frames = -1;    // SIFT frames on the tracker thread (-1: not counted)
  TrackerDetections detections;
  std::vector<double> frame_cpu; // per frame, ms
  std::vector<PtzPose> poses;
  std::vector<bool> ok;
};

// The table, pooled over all seeds, then one accuracy line per seed and the threads' split.
void PrintTable(const BenchOptions& b, const std::vector<Row>& rows, int a_index, const PooledTruth& truth,
                double decode_s);

} // namespace ptzmr::tracker_bench
