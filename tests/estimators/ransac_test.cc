// The RANSAC template tested with a mock estimator: a 2D line y = a x + b from two points.
#include "ptzmr/estimators/ransac.h"
#include "ptzmr/util/error.h"

#include <Eigen/Core>
#include <Eigen/Dense>
#include <cmath>
#include <gtest/gtest.h>
#include <random>
#include <set>

namespace ptzmr {
namespace {

struct Line {
  double a = 0.0, b = 0.0;
};

class LineEstimator {
public:
  static constexpr int kMinSampleSize = 2;
  static constexpr int kMaxNumModels = 1;
  using Model = Line;

  explicit LineEstimator(const std::vector<Eigen::Vector2d>* points) : points_(points) {}
  int NumData() const { return static_cast<int>(points_->size()); }
  int Estimate(const std::array<int, 2>& sample, std::array<Line, 1>* models) const {
    ++num_estimate_calls;
    const Eigen::Vector2d& p = (*points_)[static_cast<size_t>(sample[0])];
    const Eigen::Vector2d& q = (*points_)[static_cast<size_t>(sample[1])];
    if (std::abs(q.x() - p.x()) < 1e-12)
      return 0;
    const double a = (q.y() - p.y()) / (q.x() - p.x());
    (*models)[0] = Line{a, p.y() - a * p.x()};
    return 1;
  }
  void SquaredResiduals(const Line& line, std::vector<double>* out) const {
    out->resize(points_->size());
    for (size_t i = 0; i < points_->size(); ++i) {
      const double r = (*points_)[i].y() - line.a * (*points_)[i].x() - line.b;
      (*out)[i] = r * r;
    }
  }
  // Least-squares line through the inliers.
  bool Refine(const std::vector<int>& inliers, Line* line) const {
    ++num_refine_calls;
    Eigen::MatrixXd a(inliers.size(), 2);
    Eigen::VectorXd y(inliers.size());
    for (size_t k = 0; k < inliers.size(); ++k) {
      const Eigen::Vector2d& p = (*points_)[static_cast<size_t>(inliers[k])];
      a(static_cast<Eigen::Index>(k), 0) = p.x();
      a(static_cast<Eigen::Index>(k), 1) = 1.0;
      y(static_cast<Eigen::Index>(k)) = p.y();
    }
    const Eigen::Vector2d x = a.colPivHouseholderQr().solve(y);
    *line = Line{x(0), x(1)};
    return true;
  }

  mutable int num_estimate_calls = 0;
  mutable int num_refine_calls = 0;

private:
  const std::vector<Eigen::Vector2d>* points_;
};

// Points: `inliers` on y = 2x + 1 (+ noise), then `outliers` at least 1 away from the line.
struct LineData {
  std::vector<Eigen::Vector2d> points;
  std::vector<char> is_inlier;
};

LineData MakeLineData(int inliers, int outliers, double noise, uint64_t seed, bool inliers_first = false) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> x(-10, 10), off(1.0, 20.0);
  std::normal_distribution<double> n(0.0, noise);
  std::bernoulli_distribution sign(0.5);
  LineData d;
  for (int i = 0; i < inliers + outliers; ++i) {
    const bool inlier = inliers_first ? i < inliers : (i % (inliers + outliers) < inliers);
    const double xi = x(rng);
    double yi = 2 * xi + 1;
    yi += inlier ? (noise > 0 ? n(rng) : 0.0) : (sign(rng) ? off(rng) : -off(rng));
    d.points.emplace_back(xi, yi);
    d.is_inlier.push_back(inlier ? 1 : 0);
  }
  if (!inliers_first) {
    // Shuffle so inliers are not contiguous.
    std::vector<size_t> order(d.points.size());
    for (size_t i = 0; i < order.size(); ++i)
      order[i] = i;
    std::shuffle(order.begin(), order.end(), rng);
    LineData s;
    for (const size_t i : order) {
      s.points.push_back(d.points[i]);
      s.is_inlier.push_back(d.is_inlier[i]);
    }
    return s;
  }
  return d;
}

TEST(Ransac, FindsLineAndExactInlierMask) {
  const LineData data = MakeLineData(50, 50, 0.0, 1);
  LineEstimator estimator(&data.points);
  RansacOptions options;
  options.max_error = 0.1;
  options.seed = 3;
  Ransac<LineEstimator> ransac(options);
  const RansacReport<Line> report = ransac.Estimate(estimator);
  ASSERT_TRUE(report.success);
  EXPECT_NEAR(report.model.a, 2.0, 1e-12);
  EXPECT_NEAR(report.model.b, 1.0, 1e-12);
  EXPECT_EQ(report.num_inliers, 50);
  EXPECT_EQ(report.inlier_mask, data.is_inlier);
  EXPECT_DOUBLE_EQ(report.inlier_ratio, 0.5);
  EXPECT_NEAR(report.score, 50 * 0.01, 1e-12); // MSAC: each outlier costs t², inliers 0
}

TEST(Ransac, TrialCountAdaptsToTheInlierRatio) {
  RansacOptions options;
  options.max_error = 0.1;
  options.confidence = 0.99;
  for (const int outliers : {10, 50, 150}) {
    const LineData data = MakeLineData(50, outliers, 0.0, 2);
    LineEstimator estimator(&data.points);
    Ransac<LineEstimator> ransac(options);
    const RansacReport<Line> report = ransac.Estimate(estimator);
    ASSERT_TRUE(report.success);
    const double w = 50.0 / (50 + outliers);
    const int needed = RansacRequiredTrials(w, 2, options.confidence, options.max_trials);
    // The true line is found before `needed` trials here, so the loop stops exactly there.
    EXPECT_EQ(report.num_trials, needed) << outliers;
    EXPECT_EQ(estimator.num_estimate_calls, report.num_trials);
  }
  EXPECT_EQ(RansacRequiredTrials(0.5, 2, 0.99, 1000), 17); // log 0.01 / log 0.75 = 16.008
  EXPECT_EQ(RansacRequiredTrials(0.0, 2, 0.99, 1000), 1000);
  EXPECT_EQ(RansacRequiredTrials(1e-4, 2, 0.99, 1000), 1000);
  EXPECT_EQ(RansacRequiredTrials(1.0, 2, 0.99, 1000), 1);
}

TEST(Ransac, MinAndMaxTrialsAreHonoured) {
  const LineData data = MakeLineData(50, 10, 0.0, 4);
  LineEstimator estimator(&data.points);
  RansacOptions options;
  options.max_error = 0.1;
  options.min_trials = 200;
  EXPECT_EQ(Ransac<LineEstimator>(options).Estimate(estimator).num_trials, 200);
  options.min_trials = 0;
  options.max_trials = 3;
  options.confidence = 0.999999;
  const LineData hard = MakeLineData(5, 200, 0.0, 4);
  LineEstimator hard_estimator(&hard.points);
  EXPECT_EQ(Ransac<LineEstimator>(options).Estimate(hard_estimator).num_trials, 3);
}

TEST(Ransac, SameSeedSameResultDifferentSeedDifferentSamples) {
  const LineData data = MakeLineData(30, 70, 0.05, 5);
  RansacOptions options;
  options.max_error = 0.2;
  options.seed = 99;
  LineEstimator e1(&data.points), e2(&data.points);
  const RansacReport<Line> r1 = Ransac<LineEstimator>(options).Estimate(e1);
  const RansacReport<Line> r2 = Ransac<LineEstimator>(options).Estimate(e2);
  EXPECT_EQ(r1.num_trials, r2.num_trials);
  EXPECT_EQ(r1.model.a, r2.model.a);
  EXPECT_EQ(r1.model.b, r2.model.b);
  EXPECT_EQ(r1.inlier_mask, r2.inlier_mask);

  // The sampler's sequence is a function of the seed.
  auto sequence = [](uint64_t seed) {
    UniformSampler s;
    s.Initialize(100, 2, seed);
    std::vector<std::array<int, 2>> out(50);
    for (auto& sample : out)
      s.Sample(&sample);
    return out;
  };
  EXPECT_EQ(sequence(7), sequence(7));
  EXPECT_NE(sequence(7), sequence(8));
}

TEST(Ransac, NoConsensusMeansNoSuccess) {
  // Random points: any two define a line, no third point lies on it within 1e-9.
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> u(-10, 10);
  std::vector<Eigen::Vector2d> points;
  for (int i = 0; i < 40; ++i)
    points.emplace_back(u(rng), u(rng));
  LineEstimator estimator(&points);
  RansacOptions options;
  options.max_error = 1e-9;
  options.max_trials = 500;
  const RansacReport<Line> report = Ransac<LineEstimator>(options).Estimate(estimator);
  EXPECT_FALSE(report.success);
  EXPECT_EQ(report.num_trials, 500);
  EXPECT_EQ(report.num_inliers, 2); // the best model holds just its own sample

  // Too few data: nothing to sample.
  std::vector<Eigen::Vector2d> one = {Eigen::Vector2d(1, 1)};
  LineEstimator tiny(&one);
  const RansacReport<Line> none = Ransac<LineEstimator>(options).Estimate(tiny);
  EXPECT_FALSE(none.success);
  EXPECT_EQ(none.num_trials, 0);
  EXPECT_EQ(none.inlier_mask.size(), 1u);

  // min_inliers and min_inlier_ratio gate success.
  const LineData data = MakeLineData(20, 80, 0.0, 7);
  LineEstimator e(&data.points);
  options.max_error = 0.1;
  options.max_trials = 10000;
  options.min_inlier_ratio = 0.3;
  EXPECT_FALSE(Ransac<LineEstimator>(options).Estimate(e).success);
  options.min_inlier_ratio = 0.1;
  options.min_inliers = 25;
  EXPECT_FALSE(Ransac<LineEstimator>(options).Estimate(e).success);
  options.min_inliers = 20;
  EXPECT_TRUE(Ransac<LineEstimator>(options).Estimate(e).success);
}

TEST(Ransac, LocalOptimizationIsCalledAndImprovesTheFit) {
  // Noisy inliers: the minimal-sample line is off; LO's least squares on the inliers is better.
  double error_plain = 0.0, error_lo = 0.0;
  int lo_rounds = 0;
  for (uint64_t seed = 0; seed < 20; ++seed) {
    const LineData data = MakeLineData(100, 100, 0.1, 100 + seed);
    RansacOptions options;
    options.max_error = 0.3;
    options.seed = seed;
    LineEstimator plain_estimator(&data.points), lo_estimator(&data.points);
    const RansacReport<Line> plain = Ransac<LineEstimator>(options).Estimate(plain_estimator);
    const RansacReport<Line> lo =
        Ransac<LineEstimator, UniformSampler, MsacScorer, RefineLocalOptimization>(options).Estimate(
            lo_estimator);
    ASSERT_TRUE(plain.success);
    ASSERT_TRUE(lo.success);
    EXPECT_EQ(plain_estimator.num_refine_calls, 0);
    EXPECT_GT(lo_estimator.num_refine_calls, 0);
    EXPECT_LE(lo.score, plain.score);
    lo_rounds += lo.num_local_optimizations;
    error_plain += std::abs(plain.model.a - 2.0);
    error_lo += std::abs(lo.model.a - 2.0);
  }
  EXPECT_GT(lo_rounds, 20);
  EXPECT_LT(error_lo, 0.5 * error_plain);
}

TEST(Ransac, ClassicScorerCountsOutliers) {
  const LineData data = MakeLineData(40, 60, 0.0, 8);
  LineEstimator estimator(&data.points);
  RansacOptions options;
  options.max_error = 0.1;
  const RansacReport<Line> report =
      Ransac<LineEstimator, UniformSampler, RansacScorer>(options).Estimate(estimator);
  ASSERT_TRUE(report.success);
  EXPECT_EQ(report.score, 60.0);
  EXPECT_EQ(report.inlier_mask, data.is_inlier);
}

TEST(Ransac, ReusedReportAndObjectGiveTheSameResult) {
  const LineData data = MakeLineData(30, 30, 0.0, 9);
  LineEstimator estimator(&data.points);
  RansacOptions options;
  options.max_error = 0.1;
  Ransac<LineEstimator> ransac(options);
  RansacReport<Line> report;
  ransac.Estimate(estimator, &report);
  const int trials = report.num_trials;
  ransac.Estimate(estimator, &report);
  EXPECT_EQ(report.num_trials, trials);
  EXPECT_EQ(report.inlier_mask, data.is_inlier);
}

TEST(UniformSampler, DistinctIndicesCoveringTheRange) {
  UniformSampler sampler;
  sampler.Initialize(10, 3, 1);
  std::vector<int> counts(10, 0);
  for (int t = 0; t < 30000; ++t) {
    std::array<int, 3> s;
    sampler.Sample(&s);
    EXPECT_NE(s[0], s[1]);
    EXPECT_NE(s[0], s[2]);
    EXPECT_NE(s[1], s[2]);
    for (const int i : s) {
      ASSERT_GE(i, 0);
      ASSERT_LT(i, 10);
      ++counts[static_cast<size_t>(i)];
    }
  }
  // Expected 9000 each; binomial σ ≈ 87.
  for (const int c : counts)
    EXPECT_NEAR(c, 9000, 500);
}

TEST(ProsacSampler, GrowsFromTheBestData) {
  ProsacSampler sampler(1000);
  sampler.Initialize(100, 2, 1);
  std::array<int, 2> s;
  sampler.Sample(&s);
  EXPECT_EQ(std::set<int>(s.begin(), s.end()), (std::set<int>{0, 1})); // the two best first
  int max_index_early = 0;
  for (int t = 1; t < 50; ++t) {
    sampler.Sample(&s);
    EXPECT_NE(s[0], s[1]);
    EXPECT_EQ(s[0], sampler.prefix_size() - 1); // each sample holds the newest datum
    max_index_early = std::max({max_index_early, s[0], s[1]});
  }
  EXPECT_LT(max_index_early, 100);
  EXPECT_GT(sampler.prefix_size(), 2);
  // After growth_trials samples: uniform over everything.
  std::set<int> seen;
  for (int t = 50; t < 3000; ++t) {
    sampler.Sample(&s);
    EXPECT_NE(s[0], s[1]);
    seen.insert(s[0]);
    seen.insert(s[1]);
  }
  EXPECT_EQ(seen.size(), 100u);
}

TEST(ProsacSampler, FindsModelSoonerWhenGoodMatchesComeFirst) {
  // 10 inliers first among 300: an all-inlier pair comes once per ~1000 uniform trials, so 20
  // trials are not enough for uniform sampling, while PROSAC's first sample is all-inlier.
  const LineData data = MakeLineData(10, 290, 0.0, 10, /*inliers_first=*/true);
  RansacOptions options;
  options.max_error = 0.1;
  options.max_trials = 20;
  LineEstimator uniform_estimator(&data.points), prosac_estimator(&data.points);
  const auto uniform = Ransac<LineEstimator>(options).Estimate(uniform_estimator);
  const auto prosac = Ransac<LineEstimator, ProsacSampler>(options).Estimate(prosac_estimator);
  EXPECT_NE(uniform.inlier_mask, data.is_inlier); // some chance line through outliers at best
  ASSERT_TRUE(prosac.success);
  EXPECT_EQ(prosac.inlier_mask, data.is_inlier);
  // With enough trials uniform sampling finds it too.
  options.max_trials = 100000;
  LineEstimator again(&data.points);
  const auto uniform_long = Ransac<LineEstimator>(options).Estimate(again);
  ASSERT_TRUE(uniform_long.success);
  EXPECT_EQ(uniform_long.inlier_mask, data.is_inlier);
}

TEST(RansacOptions, CheckRejectsBadValues) {
  RansacOptions options;
  EXPECT_NO_THROW(options.Check());
  options.confidence = 1.0;
  EXPECT_THROW(options.Check(), Error);
  options = RansacOptions();
  options.max_error = -1;
  EXPECT_THROW(options.Check(), Error);
  options = RansacOptions();
  options.min_trials = 10;
  options.max_trials = 5;
  EXPECT_THROW(options.Check(), Error);
}

} // namespace
} // namespace ptzmr
