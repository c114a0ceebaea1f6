// The anchor set's fixed rays (src/tracking/anchor_rays.h) on synthetic correspondences with exact
// truth: key-rays carrying a map error of 0.5 px rms (seeded), anchors followed exactly into a frame
// that has turned and zoomed. On their key-rays, subsets of the anchors (what survives a zoom or a
// turn) give poses that disagree by the subsets' mean errors; on rays fixed at one pose of the anchor
// frame, every subset gives the same pose.
#include "../../src/tracking/anchor_rays.h" // tracker internals
#include "ptzmr/estimators/refine.h"
#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/camera.h"

#include <cmath>
#include <cstdio>
#include <gtest/gtest.h>
#include <random>

namespace ptzmr::tracking_internal {
namespace {

constexpr int kWidth = 1280, kHeight = 720;

struct Pair {
  CameraIntrinsics camera = CameraIntrinsics::Centered(kWidth, kHeight);
  PtzPose anchor_frame = PtzPose::FromDegrees(-10.0, -13.0, 1604.0);
  PtzPose later_frame = PtzPose::FromDegrees(-9.2, -14.7, 1729.0); // a turn and an 8 % zoom
  Correspondences anchors;               // pixels in the anchor frame, key-rays with the map's error
  std::vector<Eigen::Vector2d> later_px; // the same scene points in the later frame (exact following)
};

Pair MakePair() {
  Pair s;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> x(20.0, kWidth - 20.0), y(20.0, kHeight - 20.0);
  std::normal_distribution<double> map_error_px(0.0, 0.5 / std::sqrt(2.0)); // 0.5 px rms in 2-D
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector2d px(x(rng), y(rng));
    const Eigen::Vector3d scene = PixelToRayInMount(px, s.anchor_frame, s.camera);
    const Projection later = ProjectRayInMount(scene, s.later_frame, s.camera);
    if (!later.in_image)
      continue;
    const Eigen::Vector2d off(map_error_px(rng), map_error_px(rng));
    s.anchors.Append(px, PixelToRayInMount(px + off, s.anchor_frame, s.camera), 1000 + 3 * i, 1.0f);
    s.later_px.push_back(later.pixel);
  }
  return s;
}

// The later frame's correspondences of the anchors at `which` (their rays substituted by `rays` when
// given), solved by LM from the true pose.
PtzPose Solve(const Pair& s, const std::vector<int>& which, const AnchorRays* rays) {
  Correspondences c;
  for (int i : which) {
    const std::size_t k = static_cast<std::size_t>(i);
    c.Append(s.later_px[k], s.anchors.rays[k], s.anchors.ids[k], 1.0f);
  }
  if (rays != nullptr)
    rays->Substitute(&c);
  RefineOptions o;
  o.loss = RobustLoss::kTrivial;
  const RefineReport r = RefinePtzPose(c.pixels, c.rays, s.camera, s.later_frame, o);
  EXPECT_TRUE(r.success);
  return r.pose;
}

// Subsets as a view loses them: the left half, the top third, every fourth, a corner.
std::vector<std::vector<int>> Subsets(const Pair& s) {
  std::vector<std::vector<int>> out(5);
  for (std::size_t i = 0; i < s.anchors.size(); ++i) {
    const Eigen::Vector2d& p = s.anchors.pixels[i];
    const int k = static_cast<int>(i);
    out[0].push_back(k);
    if (p.x() < kWidth / 2.0)
      out[1].push_back(k);
    if (p.y() < kHeight / 3.0)
      out[2].push_back(k);
    if (i % 4 == 0)
      out[3].push_back(k);
    if (p.x() > kWidth * 0.6 && p.y() > kHeight * 0.6)
      out[4].push_back(k);
  }
  for (const auto& subset : out)
    EXPECT_GE(subset.size(), 15u);
  return out;
}

double MaxDifferenceRad(const PtzPose& a, const PtzPose& b) {
  return std::max({std::abs(WrapRad(a.pan_rad - b.pan_rad)), std::abs(a.tilt_rad - b.tilt_rad),
                   std::abs(std::log(a.focal_px / b.focal_px))});
}

TEST(AnchorRays, EverySubsetGivesThePoseTheRaysWereFixedAt) {
  const Pair s = MakePair();
  ASSERT_GE(s.anchors.size(), 200u);
  const std::vector<std::vector<int>> subsets = Subsets(s);

  // On the key-rays: the subsets' poses differ by their mean map errors (here up to millidegrees).
  const PtzPose all_keyrays = Solve(s, subsets[0], nullptr);
  double keyray_spread = 0.0;
  for (const auto& subset : subsets)
    keyray_spread = std::max(keyray_spread, MaxDifferenceRad(Solve(s, subset, nullptr), all_keyrays));
  EXPECT_GT(keyray_spread, 1e-5); // 0.6 millidegrees: what a pose walks by as anchors go

  // Fixed at the anchor frame's pose off by a detection-sized error: every subset gives one pose, to
  // what the fixed rays cannot express as pan, tilt and focal: the fix's tilt error becomes partly a
  // roll about the later frame's axis (times the pan between the frames, 0.8 deg here) and its focal
  // error a distortion, both a few 1e-7 rad here.
  const PtzPose fixed_at = PoseDelta{2e-5, -3e-5, 4e-5}.AddedTo(s.anchor_frame);
  AnchorRays rays;
  rays.Fix(s.anchors, fixed_at, s.camera);
  EXPECT_EQ(rays.size(), s.anchors.size());
  const PtzPose all_fixed = Solve(s, subsets[0], &rays);
  double fixed_spread = 0.0;
  for (const auto& subset : subsets)
    fixed_spread = std::max(fixed_spread, MaxDifferenceRad(Solve(s, subset, &rays), all_fixed));
  std::printf("subsets' poses differ by up to %.2e rad on key-rays, %.2e on fixed rays\n", keyray_spread,
              fixed_spread);
  EXPECT_LT(fixed_spread, 1e-6);
  EXPECT_LT(fixed_spread, keyray_spread / 20.0);
  // ... the later frame carrying the fix's error.
  const PoseDelta carried = PoseDelta::Between(all_fixed, s.later_frame);
  std::printf("carried: pan %.3e tilt %.3e ln f %.3e\n", carried.pan_rad, carried.tilt_rad,
              carried.log_focal);
  EXPECT_NEAR(carried.pan_rad, 2e-5, 2e-6);
  EXPECT_NEAR(carried.tilt_rad, -3e-5, 2e-6);
  EXPECT_NEAR(carried.log_focal, 4e-5, 2e-6);
}

TEST(AnchorRays, SubstitutesOnlyItsOwnSingleKeyRays) {
  const CameraIntrinsics camera = CameraIntrinsics::Centered(kWidth, kHeight);
  const PtzPose pose = PtzPose::FromDegrees(30.0, 5.0, 1000.0);
  Correspondences anchors;
  anchors.Append({100.0, 200.0}, Eigen::Vector3d::UnitZ(), 5, 1.0f);
  anchors.Append({300.0, 100.0}, Eigen::Vector3d::UnitZ(), 9, 1.0f);
  anchors.Append({310.0, 110.0}, Eigen::Vector3d::UnitZ(), 9, 1.0f); // a key-ray matched twice
  AnchorRays rays;
  rays.Fix(anchors, pose, camera);
  EXPECT_EQ(rays.size(), 1u);

  Correspondences followed;
  const Eigen::Vector3d keyray = Eigen::Vector3d(0.1, 0.2, 1.0).normalized();
  for (int id : {9, 5, 7})
    followed.Append({640.0, 360.0}, keyray, id, 1.0f);
  rays.Substitute(&followed);
  EXPECT_EQ(followed.rays[0], keyray); // repeated: its key-ray
  EXPECT_LT((followed.rays[1] - PixelToRayInMount({100.0, 200.0}, pose, camera)).norm(), 1e-15);
  EXPECT_EQ(followed.rays[2], keyray); // not an anchor of the set
  rays.Reset();
  followed.rays[1] = keyray;
  rays.Substitute(&followed);
  EXPECT_EQ(followed.rays[1], keyray);
}

TEST(AnchorRays, PoseDeltaRoundTripsAcrossThePanWrap) {
  const PtzPose a = PtzPose::FromDegrees(179.999, -20.0, 1500.0);
  const PtzPose b = PtzPose::FromDegrees(-179.998, -20.001, 1480.0);
  const PoseDelta d = PoseDelta::Between(a, b);
  EXPECT_NEAR(d.pan_rad, DegToRad(-0.003), 1e-12);
  EXPECT_NEAR(d.tilt_rad, DegToRad(0.001), 1e-12);
  const PtzPose back = d.AddedTo(b);
  EXPECT_LT(MaxDifferenceRad(back, a), 1e-12);
  EXPECT_NEAR(d.Pixels(1500.0, kWidth), 640.0 * std::log(1500.0 / 1480.0), 1e-9); // the zoom's edge shift
  EXPECT_NEAR(d.Scaled(0.5).tilt_rad, DegToRad(0.0005), 1e-12);
}

} // namespace
} // namespace ptzmr::tracking_internal
