// The tracker bench's options: tracker_bench.cc reads them from the command line, the variants and the
// table take them from there.
#pragma once

#include "ptzmr/tracking/tracker.h"
#include "ptzmr/util/error.h"

#include <set>
#include <string>
#include <vector>

namespace ptzmr::tracker_bench {

struct BenchOptions {
  int width = 1280, height = 720, frames = 100;
  std::string panorama_path;
  // Three seeds keep the default run (baselines and the long run included) near 4 min on one core.
  std::vector<unsigned> seeds = {9, 5, 7};
  int long_frames = 3000;
  bool baselines = true, sweep = false;
  bool only_a = false;      // of the baselines, (a) only
  bool fixed_start = false; // every seed starts at the same pose (before per-seed starts)
  std::string dump_path;
  TrackerOptions tracker; // ptzmr's settings from the command line

  void Check() const {
    Require(width >= 64 && height >= 64, "--width and --height must be at least 64 px");
    Require(frames >= 2, "--frames must be at least 2");
    Require(!seeds.empty(), "--seeds needs at least one seed");
    Require(std::set<unsigned>(seeds.begin(), seeds.end()).size() == seeds.size(),
            "--seeds lists a seed twice");
    Require(long_frames >= 0, "--long-frames must be >= 0");
    tracker.Check();
  }
};

} // namespace ptzmr::tracker_bench
