#include "ptzmr/features/matching.h"

#include "ptzmr/util/error.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/features2d.hpp>
#include <opencv2/flann.hpp>
#include <string>
#include <unordered_map>

namespace ptzmr {
namespace {

constexpr float kInfinity = std::numeric_limits<float>::infinity();

void CheckDescriptors(const cv::Mat& descriptors, const char* what) {
  if (descriptors.empty())
    return;
  Require(descriptors.type() == CV_32FC1, std::string("matching: ") + what + " descriptors must be CV_32F");
  Require(descriptors.cols > 0, std::string("matching: ") + what + " descriptors have no columns");
}

void CheckPair(const cv::Mat& query, const cv::Mat& train) {
  CheckDescriptors(query, "query");
  CheckDescriptors(train, "train");
  if (!query.empty() && !train.empty()) {
    Require(query.cols == train.cols, "matching: query and train descriptors differ in width (" +
                                          std::to_string(query.cols) + " vs " + std::to_string(train.cols) +
                                          ")");
  }
}

// The nearest and second-nearest neighbour of one query row.
struct Nearest2 {
  int best = -1;
  float best_distance = kInfinity;
  float second_distance = kInfinity;

  void Offer(int index, float distance) {
    if (distance < best_distance) {
      second_distance = best_distance;
      best_distance = distance;
      best = index;
    } else if (distance < second_distance) {
      second_distance = distance;
    }
  }
};

bool PassesTests(const Nearest2& n, double max_ratio, double max_distance) {
  if (n.best < 0)
    return false;
  if (max_distance > 0.0 && static_cast<double>(n.best_distance) > max_distance)
    return false;
  if (max_ratio < 1.0 && std::isfinite(n.second_distance) &&
      !(static_cast<double>(n.best_distance) < max_ratio * static_cast<double>(n.second_distance))) {
    return false;
  }
  return true;
}

// k nearest (k <= 2) of each query row by brute force (OpenCV's vectorised batch distance).
std::vector<Nearest2> BruteForceNearest(const cv::Mat& query, const cv::Mat& train) {
  std::vector<Nearest2> nearest(static_cast<std::size_t>(query.rows));
  cv::BFMatcher matcher(cv::NORM_L2, false);
  std::vector<std::vector<cv::DMatch>> knn;
  matcher.knnMatch(query, train, knn, std::min(2, train.rows));
  for (const auto& list : knn) {
    for (const cv::DMatch& m : list)
      nearest[static_cast<std::size_t>(m.queryIdx)].Offer(m.trainIdx, m.distance);
  }
  return nearest;
}

std::vector<Nearest2> FlannNearest(cv::flann::Index& index, const cv::Mat& query, int train_rows,
                                   int checks) {
  std::vector<Nearest2> nearest(static_cast<std::size_t>(query.rows));
  const int k = std::min(2, train_rows);
  cv::Mat indices(query.rows, k, CV_32S), squared(query.rows, k, CV_32F);
  index.knnSearch(query, indices, squared, k, cv::flann::SearchParams(checks));
  for (int r = 0; r < query.rows; ++r) {
    for (int j = 0; j < k; ++j) {
      const int train = indices.at<int>(r, j);
      if (train < 0 || train >= train_rows)
        continue; // FLANN found fewer than k
      nearest[static_cast<std::size_t>(r)].Offer(train, std::sqrt(std::max(0.0f, squared.at<float>(r, j))));
    }
  }
  return nearest;
}

std::vector<Match> Select(const std::vector<Nearest2>& nearest, const std::vector<Nearest2>* reverse,
                          double max_ratio, double max_distance) {
  std::vector<Match> matches;
  for (std::size_t q = 0; q < nearest.size(); ++q) {
    const Nearest2& n = nearest[q];
    if (!PassesTests(n, max_ratio, max_distance))
      continue;
    if (reverse != nullptr && (*reverse)[static_cast<std::size_t>(n.best)].best != static_cast<int>(q))
      continue;
    matches.push_back({static_cast<int>(q), n.best, n.best_distance});
  }
  return matches;
}

} // namespace

void MatchOptions::Check() const {
  Require(std::isfinite(max_ratio) && max_ratio > 0.0 && max_ratio <= 1.0,
          "matching: max_ratio must be in (0, 1]");
  Require(std::isfinite(max_distance) && max_distance >= 0.0,
          "matching: max_distance must be >= 0 (0 = no limit)");
  Require(flann_trees >= 1 && flann_trees <= 64, "matching: flann_trees must be in [1, 64]");
  Require(flann_checks >= 1, "matching: flann_checks must be >= 1");
}

void GatedMatchOptions::Check() const {
  Require(std::isfinite(gate_radius_px) && gate_radius_px > 0.0,
          "gated matching: gate_radius_px must be > 0");
  Require(std::isfinite(max_ratio) && max_ratio > 0.0 && max_ratio <= 1.0,
          "gated matching: max_ratio must be in (0, 1]");
  Require(std::isfinite(max_distance) && max_distance >= 0.0,
          "gated matching: max_distance must be >= 0 (0 = no limit)");
}

std::vector<Match> MatchDescriptors(const cv::Mat& query_descriptors, const cv::Mat& train_descriptors,
                                    const MatchOptions& options) {
  DescriptorIndex index(train_descriptors, options);
  return index.Query(query_descriptors);
}

// Built in place: cv::flann::Index owns a raw pointer and must never be copied or moved.
struct DescriptorIndex::Flann {
  Flann(const cv::Mat& descriptors, int trees)
      : index(descriptors, cv::flann::KDTreeIndexParams(trees), cvflann::FLANN_DIST_L2) {}
  cv::flann::Index index;
};

DescriptorIndex::DescriptorIndex(const cv::Mat& train_descriptors, const MatchOptions& options)
    : train_(train_descriptors), options_(options) {
  options_.Check();
  CheckDescriptors(train_, "train");
  if (options_.type == MatcherType::kFlann && !train_.empty()) {
    flann_ = std::make_unique<Flann>(train_, options_.flann_trees);
  }
}

DescriptorIndex::~DescriptorIndex() = default;
DescriptorIndex::DescriptorIndex(DescriptorIndex&&) noexcept = default;
DescriptorIndex& DescriptorIndex::operator=(DescriptorIndex&&) noexcept = default;

std::vector<Match> DescriptorIndex::Query(const cv::Mat& query_descriptors) const {
  CheckPair(query_descriptors, train_);
  if (query_descriptors.empty() || train_.empty())
    return {};
  std::vector<Nearest2> nearest, reverse;
  if (flann_) {
    nearest = FlannNearest(flann_->index, query_descriptors, train_.rows, options_.flann_checks);
    if (options_.mutual) {
      Flann query_index(query_descriptors, options_.flann_trees);
      reverse = FlannNearest(query_index.index, train_, query_descriptors.rows, options_.flann_checks);
    }
  } else {
    nearest = BruteForceNearest(query_descriptors, train_);
    if (options_.mutual)
      reverse = BruteForceNearest(train_, query_descriptors);
  }
  return Select(nearest, options_.mutual ? &reverse : nullptr, options_.max_ratio, options_.max_distance);
}

std::vector<Match> MatchGated(const cv::Mat& query_descriptors, const std::vector<Eigen::Vector2d>& query_px,
                              const cv::Mat& train_descriptors,
                              const std::vector<Eigen::Vector2d>& train_predicted_px,
                              const GatedMatchOptions& options) {
  options.Check();
  CheckPair(query_descriptors, train_descriptors);
  Require(static_cast<std::size_t>(query_descriptors.rows) == query_px.size(),
          "gated matching: query descriptors and pixels differ in number");
  Require(static_cast<std::size_t>(train_descriptors.rows) == train_predicted_px.size(),
          "gated matching: train descriptors and predicted pixels differ in number");
  if (query_px.empty() || train_predicted_px.empty())
    return {};

  // Uniform grid over the candidates, cell = gate radius: a gate touches at most 3 × 3 cells.
  const double cell = options.gate_radius_px;
  const double gate_sq = cell * cell;
  auto cell_of = [cell](double v) { return static_cast<long long>(std::floor(v / cell)); };
  auto key = [](long long cx, long long cy) { return (cx << 32) ^ (cy & 0xffffffffLL); };
  std::unordered_map<long long, std::vector<int>> grid;
  grid.reserve(train_predicted_px.size());
  for (std::size_t t = 0; t < train_predicted_px.size(); ++t) {
    const Eigen::Vector2d& p = train_predicted_px[t];
    if (!p.allFinite())
      continue;
    grid[key(cell_of(p.x()), cell_of(p.y()))].push_back(static_cast<int>(t));
  }

  using Descriptor = Eigen::Map<const Eigen::VectorXf>;
  const int width = query_descriptors.cols;
  std::vector<Nearest2> nearest(query_px.size());
  std::vector<Nearest2> reverse(options.mutual ? train_predicted_px.size() : 0);
  for (std::size_t q = 0; q < query_px.size(); ++q) {
    const Eigen::Vector2d& p = query_px[q];
    if (!p.allFinite())
      continue;
    const Descriptor dq(query_descriptors.ptr<float>(static_cast<int>(q)), width);
    const long long cx = cell_of(p.x()), cy = cell_of(p.y());
    for (long long gy = cy - 1; gy <= cy + 1; ++gy) {
      for (long long gx = cx - 1; gx <= cx + 1; ++gx) {
        const auto it = grid.find(key(gx, gy));
        if (it == grid.end())
          continue;
        for (const int t : it->second) {
          if ((train_predicted_px[static_cast<std::size_t>(t)] - p).squaredNorm() > gate_sq)
            continue;
          const Descriptor dt(train_descriptors.ptr<float>(t), width);
          const float distance = std::sqrt((dq - dt).squaredNorm());
          nearest[q].Offer(t, distance);
          if (options.mutual)
            reverse[static_cast<std::size_t>(t)].Offer(static_cast<int>(q), distance);
        }
      }
    }
  }
  return Select(nearest, options.mutual ? &reverse : nullptr, options.max_ratio, options.max_distance);
}

std::vector<Match> MatchGated(const FeatureSet& frame, const cv::Mat& train_descriptors,
                              const std::vector<Eigen::Vector2d>& train_predicted_px,
                              const GatedMatchOptions& options) {
  return MatchGated(frame.descriptors, frame.Pixels(), train_descriptors, train_predicted_px, options);
}

} // namespace ptzmr
