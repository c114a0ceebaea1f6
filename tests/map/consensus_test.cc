// Backgrounds by consensus across views (consensus.h): an occluder in two of a view's three frames,
// which the per-view median keeps, is removed with the help of neighbouring views; where two
// occluders agree by chance, or no two frames agree, the clean frame is taken; the exact warp between
// views agrees with the camera model.
#include "ptzmr/map/background.h"
#include "ptzmr/map/consensus.h"
#include "ptzmr/synth/builtin_scene.h"
#include "ptzmr/synth/view_render.h"
#include "ptzmr/util/error.h"

#include <gtest/gtest.h>
#include <limits>
#include <opencv2/imgproc.hpp>

namespace ptzmr {
namespace {

const cv::Mat& Scene() {
  static const cv::Mat scene = MakeBuiltinPanorama(1024, 2);
  return scene;
}

TEST(Consensus, RemovesAnOccluderInTwoOfThreeFrames) {
  const CameraIntrinsics intrinsics = CameraIntrinsics::Centered(160, 120);
  const PtzPose pose = PtzPose::FromDegrees(0.0, -10.0, 150.0);
  const PtzPose left = PtzPose::FromDegrees(-15.0, -10.0, 150.0),
                right = PtzPose::FromDegrees(15.0, -10.0, 150.0);
  const cv::Mat clean = RenderView(Scene(), pose, intrinsics);
  std::vector<cv::Mat> frames(3);
  for (int i = 0; i < 3; ++i)
    frames[static_cast<std::size_t>(i)] = clean.clone();
  const cv::Rect box(70, 50, 20, 30);
  frames[0](box).setTo(cv::Scalar(200, 40, 220));
  frames[1](box).setTo(cv::Scalar(190, 60, 210));
  const cv::Mat median = MedianBackground(frames);
  EXPECT_GT(cv::norm(median(box), clean(box), cv::NORM_INF), 100.0) << "the per-view median keeps it";

  std::vector<cv::Mat> others, valid;
  for (const PtzPose& p : {left, right}) {
    cv::Mat warped, mask;
    WarpBetweenViews(RenderView(Scene(), p, intrinsics), p, pose, intrinsics, &warped, &mask);
    EXPECT_GT(cv::countNonZero(mask(box)), static_cast<int>(box.area()) * 9 / 10);
    others.push_back(warped);
    valid.push_back(mask);
  }
  const cv::Mat consensus = ConsensusBackground(frames, others, valid, {});
  // The box comes from the clean own frame (exact); elsewhere the three agreeing frames (exact too).
  EXPECT_EQ(cv::norm(consensus, clean, cv::NORM_INF), 0.0);

  // The warp through the model: neighbours warped into the view match its render where valid.
  cv::Mat diff, grey;
  cv::absdiff(others[0], clean, diff);
  cv::cvtColor(diff, grey, cv::COLOR_BGR2GRAY);
  EXPECT_LT(cv::mean(grey, valid[0])[0], 6.0);
}

// Three frames of one view, no neighbour: frames 0 and 1 have different objects that overlap, so
// where they overlap no two samples agree; the clean frame continues the agreed background there.
TEST(Consensus, TakesTheCleanFrameWhereEveryOtherFrameHasADifferentObject) {
  const CameraIntrinsics intrinsics = CameraIntrinsics::Centered(160, 120);
  const cv::Mat clean = RenderView(Scene(), PtzPose::FromDegrees(0.0, -10.0, 150.0), intrinsics);
  std::vector<cv::Mat> frames = {clean.clone(), clean.clone(), clean.clone()};
  frames[0](cv::Rect(40, 40, 40, 30)).setTo(cv::Scalar(200, 40, 220));
  frames[1](cv::Rect(60, 55, 50, 25)).setTo(cv::Scalar(30, 200, 240));
  const cv::Mat median = MedianBackground(frames);
  EXPECT_GT(cv::norm(median, clean, cv::NORM_INF), 60.0) << "the per-view median mixes the two";
  cv::Mat doubtful;
  const cv::Mat consensus = ConsensusBackground(frames, {}, {}, {}, &doubtful);
  EXPECT_EQ(cv::norm(consensus, clean, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::countNonZero(doubtful(cv::Rect(60, 55, 20, 15))), 300) << "decided by one sample";
  EXPECT_EQ(cv::countNonZero(doubtful(cv::Rect(0, 0, 30, 30))), 0);
}

// Two cars in two of three frames, no neighbour: their black wheels overlap, so there the two
// occluders agree and outvote the clean frame (the per-view median keeps black), and around them
// the wheels lie on the other car's body, where no two frames agree. Each wheel is one region with the
// parts of it that are outvoted (foreground masks), so the clean frame wins everywhere, and where
// the wheels overlap it is doubtful (no other sample agrees with it).
TEST(Consensus, TakesTheCleanFrameWhereTwoOccludersAgreeByChance) {
  const CameraIntrinsics intrinsics = CameraIntrinsics::Centered(160, 120);
  const cv::Mat clean = RenderView(Scene(), PtzPose::FromDegrees(0.0, -10.0, 150.0), intrinsics);
  std::vector<cv::Mat> frames = {clean.clone(), clean.clone(), clean.clone()};
  const cv::Scalar wheel(25, 25, 25);
  frames[0](cv::Rect(30, 40, 50, 20)).setTo(cv::Scalar(200, 40, 220));
  cv::circle(frames[0], cv::Point(70, 65), 9, wheel, cv::FILLED);
  frames[1](cv::Rect(60, 45, 50, 20)).setTo(cv::Scalar(30, 200, 240));
  cv::circle(frames[1], cv::Point(75, 69), 9, wheel, cv::FILLED);
  // Where both wheels are, two of three frames agree on black.
  cv::Mat wheels0 = cv::Mat::zeros(clean.size(), CV_8U), wheels1 = wheels0.clone();
  cv::circle(wheels0, cv::Point(70, 65), 9, cv::Scalar(255), cv::FILLED);
  cv::circle(wheels1, cv::Point(75, 69), 9, cv::Scalar(255), cv::FILLED);
  const cv::Mat overlap = wheels0 & wheels1;
  ASSERT_GT(cv::countNonZero(overlap), 100);
  cv::Mat median_error;
  cv::absdiff(MedianBackground(frames), clean, median_error);
  cv::cvtColor(median_error, median_error, cv::COLOR_BGR2GRAY);
  EXPECT_EQ(cv::countNonZero((median_error > 40) & overlap), cv::countNonZero(overlap))
      << "the majority keeps the wheels";
  cv::Mat doubtful;
  const cv::Mat consensus = ConsensusBackground(frames, {}, {}, {}, &doubtful);
  EXPECT_EQ(cv::norm(consensus, clean, cv::NORM_INF), 0.0);
  // Where the wheels overlap the clean frame was taken against two agreeing samples: no other sample
  // agrees with it, so it is doubtful (a vote that trusted the two wheels would call it confident).
  EXPECT_EQ(cv::countNonZero(doubtful & overlap), cv::countNonZero(overlap));
  // Doubt stays on the cars: away from their bodies and wheels every frame agrees.
  cv::Mat cars = cv::Mat::zeros(clean.size(), CV_8U);
  cars(cv::Rect(30, 40, 80, 25)).setTo(255);
  cars |= wheels0 | wheels1;
  cv::dilate(cars, cars, cv::Mat(), cv::Point(-1, -1), 2);
  EXPECT_EQ(cv::countNonZero(doubtful & ~cars), 0);
}

TEST(Consensus, RefusesBadInput) {
  const cv::Mat a(10, 10, CV_8UC3, cv::Scalar::all(0)), b(12, 10, CV_8UC3, cv::Scalar::all(0));
  EXPECT_THROW(ConsensusBackground({}, {}, {}, {}), Error);
  EXPECT_THROW(ConsensusBackground({a, b}, {}, {}, {}), Error);
  EXPECT_THROW(ConsensusBackground({a}, {a}, {}, {}), Error);
  ConsensusOptions bad;
  bad.threshold = 0.0;
  EXPECT_THROW(bad.Check(), Error);
  ConsensusOptions bad_cost;
  bad_cost.foreground_cost = -1.0;
  EXPECT_THROW(bad_cost.Check(), Error);
  bad_cost = {};
  bad_cost.disagreement_cost = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(bad_cost.Check(), Error);
}

} // namespace
} // namespace ptzmr
