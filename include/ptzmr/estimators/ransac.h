// RANSAC as one template, in the manner of COLMAP (optim/ransac.h, loransac.h) and PoseLib
// (robust/ransac_impl.h): the estimator, the sampler, the scorer and the local optimisation are
// template parameters, so the per-frame loop is inlined and allocation-free after the first call.
//
// Estimator concept (see PtzPoseEstimator, RotationPairEstimator and the mock in the tests):
//
//   struct MyEstimator {
//     static constexpr int kMinSampleSize = 2;    // points in a minimal sample
//     static constexpr int kMaxNumModels = 2;     // most models one minimal sample can give
//     using Model = ...;                          // copyable, default-constructible
//     int NumData() const;                        // number of correspondences
//     // Models from the minimal sample into (*models)[0 .. n); returns n (0 = degenerate sample).
//     // Must not throw; should not allocate.
//     int Estimate(const std::array<int, kMinSampleSize>& sample,
//                  std::array<Model, kMaxNumModels>* models) const;
//     // Squared residual of every datum under the model, resized to NumData(). In the units of
//     // RansacOptions::max_error, squared (the PTZ estimators: px²).
//     void SquaredResiduals(const Model& model, std::vector<double>* squared_residuals) const;
//     // Only for RefineLocalOptimization: non-minimal fit on the given inliers, starting from
//     // *model. Returns false if it failed (the model is then ignored).
//     bool Refine(const std::vector<int>& inliers, Model* model) const;
//   };
//
// Sampler concept: void Initialize(int num_data, int min_sample_size, uint64_t seed);
//   template <size_t K> void Sample(std::array<int, K>* sample)  — K distinct indices in [0, num_data).
// Scorer concept:  static double Loss(double squared_residual, double squared_threshold) — the
//   contribution of one datum, smaller is better; a datum is an inlier iff squared_residual <
//   squared_threshold for every scorer.
// LocalOptimizer concept: static constexpr bool kEnabled; int max_rounds;
//   template <class E> bool Optimize(const E&, const std::vector<int>& inliers, typename E::Model*).
//
// The loop (Fischler & Bolles 1981; MSAC: Torr & Zisserman 2000; LO-RANSAC: Chum et al. 2003):
//   for trial = 1 .. while trial ≤ max(min_trials, min(max_trials, N_needed)):
//     draw a minimal sample, estimate its models, score each over all data;
//     on a new best: if LO is enabled, re-estimate on its inliers (up to max_rounds times while the
//     score improves); update N_needed = log(1 − confidence) / log(1 − w^k), w the best inlier ratio.
// The report's model is the best-scoring model (after LO); its inlier mask is recomputed from it.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace ptzmr {

struct RansacOptions {
  // Inlier threshold on the residual (not squared), in the estimator's units (px for PTZ poses).
  double max_error = 2.0;
  // Probability that at least one all-inlier sample is drawn, for the adaptive trial count.
  double confidence = 0.9999;
  int min_trials = 0;
  int max_trials = 10000;
  // Success needs more than kMinSampleSize inliers, at least min_inliers, and an inlier ratio of at
  // least min_inlier_ratio.
  int min_inliers = 0;
  double min_inlier_ratio = 0.0;
  uint64_t seed = 0;

  void Check() const; // throws Error
};

template <class Model> struct RansacReport {
  bool success = false;
  int num_trials = 0; // minimal samples drawn
  int num_inliers = 0;
  double inlier_ratio = 0.0;
  std::vector<char> inlier_mask; // NumData() entries, 1 = inlier of `model`
  Model model{};
  double score = std::numeric_limits<double>::infinity(); // scorer's total; smaller is better
  int num_local_optimizations = 0;                        // LO rounds that improved the score
};

// Trials needed so that an all-inlier sample of size sample_size is drawn with probability
// `confidence` when a fraction inlier_ratio of the data are inliers. Saturates at max_trials.
int RansacRequiredTrials(double inlier_ratio, int sample_size, double confidence, int max_trials);

// Seeded, portable random numbers (SplitMix64; bounded integers by Lemire's multiply-shift with
// rejection, so a seed gives the same samples on every platform and standard library).
class RansacRandom {
public:
  explicit RansacRandom(uint64_t seed = 0) : state_(seed) {}
  uint64_t Next() {
    uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  // Uniform integer in [0, n), 0 < n < 2³¹, without modulo bias (Lemire 2019).
  int Uniform(int n) {
    const uint32_t range = static_cast<uint32_t>(n);
    uint64_t m = (Next() >> 32) * range;
    uint32_t low = static_cast<uint32_t>(m);
    if (low < range) {
      const uint32_t threshold = (0u - range) % range;
      while (low < threshold) {
        m = (Next() >> 32) * range;
        low = static_cast<uint32_t>(m);
      }
    }
    return static_cast<int>(m >> 32);
  }

private:
  uint64_t state_;
};

// Uniform sampling of distinct indices (rejection of repeats; K is tiny).
class UniformSampler {
public:
  void Initialize(int num_data, int /*min_sample_size*/, uint64_t seed) {
    num_data_ = num_data;
    random_ = RansacRandom(seed);
  }
  template <size_t K> void Sample(std::array<int, K>* sample) {
    for (size_t i = 0; i < K; ++i) {
      int index;
      do {
        index = random_.Uniform(num_data_);
      } while (std::find(sample->begin(), sample->begin() + static_cast<std::ptrdiff_t>(i), index) !=
               sample->begin() + static_cast<std::ptrdiff_t>(i));
      (*sample)[i] = index;
    }
  }

private:
  int num_data_ = 0;
  RansacRandom random_;
};

// PROSAC-like progressive sampling (Chum & Matas 2005): the data must be sorted by decreasing
// match quality (index 0 best, e.g. smallest ratio-test ratio). Samples are drawn from a growing
// prefix of n best data, each containing the newest datum n − 1; n grows on the schedule of the
// paper (T'_{n+1} = T'_n + ⌈T_{n+1} − T_n⌉, T_{n+1} = T_n (n + 1)/(n + 1 − k)), so good matches are
// tried first; after growth_trials samples (or once n = N) sampling is uniform over all data.
class ProsacSampler {
public:
  explicit ProsacSampler(int growth_trials = 20000) : growth_trials_(growth_trials) {}
  void Initialize(int num_data, int min_sample_size, uint64_t seed);
  template <size_t K> void Sample(std::array<int, K>* sample) {
    ++trial_;
    while (trial_ > t_prime_n_ && n_ < num_data_)
      Grow(static_cast<int>(K));
    const bool progressive = n_ < num_data_ && trial_ <= growth_trials_;
    const int pool = progressive ? n_ - 1 : num_data_;
    const size_t first_random = progressive ? 1 : 0;
    if (progressive)
      (*sample)[0] = n_ - 1;
    for (size_t i = first_random; i < K; ++i) {
      int index;
      do {
        index = random_.Uniform(pool);
      } while (std::find(sample->begin(), sample->begin() + static_cast<std::ptrdiff_t>(i), index) !=
               sample->begin() + static_cast<std::ptrdiff_t>(i));
      (*sample)[i] = index;
    }
  }
  int prefix_size() const { return n_; } // current n (for tests)

private:
  void Grow(int k);
  int growth_trials_;
  int num_data_ = 0;
  int n_ = 0;
  int trial_ = 0;
  double t_n_ = 0.0;       // T_n (expected count of samples drawn from the n best)
  double t_prime_n_ = 0.0; // T'_n (trial at which n grows)
  RansacRandom random_;
};

// Classic RANSAC: the score counts outliers (1 each, inliers 0).
struct RansacScorer {
  static double Loss(double squared_residual, double squared_threshold) {
    return squared_residual < squared_threshold ? 0.0 : 1.0;
  }
};

// MSAC (Torr & Zisserman 2000): truncated quadratic, min(r², t²); prefers models that fit their
// inliers more tightly among those with equal support.
struct MsacScorer {
  static double Loss(double squared_residual, double squared_threshold) {
    return std::min(squared_residual, squared_threshold);
  }
};

struct NoLocalOptimization {
  static constexpr bool kEnabled = false;
  int max_rounds = 0;
  template <class Estimator>
  bool Optimize(const Estimator&, const std::vector<int>&, typename Estimator::Model*) const {
    return false;
  }
};

// LO-RANSAC: on each new best model, Estimator::Refine on its inliers, repeated while the score
// improves (at most max_rounds times).
struct RefineLocalOptimization {
  static constexpr bool kEnabled = true;
  int max_rounds = 3;
  template <class Estimator>
  bool Optimize(const Estimator& estimator, const std::vector<int>& inliers,
                typename Estimator::Model* model) const {
    return estimator.Refine(inliers, model);
  }
};

template <class Estimator, class Sampler = UniformSampler, class Scorer = MsacScorer,
          class LocalOptimizer = NoLocalOptimization>
class Ransac {
public:
  using Model = typename Estimator::Model;
  static constexpr int kSampleSize = Estimator::kMinSampleSize;

  // options must pass Check() (not checked here: this is the per-frame path).
  explicit Ransac(const RansacOptions& options, Sampler sampler = Sampler(), Scorer scorer = Scorer(),
                  LocalOptimizer local_optimizer = LocalOptimizer())
      : options_(options), sampler_(sampler), scorer_(scorer), local_optimizer_(local_optimizer) {}

  RansacReport<Model> Estimate(const Estimator& estimator) {
    RansacReport<Model> report;
    Estimate(estimator, &report);
    return report;
  }

  // Same, reusing the report's (and this object's) buffers: no allocation once they are large enough.
  void Estimate(const Estimator& estimator, RansacReport<Model>* report);

  const RansacOptions& options() const { return options_; }
  RansacOptions& options() { return options_; }
  Sampler& sampler() { return sampler_; }
  LocalOptimizer& local_optimizer() { return local_optimizer_; }

private:
  // Total loss of the model over all data; also counts its inliers. Leaves residuals in residuals_.
  double Score(const Estimator& estimator, const Model& model, int* num_inliers) {
    estimator.SquaredResiduals(model, &residuals_);
    const double t2 = options_.max_error * options_.max_error;
    double score = 0.0;
    int inliers = 0;
    for (const double r2 : residuals_) {
      score += scorer_.Loss(r2, t2);
      inliers += r2 < t2 ? 1 : 0;
    }
    *num_inliers = inliers;
    return score;
  }
  void CollectInliers() {
    const double t2 = options_.max_error * options_.max_error;
    inliers_.clear();
    for (size_t i = 0; i < residuals_.size(); ++i)
      if (residuals_[i] < t2)
        inliers_.push_back(static_cast<int>(i));
  }

  RansacOptions options_;
  Sampler sampler_;
  Scorer scorer_;
  LocalOptimizer local_optimizer_;
  std::vector<double> residuals_;
  std::vector<int> inliers_;
};

template <class Estimator, class Sampler, class Scorer, class LocalOptimizer>
void Ransac<Estimator, Sampler, Scorer, LocalOptimizer>::Estimate(const Estimator& estimator,
                                                                  RansacReport<Model>* report) {
  const int num_data = estimator.NumData();
  report->success = false;
  report->num_trials = 0;
  report->num_inliers = 0;
  report->inlier_ratio = 0.0;
  report->score = std::numeric_limits<double>::infinity();
  report->num_local_optimizations = 0;
  report->model = Model{};
  report->inlier_mask.assign(static_cast<size_t>(std::max(num_data, 0)), 0);
  if (num_data < kSampleSize)
    return;

  sampler_.Initialize(num_data, kSampleSize, options_.seed);
  std::array<int, kSampleSize> sample{};
  std::array<Model, Estimator::kMaxNumModels> models{};
  Model best_model{};
  double best_score = std::numeric_limits<double>::infinity();
  int best_inliers = 0;
  bool have_model = false;
  int needed_trials = options_.max_trials;

  int trial = 0;
  for (; trial < options_.max_trials; ++trial) {
    if (trial >= options_.min_trials && trial >= needed_trials)
      break;
    sampler_.Sample(&sample);
    const int num_models = estimator.Estimate(sample, &models);
    for (int m = 0; m < num_models; ++m) {
      int inliers = 0;
      const double score = Score(estimator, models[static_cast<size_t>(m)], &inliers);
      if (!(score < best_score))
        continue;
      best_score = score;
      best_inliers = inliers;
      best_model = models[static_cast<size_t>(m)];
      have_model = true;
      if constexpr (LocalOptimizer::kEnabled) {
        for (int round = 0; round < local_optimizer_.max_rounds; ++round) {
          // residuals_ holds the residuals of best_model here (Score was its last call).
          CollectInliers();
          if (static_cast<int>(inliers_.size()) <= kSampleSize)
            break;
          Model refined = best_model;
          if (!local_optimizer_.Optimize(estimator, inliers_, &refined))
            break;
          int refined_inliers = 0;
          const double refined_score = Score(estimator, refined, &refined_inliers);
          if (!(refined_score < best_score))
            break;
          best_score = refined_score;
          best_inliers = refined_inliers;
          best_model = refined;
          ++report->num_local_optimizations;
        }
      }
      needed_trials = RansacRequiredTrials(static_cast<double>(best_inliers) / num_data, kSampleSize,
                                           options_.confidence, options_.max_trials);
    }
  }
  report->num_trials = trial;
  if (!have_model)
    return;

  Score(estimator, best_model, &best_inliers);
  const double t2 = options_.max_error * options_.max_error;
  for (size_t i = 0; i < residuals_.size(); ++i)
    report->inlier_mask[i] = residuals_[i] < t2 ? 1 : 0;
  report->model = best_model;
  report->score = best_score;
  report->num_inliers = best_inliers;
  report->inlier_ratio = static_cast<double>(best_inliers) / num_data;
  report->success = best_inliers > kSampleSize && best_inliers >= options_.min_inliers &&
                    report->inlier_ratio >= options_.min_inlier_ratio;
}

} // namespace ptzmr
