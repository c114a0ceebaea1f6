// The tracker bench's baselines (b), the paper's small-angle ray formula, and (c), global matching with
// no prior, both on per-frame SIFT; (a), per-frame SIFT in ptzmr's tracker, is a variant.
#pragma once

#include "ptzmr/geometry/camera.h"
#include "ptzmr/map/keyray_map.h"
#include "tracker_bench_sequence.h"

namespace ptzmr::tracker_bench {

struct Row;

// (b) and (c) on one sequence: per-frame SIFT (one detection, charged to both: the result is the
// same), then (c) global matching and the exact pose, (b) matching gated at the previous pose and
// the small-angle pose from the inliers. Both run on this thread: CPU is its CPU time.
void RunSiftBaselines(const KeyRayMap& map, const CameraIntrinsics& cam, const Sequence& s, Row* small,
                      Row* global);

} // namespace ptzmr::tracker_bench
