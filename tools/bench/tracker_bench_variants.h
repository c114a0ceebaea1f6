// The tracker bench's rows of ptzmr's tracker (and (a), per-frame SIFT in it): the variants of its
// settings, one sequence tracked with one of them, and the costs of its fast path's stages.
#pragma once

#include "ptzmr/geometry/camera.h"
#include "ptzmr/map/keyray_map.h"
#include "ptzmr/tracking/tracker.h"
#include "tracker_bench_options.h"
#include "tracker_bench_sequence.h"

#include <string>
#include <vector>

namespace ptzmr::tracker_bench {

struct Row;

struct Variant {
  std::string name;
  bool klt, thread;
  int window = 15, points = 300, iterations = 30;
  bool fb = true;
  int patch_window = TrackerOptions{}.klt_patch_window_px; // 0: cv LK on the warped anchor frame
};

std::vector<Variant> MakeVariants(const BenchOptions& b);

// Tracks one sequence with one variant, appending to its row; --dump writes the per-frame CSV.
void RunVariant(const Variant& v, bool first_variant, const BenchOptions& b, const KeyRayMap& map,
                const CameraIntrinsics& cam, const Sequence& s, const std::string& dump_file, Row* row);

// Costs of the fast path's stages at this size (tracker thread CPU time, median of 20).
void PrintStageCosts(const Sequence& s, const CameraIntrinsics& cam);

} // namespace ptzmr::tracker_bench
