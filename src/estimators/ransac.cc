#include "ptzmr/estimators/ransac.h"

#include "ptzmr/util/error.h"

#include <cmath>

namespace ptzmr {

void RansacOptions::Check() const {
  Require(max_error > 0.0 && std::isfinite(max_error), "ransac: max_error must be positive");
  Require(confidence > 0.0 && confidence < 1.0, "ransac: confidence must be in (0, 1)");
  Require(min_trials >= 0 && max_trials >= 1 && min_trials <= max_trials,
          "ransac: need 0 <= min_trials <= max_trials, max_trials >= 1");
  Require(min_inliers >= 0, "ransac: min_inliers must be >= 0");
  Require(min_inlier_ratio >= 0.0 && min_inlier_ratio <= 1.0, "ransac: min_inlier_ratio must be in [0, 1]");
}

int RansacRequiredTrials(double inlier_ratio, int sample_size, double confidence, int max_trials) {
  if (!(inlier_ratio > 0.0))
    return max_trials;
  const double all_inlier = std::pow(std::min(inlier_ratio, 1.0), sample_size);
  if (all_inlier >= 1.0)
    return std::min(1, max_trials);
  // N = log(1 − p) / log(1 − w^k); log1p keeps precision when w^k is tiny.
  const double n = std::log1p(-confidence) / std::log1p(-all_inlier);
  if (!(n < static_cast<double>(max_trials)))
    return max_trials;
  return std::max(1, static_cast<int>(std::ceil(n)));
}

void ProsacSampler::Initialize(int num_data, int min_sample_size, uint64_t seed) {
  num_data_ = num_data;
  random_ = RansacRandom(seed);
  trial_ = 0;
  n_ = std::min(min_sample_size, num_data);
  // T_k = T_N · Π_{i<k} (k − i)/(N − i): the expected number of the T_N samples drawn only from the
  // k best (Chum & Matas 2005, eq. 3); T'_k = 1.
  double t = static_cast<double>(growth_trials_);
  for (int i = 0; i < min_sample_size; ++i)
    t *= static_cast<double>(min_sample_size - i) / static_cast<double>(std::max(num_data - i, 1));
  t_n_ = t;
  t_prime_n_ = 1.0;
}

void ProsacSampler::Grow(int k) {
  const double t_next = t_n_ * static_cast<double>(n_ + 1) / static_cast<double>(n_ + 1 - k);
  t_prime_n_ += std::ceil(t_next - t_n_);
  t_n_ = t_next;
  ++n_;
}

} // namespace ptzmr
