// The patch aligner (inverse compositional LK through a homography) on a synthetic texture with exact
// truth: the anchor image is a band-limited sum of sinusoids f(x), the current frame f(H^-1 x) sampled
// exactly (then rounded to 8 bits), so anchor pixel p lies at H(p) in the current frame. Every point is
// started 3 px off its truth.
#include "../../src/tracking/patch_aligner.h" // tracker internals
#include "ptzmr/util/error.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <gtest/gtest.h>
#include <numeric>
#include <opencv2/video/tracking.hpp>
#include <random>

namespace ptzmr::tracking_internal {
namespace {

constexpr int kWidth = 320, kHeight = 240;

// f(x, y): 24 sinusoids of wavelengths 8..40 px, random directions and phases (seeded), in 20..235.
struct Texture {
  struct Wave {
    double kx, ky, phase, amplitude;
  };
  std::vector<Wave> waves;
  explicit Texture(unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    for (int i = 0; i < 24; ++i) {
      const double wavelength = 8.0 + 32.0 * unit(rng), angle = 2.0 * M_PI * unit(rng);
      waves.push_back({2.0 * M_PI / wavelength * std::cos(angle), 2.0 * M_PI / wavelength * std::sin(angle),
                       2.0 * M_PI * unit(rng), 1.0});
    }
  }
  double operator()(double x, double y) const {
    double v = 0;
    for (const Wave& w : waves)
      v += w.amplitude * std::sin(w.kx * x + w.ky * y + w.phase);
    return 127.5 + 107.5 * v / std::sqrt(0.5 * static_cast<double>(waves.size())) / 2.5;
  }
};

cv::Point2d Apply(const cv::Matx33d& h, cv::Point2d p) {
  const cv::Vec3d q = h * cv::Vec3d(p.x, p.y, 1.0);
  return {q[0] / q[2], q[1] / q[2]};
}

// The image g(x) = gain * f(h_inv x) + offset, 8-bit; with flat_right the right half is a constant.
cv::Mat Render(const Texture& f, const cv::Matx33d& h_inv, double gain = 1.0, double offset = 0.0,
               bool flat_right = false) {
  cv::Mat image(kHeight, kWidth, CV_8UC1);
  for (int y = 0; y < kHeight; ++y)
    for (int x = 0; x < kWidth; ++x) {
      const cv::Point2d p = Apply(h_inv, cv::Point2d(x, y));
      const double v =
          flat_right && p.x > kWidth / 2 ? 128.0 : gain * std::clamp(f(p.x, p.y), 0.0, 255.0) + offset;
      image.at<std::uint8_t>(y, x) = cv::saturate_cast<std::uint8_t>(v);
    }
  return image;
}

// Rotation by angle_deg and scale about the image centre, then a shift.
cv::Matx33d Similarity(double scale, double angle_deg, double shift_x = 0.0, double shift_y = 0.0) {
  const double a = angle_deg * M_PI / 180.0, c = scale * std::cos(a), s = scale * std::sin(a);
  const double cx = 0.5 * (kWidth - 1), cy = 0.5 * (kHeight - 1);
  return cv::Matx33d(c, -s, cx - c * cx + s * cy + shift_x, s, c, cy - s * cx - c * cy + shift_y, 0, 0, 1);
}

struct Errors {
  int ok = 0, total = 0;
  double max_px = 0, mean_x = 0, mean_y = 0;
};

// Aligns a grid of anchor points of `anchor` into `frame`; truth = h_true(p), start 3 px off it (in
// alternating directions), the aligner given h_given as the anchor -> predicted-frame homography.
Errors Align(const cv::Mat& anchor, const cv::Mat& frame, const cv::Matx33d& h_true,
             const cv::Matx33d& h_given, const PatchAlignOptions& options, double x_from = 40,
             double x_to = kWidth - 40) {
  std::vector<cv::Mat> anchor_pyramid, frame_pyramid;
  const cv::Size window(options.window_px, options.window_px);
  cv::buildOpticalFlowPyramid(anchor, anchor_pyramid, window, options.levels - 1, true); // derivatives
  cv::buildOpticalFlowPyramid(frame, frame_pyramid, window, options.levels - 1, false);  // interleaved
  std::vector<cv::Point2f> anchor_px, start_px;
  std::vector<cv::Point2d> truth;
  int k = 0;
  for (double y = 45; y <= kHeight - 45; y += 25)
    for (double x = x_from; x <= x_to; x += 25.3, ++k) {
      const cv::Point2d p(x + 0.37, y + 0.61), t = Apply(h_true, p);
      const double dx = (k % 2 ? 3.0 : -3.0) / std::sqrt(2.0), dy = (k % 3 ? 3.0 : -3.0) / std::sqrt(2.0);
      anchor_px.emplace_back(static_cast<float>(p.x), static_cast<float>(p.y));
      start_px.emplace_back(static_cast<float>(t.x + dx), static_cast<float>(t.y + dy));
      truth.push_back(t);
    }
  std::vector<PatchAlignResult> results;
  AlignPatches(anchor_pyramid, anchor_px, h_given, start_px, frame_pyramid, options, &results);
  Errors e;
  e.total = static_cast<int>(truth.size());
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (!results[i].ok)
      continue;
    const double dx = static_cast<double>(results[i].position.x) - truth[i].x;
    const double dy = static_cast<double>(results[i].position.y) - truth[i].y;
    e.max_px = std::max(e.max_px, std::hypot(dx, dy));
    e.mean_x += dx, e.mean_y += dy;
    ++e.ok;
  }
  if (e.ok > 0)
    e.mean_x /= e.ok, e.mean_y /= e.ok;
  return e;
}

PatchAlignOptions Defaults() {
  PatchAlignOptions o;
  o.Check();
  return o;
}

// Every point found, worst error and coherent (mean) error within the stated tolerances.
void ExpectRecovered(const Errors& e, double max_px, double mean_px, int min_points = 50) {
  std::printf("  %d/%d points, worst %.4f px, mean (%.4f, %.4f) px\n", e.ok, e.total, e.max_px, e.mean_x,
              e.mean_y);
  EXPECT_EQ(e.ok, e.total);
  EXPECT_GE(e.total, min_points);
  EXPECT_LT(e.max_px, max_px);
  EXPECT_LT(std::abs(e.mean_x), mean_px);
  EXPECT_LT(std::abs(e.mean_y), mean_px);
}

TEST(PatchAligner, PureShiftFoundByTheAlignerAlone) {
  const Texture f(1);
  const cv::Matx33d shift = Similarity(1.0, 0.0, 2.3, -1.7);
  const cv::Mat anchor = Render(f, cv::Matx33d::eye()), frame = Render(f, shift.inv());
  // The prediction knows nothing of the shift (identity): the aligner finds 2.3, -1.7 and 3 px more.
  ExpectRecovered(Align(anchor, frame, shift, cv::Matx33d::eye(), Defaults()), 0.02, 0.005);
}

TEST(PatchAligner, FivePercentZoomThroughTheHomography) {
  const Texture f(2);
  const cv::Matx33d zoom = Similarity(1.05, 0.0);
  const cv::Mat anchor = Render(f, cv::Matx33d::eye()), frame = Render(f, zoom.inv());
  ExpectRecovered(Align(anchor, frame, zoom, zoom, Defaults()), 0.02, 0.005);
  // Without the homography (translation only) the 5 % zoom leaves errors many times larger.
  const Errors plain = Align(anchor, frame, zoom, cv::Matx33d::eye(), Defaults());
  EXPECT_GT(plain.max_px, 0.1);
}

TEST(PatchAligner, OneDegreeRotationWithAPredictionOffByAPixel) {
  const Texture f(3);
  const cv::Matx33d rotation = Similarity(1.0, 1.0, 0.4, 0.2);
  const cv::Matx33d predicted = Similarity(1.0, 0.0, 1.2, -0.8) * rotation; // the prediction's error
  const cv::Mat anchor = Render(f, cv::Matx33d::eye()), frame = Render(f, rotation.inv());
  ExpectRecovered(Align(anchor, frame, rotation, predicted, Defaults()), 0.02, 0.005);
}

// Windows that hang over the edge of either frame: the pixels outside get no weight (a clamped border
// is no evidence; with it, such points were off by up to 1.5 px in the bench).
TEST(PatchAligner, PointsAtTheFramesEdges) {
  const Texture f(7);
  const cv::Mat anchor = Render(f, cv::Matx33d::eye());
  const cv::Matx33d left = Similarity(1.0, 0.0, -31.0, 0.4), right = Similarity(1.0, 0.0, 31.0, -0.3);
  // Anchors 33.4 px from the anchor's left edge land 2.4 px from the frame's: the frame window is cut.
  ExpectRecovered(Align(anchor, Render(f, left.inv()), left, left, Defaults(), 33, 34), 0.03, 0.01, 5);
  // Anchors 2.4 px from the anchor's left edge: the template is cut.
  ExpectRecovered(Align(anchor, Render(f, right.inv()), right, right, Defaults(), 2, 3), 0.03, 0.01, 5);
}

TEST(PatchAligner, GainAndOffsetOfTheFrame) {
  const Texture f(4);
  const cv::Matx33d zoom = Similarity(1.02, 0.3);
  const cv::Mat anchor = Render(f, cv::Matx33d::eye()), frame = Render(f, zoom.inv(), 0.8, 30.0);
  PatchAlignOptions o = Defaults();
  o.gain_offset = true;
  ExpectRecovered(Align(anchor, frame, zoom, zoom, o), 0.03, 0.005);
}

// Anchor points on a grid 50 px inside the frame (each at `sub` within its pixel), their truth h(p) in
// the frame, and starts off the truth by `start_off`.
struct Grid {
  std::vector<cv::Point2f> anchor_px, start_px;
  std::vector<cv::Point2d> truth;
};
Grid MakeGrid(const cv::Matx33d& h, double step, cv::Point2d sub, cv::Point2d start_off) {
  Grid g;
  for (double y = 50; y < kHeight - 50; y += step)
    for (double x = 50; x < kWidth - 50; x += step) {
      const cv::Point2d p(x + sub.x, y + sub.y), t = Apply(h, p);
      g.anchor_px.emplace_back(static_cast<float>(p.x), static_cast<float>(p.y));
      g.start_px.emplace_back(static_cast<float>(t.x + start_off.x), static_cast<float>(t.y + start_off.y));
      g.truth.push_back(t);
    }
  return g;
}

// Templates sampled once serve a later frame whose homography differs by a translation (the template
// of p, A(H^-1(H(p) + u)), does not change), and give what AlignPatches gives; Drift sees the difference.
TEST(PatchAligner, KeptTemplatesServeALaterFrame) {
  const Texture f(8);
  const cv::Matx33d built = Similarity(1.05, 0.5), later = Similarity(1.0, 0.0, 4.3, -2.1) * built;
  const cv::Mat anchor = Render(f, cv::Matx33d::eye()), frame = Render(f, later.inv());
  const PatchAlignOptions o = Defaults();
  std::vector<cv::Mat> anchor_pyramid, frame_pyramid;
  cv::buildOpticalFlowPyramid(anchor, anchor_pyramid, cv::Size(o.window_px, o.window_px), o.levels - 1, true);
  cv::buildOpticalFlowPyramid(frame, frame_pyramid, cv::Size(o.window_px, o.window_px), o.levels - 1, false);
  const Grid grid = MakeGrid(later, 30, {0.21, 0.77}, {2.0, -2.2});
  const std::vector<cv::Point2f>&anchor_px = grid.anchor_px, &start_px = grid.start_px;
  const std::vector<cv::Point2d>& truth = grid.truth;
  PatchTemplates templates;
  templates.Build(anchor_pyramid, anchor_px, built, o);
  EXPECT_LT(templates.Drift(later), 1e-6);
  // Another zoom: the window corner (15, 15) px from the centre samples 15√2 (1/1.05 − 1/1.055) px away.
  EXPECT_NEAR(templates.Drift(Similarity(1.055, 0.5)), 15.0 * std::sqrt(2.0) * (1 / 1.05 - 1 / 1.055), 1e-6);
  std::vector<PatchAlignResult> kept, direct;
  templates.Align(start_px, frame_pyramid, &kept);
  AlignPatches(anchor_pyramid, anchor_px, later, start_px, frame_pyramid, o, &direct);
  ASSERT_EQ(kept.size(), truth.size());
  ASSERT_EQ(direct.size(), truth.size());
  for (std::size_t i = 0; i < truth.size(); ++i) {
    ASSERT_TRUE(kept[i].ok && direct[i].ok);
    EXPECT_NEAR(kept[i].position.x, truth[i].x, 0.02);
    EXPECT_NEAR(kept[i].position.y, truth[i].y, 0.02);
    EXPECT_NEAR(kept[i].position.x, direct[i].position.x, 1e-3);
    EXPECT_NEAR(kept[i].position.y, direct[i].position.y, 1e-3);
  }
  EXPECT_GT(templates.Bytes(), truth.size() * 4 * 31 * 31 * sizeof(float));
  // A subset, in any order (the tracker drops anchors and keeps the others' templates): the same points.
  const std::vector<int> which = {5, 0, static_cast<int>(truth.size()) - 1};
  std::vector<cv::Point2f> some_start;
  for (int k : which)
    some_start.push_back(start_px[static_cast<std::size_t>(k)]);
  std::vector<PatchAlignResult> some;
  templates.Align(which, some_start, frame_pyramid, &some);
  ASSERT_EQ(some.size(), which.size());
  for (std::size_t j = 0; j < which.size(); ++j) {
    const PatchAlignResult& all = kept[static_cast<std::size_t>(which[j])];
    ASSERT_TRUE(some[j].ok);
    EXPECT_EQ(some[j].position.x, all.position.x);
    EXPECT_EQ(some[j].position.y, all.position.y);
  }
  templates.Align({-1}, {start_px[0]}, frame_pyramid, &some); // an index out of range: no point
  ASSERT_EQ(some.size(), 1u);
  EXPECT_FALSE(some[0].ok);
}

// Refresh samples again only the anchors whose own template has drifted. A perspective change (as a
// pan brings) moves the window corners' sources of anchors on one side of the frame more than on the
// other; with the median of the anchors' own drifts as the bound, exactly those above it are sampled
// again, after which no template drifts beyond it, and they align as templates sampled afresh. Level
// 0 alone, from starts within half a pixel, reaches the same points with fewer iterations.
TEST(PatchAligner, RefreshResamplesOnlyTheDriftedAnchors) {
  const Texture f(9);
  const cv::Matx33d built = Similarity(1.0, 0.0);
  const cv::Matx33d later = cv::Matx33d(1, 0, 0, 0, 1, 0, 4e-4, 0, 1) * Similarity(1.0, 0.0, 0.9, -0.6);
  const cv::Mat anchor = Render(f, cv::Matx33d::eye()), frame = Render(f, later.inv());
  const PatchAlignOptions o = Defaults();
  std::vector<cv::Mat> anchor_pyramid, frame_pyramid;
  cv::buildOpticalFlowPyramid(anchor, anchor_pyramid, cv::Size(o.window_px, o.window_px), o.levels - 1,
                              false);
  cv::buildOpticalFlowPyramid(frame, frame_pyramid, cv::Size(o.window_px, o.window_px), o.levels - 1, false);
  const Grid grid = MakeGrid(later, 35, {0.3, 0.6}, {0.4, -0.3});
  const std::vector<cv::Point2f>&anchor_px = grid.anchor_px, &start_px = grid.start_px;
  const std::vector<cv::Point2d>& truth = grid.truth;
  // Each anchor's own drift: a template set of that anchor alone.
  std::vector<double> own;
  for (const cv::Point2f& p : anchor_px) {
    PatchTemplates one;
    one.Build(anchor_pyramid, {p}, built, o);
    own.push_back(one.Drift(later));
  }
  std::vector<double> sorted = own;
  std::sort(sorted.begin(), sorted.end());
  const double bound = 0.5 * (sorted[sorted.size() / 2 - 1] + sorted[sorted.size() / 2]);
  const int above =
      static_cast<int>(std::count_if(own.begin(), own.end(), [&](double d) { return d > bound; }));
  ASSERT_GT(sorted.back(), 1.2 * sorted.front()); // the drifts differ across the frame
  std::vector<int> all(anchor_px.size());
  std::iota(all.begin(), all.end(), 0);
  PatchTemplates templates;
  templates.Build(anchor_pyramid, anchor_px, built, o);
  EXPECT_NEAR(templates.Drift(later), sorted.back(), 1e-9);
  EXPECT_EQ(templates.Refresh(all, later, sorted.back() + 1e-6), 0);
  EXPECT_EQ(templates.Refresh(all, later, bound), above);
  EXPECT_LE(templates.Drift(later), bound);
  EXPECT_EQ(templates.Refresh(all, later, 0.0), static_cast<int>(all.size()) - above);
  EXPECT_LT(templates.Drift(later), 1e-9); // every template now sampled for `later`
  std::vector<PatchAlignResult> kept, direct, fine_only;
  templates.Align(start_px, frame_pyramid, &kept);
  AlignPatches(anchor_pyramid, anchor_px, later, start_px, frame_pyramid, o, &direct);
  templates.Align(all, start_px, frame_pyramid, &fine_only, 1);
  ASSERT_EQ(kept.size(), truth.size());
  for (std::size_t i = 0; i < truth.size(); ++i) {
    ASSERT_TRUE(kept[i].ok && direct[i].ok && fine_only[i].ok);
    EXPECT_NEAR(kept[i].position.x, direct[i].position.x, 1e-4);
    EXPECT_NEAR(kept[i].position.y, direct[i].position.y, 1e-4);
    EXPECT_NEAR(fine_only[i].position.x, truth[i].x, 0.02);
    EXPECT_NEAR(fine_only[i].position.y, truth[i].y, 0.02);
    EXPECT_LT(fine_only[i].iterations, kept[i].iterations);
  }
}

TEST(PatchAligner, FeaturelessPatchesRejected) {
  const Texture f(5);
  const cv::Mat anchor = Render(f, cv::Matx33d::eye(), 1.0, 0.0, true);
  const cv::Mat frame = anchor.clone();
  // Points well inside the flat right half: none ok; in the textured left half: all ok.
  const Errors flat =
      Align(anchor, frame, cv::Matx33d::eye(), cv::Matx33d::eye(), Defaults(), kWidth / 2 + 20, kWidth - 30);
  EXPECT_GT(flat.total, 10);
  EXPECT_EQ(flat.ok, 0);
  const Errors textured =
      Align(anchor, frame, cv::Matx33d::eye(), cv::Matx33d::eye(), Defaults(), 30, kWidth / 2 - 20);
  EXPECT_EQ(textured.ok, textured.total);
  EXPECT_LT(textured.max_px, 0.02);
}

// FollowableMask says beforehand which points the aligner will reject as featureless or cut off: on the
// flat right half none, on the textured left half all but those whose window is mostly off the frame.
TEST(PatchAligner, FollowableMaskPredictsTheAlignersRejections) {
  const Texture f(5);
  const cv::Mat image = Render(f, cv::Matx33d::eye(), 1.0, 0.0, true);
  std::vector<Eigen::Vector2d> px;
  for (double y = 40; y < kHeight - 40; y += 20)
    for (double x = 30; x < kWidth - 30; x += 20)
      px.emplace_back(x + 0.4, y + 0.3);
  px.emplace_back(0.0, 100.0);          // 15 of the 31 columns inside (with their gradient): cut off
  px.emplace_back(40.0, kHeight - 1.0); // the same with rows, at the bottom
  px.emplace_back(NAN, 50.0);           // not a point
  std::vector<char> mask;
  FollowableMask(image, px, Defaults(), &mask);
  ASSERT_EQ(mask.size(), px.size());
  std::vector<cv::Mat> pyramid;
  cv::buildOpticalFlowPyramid(image, pyramid, cv::Size(31, 31), Defaults().levels - 1, false);
  std::vector<cv::Point2f> at;
  for (const Eigen::Vector2d& p : px)
    at.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
  std::vector<PatchAlignResult> aligned;
  AlignPatches(pyramid, at, cv::Matx33d::eye(), at, pyramid, Defaults(), &aligned);
  int flat = 0, textured = 0;
  for (std::size_t i = 0; i + 3 < px.size(); ++i) {
    const bool left = px[i].x()<kWidth / 2 - 20, right = px[i].x()> kWidth / 2 + 20;
    if (right) {
      EXPECT_FALSE(mask[i]) << px[i].transpose();
      ++flat;
    }
    if (left) {
      EXPECT_TRUE(mask[i]) << px[i].transpose();
      ++textured;
    }
    EXPECT_EQ(mask[i] != 0, aligned[i].ok) << px[i].transpose(); // the aligner's own verdict
  }
  EXPECT_GT(flat, 10);
  EXPECT_GT(textured, 10);
  EXPECT_FALSE(mask[px.size() - 3]);
  EXPECT_FALSE(mask[px.size() - 2]);
  EXPECT_FALSE(mask[px.size() - 1]);
  FollowableMask(cv::Mat(), px, Defaults(), &mask); // no image: nothing followable
  EXPECT_EQ(std::count(mask.begin(), mask.end(), 1), 0);
}

TEST(PatchAligner, MismatchedInputsGiveNoPoint) {
  const Texture f(6);
  const cv::Mat image = Render(f, cv::Matx33d::eye());
  std::vector<cv::Mat> pyramid;
  cv::buildOpticalFlowPyramid(image, pyramid, cv::Size(15, 15), 0, false); // one level only
  std::vector<PatchAlignResult> results;
  AlignPatches(pyramid, {{100, 100}}, cv::Matx33d::eye(), {{100, 100}}, pyramid, Defaults(), &results);
  ASSERT_EQ(results.size(), 1u);
  EXPECT_FALSE(results[0].ok); // Defaults() needs more levels than the pyramids have
  AlignPatches(pyramid, {{100, 100}, {50, 50}}, cv::Matx33d::eye(), {{100, 100}}, pyramid, Defaults(),
               &results);
  ASSERT_EQ(results.size(), 2u);
  EXPECT_FALSE(results[0].ok || results[1].ok);
  // Enough levels: a textured point is found; a NaN start, a point whose window leaves the frame, a
  // singular or a behind-the-camera homography are not (and nothing throws).
  cv::buildOpticalFlowPyramid(image, pyramid, cv::Size(31, 31), Defaults().levels - 1, false);
  AlignPatches(pyramid, {{150, 120}, {150, 120}, {150, 120}}, cv::Matx33d::eye(),
               {{151, 121}, {NAN, 120}, {-40, 120}}, pyramid, Defaults(), &results);
  ASSERT_EQ(results.size(), 3u);
  EXPECT_TRUE(results[0].ok);
  EXPECT_NEAR(results[0].position.x, 150.0, 0.02);
  EXPECT_FALSE(results[1].ok || results[2].ok);
  AlignPatches(pyramid, {{150, 120}}, cv::Matx33d::zeros(), {{151, 121}}, pyramid, Defaults(), &results);
  EXPECT_FALSE(results[0].ok);
  const cv::Matx33d behind(1, 0, 0, 0, 1, 0, 0, 0, -1); // w < 0: behind the anchor camera
  AlignPatches(pyramid, {{150, 120}}, behind, {{151, 121}}, pyramid, Defaults(), &results);
  EXPECT_FALSE(results[0].ok);
}

TEST(PatchAligner, CheckRefusesBadOptions) {
  EXPECT_NO_THROW(PatchAlignOptions{}.Check());
  const auto refused = [](auto change) {
    PatchAlignOptions o;
    change(o);
    EXPECT_THROW(o.Check(), Error);
  };
  refused([](PatchAlignOptions& o) { o.window_px = 14; });
  refused([](PatchAlignOptions& o) { o.window_px = 1; });
  refused([](PatchAlignOptions& o) { o.levels = 0; });
  refused([](PatchAlignOptions& o) { o.window_sigma = -1.0; });
  refused([](PatchAlignOptions& o) { o.window_sigma = NAN; });
  refused([](PatchAlignOptions& o) { o.iterations = 0; });
  refused([](PatchAlignOptions& o) { o.stop_step_px = 0.0; });
  refused([](PatchAlignOptions& o) { o.min_eigenvalue = -1.0; });
}

} // namespace
} // namespace ptzmr::tracking_internal
