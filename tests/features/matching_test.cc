// Descriptor matching: ratio test, mutual check, FLANN against brute force, spatial gating; on views of
// a real texture with a known similarity transform (truth), and on constructed descriptors.
#include "ptzmr/features/matching.h"
#include "ptzmr/util/error.h"
#include "test_images.h"

#include <cmath>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <random>

namespace ptzmr {
namespace {

// Two views of the panorama crop: `view` = rotation by 12° about the centre, scale 0.9, shift (7, −4).
struct ViewPair {
  FeatureSet base, view;
  cv::Matx23d view_from_base;

  Eigen::Vector2d Map(const Eigen::Vector2d& p) const {
    return {view_from_base(0, 0) * p.x() + view_from_base(0, 1) * p.y() + view_from_base(0, 2),
            view_from_base(1, 0) * p.x() + view_from_base(1, 1) * p.y() + view_from_base(1, 2)};
  }
  // A match view(query) ↔ base(train) is correct if the truth maps the base keypoint within 2 px.
  bool Correct(const Match& m) const {
    return (Map(base.Pixel(static_cast<std::size_t>(m.train))) -
            view.Pixel(static_cast<std::size_t>(m.query)))
               .norm() < 2.0;
  }
  double CorrectFraction(const std::vector<Match>& matches) const {
    if (matches.empty())
      return 0.0;
    std::size_t correct = 0;
    for (const Match& m : matches)
      correct += Correct(m) ? 1 : 0;
    return static_cast<double>(correct) / static_cast<double>(matches.size());
  }
};

const ViewPair& Views() {
  static const ViewPair pair = [] {
    const cv::Mat& image = testing::PanoramaCrop();
    const cv::Point2f center(static_cast<float>(image.cols - 1) / 2.0f,
                             static_cast<float>(image.rows - 1) / 2.0f);
    cv::Mat affine = cv::getRotationMatrix2D(center, 12.0, 0.9);
    affine.at<double>(0, 2) += 7.0;
    affine.at<double>(1, 2) -= 4.0;
    cv::Mat warped;
    cv::warpAffine(image, warped, affine, image.size(), cv::INTER_LANCZOS4, cv::BORDER_REFLECT);
    SiftOptions options;
    options.max_features = 1500;
    ViewPair p;
    p.base = DetectSift(image, options);
    p.view = DetectSift(warped, options);
    p.view_from_base = cv::Matx23d(affine);
    return p;
  }();
  return pair;
}

void ExpectOneMatchPerQueryInOrder(const std::vector<Match>& matches, int train_rows) {
  for (std::size_t i = 0; i < matches.size(); ++i) {
    EXPECT_GE(matches[i].train, 0);
    EXPECT_LT(matches[i].train, train_rows);
    if (i > 0) {
      EXPECT_LT(matches[i - 1].query, matches[i].query);
    }
  }
}

TEST(Matching, BruteForceRatioTestOnRotatedView) {
  const ViewPair& v = Views();
  const std::vector<Match> matches = MatchDescriptors(v.view.descriptors, v.base.descriptors, MatchOptions());
  ASSERT_GT(matches.size(), 400u);
  ExpectOneMatchPerQueryInOrder(matches, v.base.descriptors.rows);
  EXPECT_GT(v.CorrectFraction(matches), 0.95);
  // The ratio test is what makes them right: without it far fewer are.
  MatchOptions no_ratio;
  no_ratio.max_ratio = 1.0;
  const std::vector<Match> all = MatchDescriptors(v.view.descriptors, v.base.descriptors, no_ratio);
  EXPECT_EQ(all.size(), v.view.size());
  EXPECT_LT(v.CorrectFraction(all), v.CorrectFraction(matches) - 0.1);
  // Distances are the L2 distances of the descriptors.
  for (std::size_t i = 0; i < matches.size(); i += 50) {
    const double d =
        cv::norm(v.view.descriptors.row(matches[i].query), v.base.descriptors.row(matches[i].train));
    EXPECT_NEAR(static_cast<double>(matches[i].distance), d, 1e-3 * d + 1e-3);
  }
}

TEST(Matching, FlannAgreesWithBruteForce) {
  const ViewPair& v = Views();
  const std::vector<Match> exact = MatchDescriptors(v.view.descriptors, v.base.descriptors, MatchOptions());
  MatchOptions flann;
  flann.type = MatcherType::kFlann;
  const std::vector<Match> approx = MatchDescriptors(v.view.descriptors, v.base.descriptors, flann);
  EXPECT_GT(v.CorrectFraction(approx), 0.95);
  EXPECT_GT(approx.size(), exact.size() * 9 / 10);
  ExpectOneMatchPerQueryInOrder(approx, v.base.descriptors.rows);
  // A reusable index gives the same answer twice.
  const DescriptorIndex index(v.base.descriptors, flann);
  EXPECT_EQ(index.size(), v.base.descriptors.rows);
  const std::vector<Match> first = index.Query(v.view.descriptors), second = index.Query(v.view.descriptors);
  ASSERT_EQ(first.size(), second.size());
  for (std::size_t i = 0; i < first.size(); ++i)
    EXPECT_EQ(first[i].train, second[i].train);
}

TEST(Matching, MutualCheckKeepsOnlyMutualNearest) {
  const ViewPair& v = Views();
  for (const MatcherType type : {MatcherType::kBruteForce, MatcherType::kFlann}) {
    MatchOptions options;
    options.type = type;
    const std::vector<Match> plain = MatchDescriptors(v.view.descriptors, v.base.descriptors, options);
    options.mutual = true;
    const std::vector<Match> mutual = MatchDescriptors(v.view.descriptors, v.base.descriptors, options);
    EXPECT_LE(mutual.size(), plain.size());
    EXPECT_GT(mutual.size(), plain.size() * 8 / 10);
    EXPECT_GE(v.CorrectFraction(mutual), v.CorrectFraction(plain) - 1e-9);
    if (type == MatcherType::kBruteForce) {
      // Check against the definition: the train's nearest query is the query.
      MatchOptions reverse_options;
      reverse_options.max_ratio = 1.0;
      const std::vector<Match> reverse =
          MatchDescriptors(v.base.descriptors, v.view.descriptors, reverse_options);
      std::vector<int> nearest_query(static_cast<std::size_t>(v.base.descriptors.rows), -1);
      for (const Match& m : reverse)
        nearest_query[static_cast<std::size_t>(m.query)] = m.train;
      for (const Match& m : mutual)
        EXPECT_EQ(nearest_query[static_cast<std::size_t>(m.train)], m.query);
    }
  }
}

// Descriptors built so that distances are known: unit basis rows scaled.
cv::Mat Rows(const std::vector<std::vector<float>>& rows) {
  cv::Mat m(static_cast<int>(rows.size()), 4, CV_32F, cv::Scalar(0));
  for (std::size_t r = 0; r < rows.size(); ++r)
    for (std::size_t c = 0; c < rows[r].size(); ++c)
      m.at<float>(static_cast<int>(r), static_cast<int>(c)) = rows[r][c];
  return m;
}

TEST(Matching, RatioAndDistanceThresholdsOnKnownDistances) {
  // Query at the origin; train at distances 1.0 and 1.0 / 0.7 ≈ 1.43 (ratio 0.7) and far.
  const cv::Mat query = Rows({{0, 0, 0, 0}});
  const cv::Mat train = Rows({{5, 0, 0, 0}, {1, 0, 0, 0}, {0, 1.0f / 0.7f, 0, 0}});
  MatchOptions options;
  options.max_ratio = 0.8;
  std::vector<Match> m = MatchDescriptors(query, train, options);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].train, 1);
  EXPECT_FLOAT_EQ(m[0].distance, 1.0f);
  options.max_ratio = 0.6;
  EXPECT_TRUE(MatchDescriptors(query, train, options).empty());
  options.max_ratio = 0.8;
  options.max_distance = 0.9;
  EXPECT_TRUE(MatchDescriptors(query, train, options).empty());
  // A single train descriptor passes the ratio test.
  options = MatchOptions();
  EXPECT_EQ(MatchDescriptors(query, Rows({{3, 0, 0, 0}}), options).size(), 1u);
}

TEST(Matching, EmptyAndBadInput) {
  const cv::Mat some = Rows({{1, 0, 0, 0}, {0, 1, 0, 0}});
  for (const MatcherType type : {MatcherType::kBruteForce, MatcherType::kFlann}) {
    MatchOptions options;
    options.type = type;
    EXPECT_TRUE(MatchDescriptors(cv::Mat(), some, options).empty());
    EXPECT_TRUE(MatchDescriptors(some, cv::Mat(), options).empty());
    EXPECT_TRUE(MatchDescriptors(cv::Mat(0, 128, CV_32F), cv::Mat(0, 128, CV_32F), options).empty());
    EXPECT_THROW(MatchDescriptors(some, cv::Mat(2, 5, CV_32F, cv::Scalar(0)), options), Error);
    EXPECT_THROW(MatchDescriptors(some, cv::Mat(2, 4, CV_8U, cv::Scalar(0)), options), Error);
  }
  MatchOptions bad;
  bad.max_ratio = 1.5;
  EXPECT_THROW(bad.Check(), Error);
  bad = MatchOptions();
  bad.flann_trees = 0;
  EXPECT_THROW(MatchDescriptors(some, some, bad), Error);
  GatedMatchOptions gated;
  gated.gate_radius_px = 0.0;
  EXPECT_THROW(gated.Check(), Error);
  gated = GatedMatchOptions();
  EXPECT_THROW(
      MatchGated(some, {Eigen::Vector2d(0, 0)}, some, {Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 1)}, gated),
      Error);
  EXPECT_THROW(
      MatchGated(some, {Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 1)}, some, {Eigen::Vector2d(0, 0)}, gated),
      Error);
  EXPECT_TRUE(MatchGated(cv::Mat(), {}, some, {Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 1)}, gated).empty());
}

// Predicted positions of the base keypoints in the view: the truth plus Gaussian noise of sigma px.
std::vector<Eigen::Vector2d> Predictions(const ViewPair& v, double sigma, Eigen::Vector2d bias,
                                         unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  std::vector<Eigen::Vector2d> predicted;
  for (std::size_t i = 0; i < v.base.size(); ++i) {
    predicted.push_back(v.Map(v.base.Pixel(i)) + bias + Eigen::Vector2d(noise(rng), noise(rng)));
  }
  return predicted;
}

TEST(GatedMatching, MatchesWithinTheGateOnly) {
  const ViewPair& v = Views();
  GatedMatchOptions options;
  options.gate_radius_px = 8.0;
  const std::vector<Eigen::Vector2d> predicted = Predictions(v, 2.0, Eigen::Vector2d::Zero(), 3);
  const std::vector<Match> gated = MatchGated(v.view, v.base.descriptors, predicted, options);
  const std::vector<Match> global = MatchDescriptors(v.view.descriptors, v.base.descriptors, MatchOptions());
  ExpectOneMatchPerQueryInOrder(gated, v.base.descriptors.rows);
  // Gating finds more correct matches (the ratio test competes only with nearby candidates).
  auto correct_count = [&](const std::vector<Match>& m) {
    return static_cast<double>(m.size()) * v.CorrectFraction(m);
  };
  EXPECT_GT(correct_count(gated), correct_count(global));
  EXPECT_GT(v.CorrectFraction(gated), 0.98);
  // Without the absolute distance bound, lone candidates in a gate pass the ratio test: measured 11 %
  // wrong matches.
  GatedMatchOptions unbounded = options;
  unbounded.max_distance = 0.0;
  const std::vector<Match> loose = MatchGated(v.view, v.base.descriptors, predicted, unbounded);
  EXPECT_GT(loose.size(), gated.size());
  EXPECT_LT(v.CorrectFraction(loose), v.CorrectFraction(gated) - 0.05);
  for (const Match& m : gated) {
    EXPECT_LE((predicted[static_cast<std::size_t>(m.train)] - v.view.Pixel(static_cast<std::size_t>(m.query)))
                  .norm(),
              options.gate_radius_px + 1e-9);
  }
  // A prediction 40 px off puts every true partner outside an 8 px gate: no correct match survives.
  const std::vector<Eigen::Vector2d> wrong = Predictions(v, 0.0, Eigen::Vector2d(40.0, 0.0), 3);
  const std::vector<Match> off = MatchGated(v.view, v.base.descriptors, wrong, options);
  for (const Match& m : off)
    EXPECT_FALSE(v.Correct(m));
}

TEST(GatedMatching, HugeGateEqualsGlobalMatching) {
  const ViewPair& v = Views();
  for (const bool mutual : {false, true}) {
    GatedMatchOptions gated;
    gated.gate_radius_px = 1e5;
    gated.max_distance = 0.0;
    gated.mutual = mutual;
    MatchOptions global;
    global.mutual = mutual;
    const std::vector<Match> a =
        MatchGated(v.view, v.base.descriptors, Predictions(v, 0.0, {0.0, 0.0}, 1), gated);
    const std::vector<Match> b = MatchDescriptors(v.view.descriptors, v.base.descriptors, global);
    // Equal up to float rounding ties between the two distance computations.
    ASSERT_NEAR(static_cast<double>(a.size()), static_cast<double>(b.size()), 2.0);
    std::size_t same = 0, j = 0;
    for (const Match& m : a) {
      while (j < b.size() && b[j].query < m.query)
        ++j;
      if (j < b.size() && b[j].query == m.query && b[j].train == m.train)
        ++same;
    }
    EXPECT_GE(same + 2, a.size()) << "mutual=" << mutual;
  }
}

TEST(GatedMatching, FarCandidateWithIdenticalDescriptorIsExcluded) {
  // Frame feature 0 at (100, 100); candidate 0 has its exact descriptor but is predicted 30 px away,
  // candidate 1 is a worse descriptor predicted 5 px away.
  const cv::Mat query = Rows({{1, 0, 0, 0}});
  const cv::Mat train = Rows({{1, 0, 0, 0}, {0.6f, 0.5f, 0, 0}});
  const std::vector<Eigen::Vector2d> query_px = {{100, 100}};
  const std::vector<Eigen::Vector2d> train_px = {{130, 100}, {104, 103}};
  GatedMatchOptions options;
  options.gate_radius_px = 10.0;
  options.max_distance = 0.0;
  std::vector<Match> m = MatchGated(query, query_px, train, train_px, options);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].train, 1);
  options.max_distance = 0.5; // the near candidate is at distance 0.64
  EXPECT_TRUE(MatchGated(query, query_px, train, train_px, options).empty());
  options.max_distance = 0.0;
  options.gate_radius_px = 31.0; // both in the gate: the exact one wins, ratio 0 passes
  m = MatchGated(query, query_px, train, train_px, options);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].train, 0);
  EXPECT_EQ(m[0].distance, 0.0f);
  // Candidates with no finite prediction are ignored, as are frame features without a finite pixel.
  const double nan = std::nan("");
  EXPECT_TRUE(MatchGated(query, query_px, train, {{nan, nan}, {nan, 0}}, options).empty());
  EXPECT_TRUE(MatchGated(query, {{nan, 100}}, train, train_px, options).empty());
}

TEST(GatedMatching, NegativeCoordinatesAndCellBorders) {
  // Pairs straddling cell borders at negative coordinates (the grid floors, it does not truncate).
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> value(0.0f, 1.0f);
  std::uniform_real_distribution<double> pos(-50.0, 50.0), jitter(-2.9, 2.9);
  const int n = 200;
  cv::Mat descriptors(n, 16, CV_32F);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < 16; ++c)
      descriptors.at<float>(r, c) = value(rng);
  std::vector<Eigen::Vector2d> train_px, query_px;
  for (int i = 0; i < n; ++i) {
    train_px.emplace_back(pos(rng), pos(rng));
    query_px.push_back(train_px.back() + Eigen::Vector2d(jitter(rng), jitter(rng)));
  }
  GatedMatchOptions options;
  options.gate_radius_px = 5.0;
  options.max_ratio = 1.0;
  options.max_distance = 0.0;
  const std::vector<Match> m = MatchGated(descriptors, query_px, descriptors, train_px, options);
  ASSERT_EQ(m.size(), static_cast<std::size_t>(n));
  for (const Match& match : m)
    EXPECT_EQ(match.query, match.train);
}

} // namespace
} // namespace ptzmr
