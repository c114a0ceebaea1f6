// The tracker bench's sequences: one synthetic commanded move per seed (rendered, encoded and decoded),
// all seeds' truth pooled; with the clocks and the quantile every part of the bench uses.
#pragma once

#include "ptzmr/geometry/camera.h"
#include "ptzmr/synth/dataset_synth.h"

#include <chrono>
#include <opencv2/core.hpp>
#include <vector>

namespace ptzmr::tracker_bench {

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t);

// CPU time of the calling thread (the tracker's own thread; the detection thread is counted apart).
double ThreadCpuSeconds();

double Quantile(std::vector<double> v, double q);

// One seed's commanded move: true poses, decoded frames, and which frames move.
struct Sequence {
  unsigned seed = 0;
  std::vector<PtzPose> truth;
  std::vector<bool> moving; // true pose differs from the previous frame's (frame 0: false)
  std::vector<cv::Mat> images;
  double decode_s = 0.0;
};

// Renders the sequence to an MJPG file of this process (two benches at once must not write and
// decode each other's sequence), then decodes it, timed apart from the methods.
Sequence MakeSequence(const cv::Mat& pano, const CameraIntrinsics& cam, const CommandedMoveOptions& law,
                      int frames, unsigned seed);

// The law with a start pose of its own for this seed, inside its box (5 deg and 5 % of focal length in
// from its edges): sequences that all start at one pose share its first frames' error (a static start
// is posed the same in every one), so their pooled figures would rest on one draw.
CommandedMoveOptions SeedStart(CommandedMoveOptions law, unsigned seed);

// All seeds' frames, in order: the rows' poses line up with these.
struct PooledTruth {
  std::vector<PtzPose> pose;
  std::vector<bool> moving;
  std::vector<int> seed_index; // into BenchOptions::seeds
  void Append(const Sequence& s, int index) {
    pose.insert(pose.end(), s.truth.begin(), s.truth.end());
    moving.insert(moving.end(), s.moving.begin(), s.moving.end());
    seed_index.insert(seed_index.end(), s.truth.size(), index);
  }
};

} // namespace ptzmr::tracker_bench
