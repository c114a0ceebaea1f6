// Descriptor matching with Lowe's ratio test (Lowe 2004, §7.1): brute force, FLANN kd-trees (Muja &
// Lowe 2009), and spatially gated matching for tracking, where each frame feature is compared only
// with the candidates (key-rays projected into the frame at the predicted pose) that lie within a
// gate radius of it.
//
// Convention: `query` indexes the first set (the frame's features), `train` the second (the map's
// key-rays or another image's features), as in OpenCV's cv::DMatch. Distances are L2 between
// descriptors (CV_32F rows; SIFT's are 128 floats).
#pragma once

#include "ptzmr/features/sift.h"

#include <Eigen/Core>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

namespace ptzmr {

struct Match {
  int query = -1;
  int train = -1;
  float distance = 0.0f; // L2 distance of the two descriptors
};

enum class MatcherType {
  kBruteForce, // exact nearest neighbours
  kFlann,      // randomized kd-trees: approximate, fast for large train sets
};

struct MatchOptions {
  MatcherType type = MatcherType::kBruteForce;
  // Lowe's ratio test: keep the nearest train descriptor if d1 < max_ratio · d2 (d2 = second nearest;
  // with a single train descriptor the test passes). 1 disables the test.
  double max_ratio = 0.8;
  // Keep only matches whose distance is at most this (0 = no limit).
  double max_distance = 0.0;
  // Mutual check: the query must also be the train descriptor's nearest query.
  bool mutual = false;
  // FLANN: number of randomized kd-trees and leaves visited per search (more = slower, more exact).
  int flann_trees = 4;
  int flann_checks = 64;

  void Check() const; // throws Error
};

// Matches every query row against the train rows. Returns at most one match per query, in query order.
// Either set empty → no matches. Throws Error on descriptors of different width or a type other than
// CV_32F.
std::vector<Match> MatchDescriptors(const cv::Mat& query_descriptors, const cv::Mat& train_descriptors,
                                    const MatchOptions& options);

// A train set indexed once and queried many times (relocalisation against a whole map). The index keeps
// a reference-counted copy of the descriptors. Query() may be called from one thread at a time.
class DescriptorIndex {
public:
  DescriptorIndex(const cv::Mat& train_descriptors, const MatchOptions& options);
  ~DescriptorIndex();
  DescriptorIndex(DescriptorIndex&&) noexcept;
  DescriptorIndex& operator=(DescriptorIndex&&) noexcept;

  std::vector<Match> Query(const cv::Mat& query_descriptors) const;
  int size() const { return train_.rows; }

private:
  struct Flann;
  cv::Mat train_;
  MatchOptions options_;
  std::unique_ptr<Flann> flann_; // null for brute force
};

struct GatedMatchOptions {
  // A frame feature at pixel p is compared with the candidates predicted within this distance (px).
  double gate_radius_px = 20.0;
  // Ratio test among the candidates inside the gate (one candidate alone passes it).
  double max_ratio = 0.8;
  // Keep only matches whose descriptor distance is at most this (0 = no limit). A gate often holds a
  // single candidate, which the ratio test cannot reject, so gating needs an absolute bound. OpenCV's
  // SIFT descriptors have norm 512; measured on a real texture (tests/features/matching_test.cc):
  // correct matches at median distance ≈ 66, wrong ones ≈ 420; 250 keeps 97 % of the correct ones and
  // cuts wrong matches from 11 % to 1.3 %.
  double max_distance = 250.0;
  // Mutual check: the frame feature must also be the candidate's nearest among the frame features
  // inside the candidate's gate (the gate is symmetric, so both sides see the same pairs).
  bool mutual = false;

  void Check() const; // throws Error
};

// Spatially gated matching. query = the frame's features (descriptors, pixels), train = candidates
// (descriptors, predicted pixels, e.g. key-rays projected at the predicted pose). A uniform grid of
// cell size gate_radius_px over the candidates finds those within the gate of each frame feature.
// Cost O(N_query · candidates per gate) instead of O(N_query · N_train). Returns at most one match per
// query, in query order. Throws Error on inconsistent sizes or descriptor types.
std::vector<Match> MatchGated(const cv::Mat& query_descriptors, const std::vector<Eigen::Vector2d>& query_px,
                              const cv::Mat& train_descriptors,
                              const std::vector<Eigen::Vector2d>& train_predicted_px,
                              const GatedMatchOptions& options);
// The same with the frame's FeatureSet as the query side.
std::vector<Match> MatchGated(const FeatureSet& frame, const cv::Mat& train_descriptors,
                              const std::vector<Eigen::Vector2d>& train_predicted_px,
                              const GatedMatchOptions& options);

} // namespace ptzmr
