// Intrinsic and stereo calibration: exact truth on rendered boards, OpenCV's real sample pairs, the
// FileStorage round trip and the bad inputs of issue 6.
#include "opencv_samples.h"
#include "ptzmr/calib/intrinsics.h"
#include "ptzmr/calib/ptz_eval.h"
#include "ptzmr/calib/synthetic_rig.h"
#include "ptzmr/util/error.h"
#include "testing/testing.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

namespace ptzmr::calib {
namespace {

using ::testing::HasSubstr;

TEST(Intrinsics, RecoversTheTrueCameraFromRenderedBoards) {
  // 20 rendered pairs (640 x 480, noise 2 grey levels): focal within 0.3 %, principal point within
  // 1.5 px, the lens displacement within 0.5 px everywhere in the image, the baseline within 1 %.
  const SyntheticPtzRig rig = SyntheticPtzRig::Make({});
  const StereoCalibration c = CalibrateSyntheticStereo(rig, 20, PtzEvalOptions{}.render, 5);
  EXPECT_LT(c.left.rms_px, 0.2);
  EXPECT_LT(c.rms_px, 0.25);
  for (int s = 0; s < 2; ++s) {
    const PinholeCamera& est = s == 0 ? c.left.camera : c.right.camera;
    const PinholeCamera& truth = rig.side(s == 1).camera;
    EXPECT_NEAR(est.fx / truth.fx, 1.0, 3e-3);
    EXPECT_NEAR(est.fy / truth.fy, 1.0, 3e-3);
    EXPECT_NEAR(est.cx, truth.cx, 1.5);
    EXPECT_NEAR(est.cy, truth.cy, 1.5);
    double worst = 0.0;
    for (double x = 0; x < truth.width; x += 40)
      for (double y = 0; y < truth.height; y += 40) {
        Eigen::Vector2d n;
        ASSERT_TRUE(truth.NormalizedFromPixel({x, y}, &n));
        // Displacement by the lens, in pixels, estimated against true.
        const Eigen::Vector2d diff = Distort(est.distortion, n) - Distort(truth.distortion, n);
        worst = std::max(worst, truth.fx * diff.norm());
      }
    EXPECT_LT(worst, 0.5) << "side " << s;
  }
  EXPECT_NEAR(c.BaselineLength() / rig.right0_from_left0.translation().norm(), 1.0, 0.01);
}

TEST(Intrinsics, OpenCvSamplePairsCalibrateBelowHalfAPixel) {
  testing::TempDir tmp;
  std::vector<std::string> left, right;
  testing::OpenCvStereoSamples(tmp.path(), &left, &right);
  ASSERT_GE(left.size(), 10u);
  ASSERT_EQ(left.size(), right.size());
  IntrinsicsOptions o; // 9 x 6 inner corners
  const StereoCalibration c =
      CalibrateStereoFromFiles({left.begin(), left.end()}, {right.begin(), right.end()}, o);
  EXPECT_LT(c.left.rms_px, 0.5);
  EXPECT_LT(c.right.rms_px, 0.5);
  EXPECT_LT(c.rms_px, 0.5);
  EXPECT_EQ(c.left.NumViews(), left.size());
  // The sample rig: cameras side by side, about 3.3 squares apart, nearly parallel.
  EXPECT_GT(c.BaselineLength(), 2.0);
  EXPECT_LT(c.BaselineLength(), 5.0);
  EXPECT_LT(std::abs(c.right_from_left.translation().normalized().x()), 1.0);
  EXPECT_GT(std::abs(c.right_from_left.translation().normalized().x()), 0.99);

  // FileStorage round trip.
  SaveStereo(tmp / "stereo.yml", c);
  ASSERT_TRUE(IsStereoCalibrationFile(tmp / "stereo.yml"));
  const StereoCalibration back = LoadStereo(tmp / "stereo.yml");
  EXPECT_NEAR(back.left.camera.fx, c.left.camera.fx, 1e-9);
  EXPECT_NEAR(back.right.camera.distortion.k1, c.right.camera.distortion.k1, 1e-12);
  EXPECT_LT((back.right_from_left.matrix() - c.right_from_left.matrix()).norm(), 1e-12);
  EXPECT_EQ(back.left.image_files, c.left.image_files);
  ASSERT_EQ(back.left.NumViews(), c.left.NumViews());
  EXPECT_NEAR(back.left.image_points[3][7].x, c.left.image_points[3][7].x, 1e-4);
  EXPECT_LT((back.left.cam_from_board[2].matrix() - c.left.cam_from_board[2].matrix()).norm(), 1e-9);

  SaveIntrinsics(tmp / "left.yml", c.left);
  EXPECT_FALSE(IsStereoCalibrationFile(tmp / "left.yml"));
  const IntrinsicCalibration l = LoadIntrinsics(tmp / "left.yml");
  EXPECT_NEAR(l.rms_px, c.left.rms_px, 1e-12);
  EXPECT_EQ(l.per_view_rms_px.size(), c.left.NumViews());
  // The plain keys OpenCV users read.
  cv::FileStorage fs((tmp / "left.yml").string(), cv::FileStorage::READ);
  cv::Mat k, d;
  fs["camera_matrix"] >> k;
  fs["distortion_coefficients"] >> d;
  EXPECT_NEAR(k.at<double>(0, 0), c.left.camera.fx, 1e-9);
  EXPECT_EQ(d.total(), 5u);
}

class CalibCli : public ::testing::Test {
protected:
  void SetUp() override { testing::OpenCvStereoSamples(tmp_.path(), &left_, &right_); }
  testing::TempDir tmp_;
  std::vector<std::string> left_, right_;
};

std::vector<std::string> Concat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

TEST_F(CalibCli, ImageWithoutBoardIsNamed) {
  const std::string blank = (tmp_ / "blank.png").string();
  cv::imwrite(blank, cv::Mat(480, 640, CV_8U, cv::Scalar(128)));
  std::vector<std::string> images(left_.begin(), left_.begin() + 4);
  images.push_back(blank);
  const auto r = testing::RunPtzmr(
      Concat({"calib", "intrinsics", "--out", (tmp_ / "c.yml").string(), "--images"}, images));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("blank.png"));
  EXPECT_THAT(r.err, HasSubstr("no chessboard"));
  EXPECT_FALSE(std::filesystem::exists(tmp_ / "c.yml"));
}

TEST_F(CalibCli, WrongBoardSizeNamesTheFiles) {
  std::vector<std::string> images(left_.begin(), left_.begin() + 3);
  const auto r = testing::RunPtzmr(Concat({"calib", "intrinsics", "--board-cols", "7", "--board-rows", "5",
                                           "--out", (tmp_ / "c.yml").string(), "--images"},
                                          images));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("7 x 5"));
  EXPECT_THAT(r.err, HasSubstr("left01.jpg"));
  EXPECT_FALSE(std::filesystem::exists(tmp_ / "c.yml"));
}

TEST_F(CalibCli, TooFewViews) {
  std::vector<std::string> images(left_.begin(), left_.begin() + 2);
  const auto r = testing::RunPtzmr(
      Concat({"calib", "intrinsics", "--out", (tmp_ / "c.yml").string(), "--images"}, images));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("at least 3"));
  EXPECT_THAT(r.err, HasSubstr("left02.jpg"));
}

TEST_F(CalibCli, LeftAndRightListsOfDifferentLength) {
  std::vector<std::string> l(left_.begin(), left_.begin() + 5), rr(right_.begin(), right_.begin() + 4);
  auto args = Concat({"calib", "stereo", "--out", (tmp_ / "s.yml").string(), "--left"}, l);
  args.push_back("--right");
  args = Concat(args, rr);
  const auto r = testing::RunPtzmr(args);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("differ in length: 5 left, 4 right"));
  EXPECT_FALSE(std::filesystem::exists(tmp_ / "s.yml"));
}

TEST_F(CalibCli, MissingImageIsNamed) {
  std::vector<std::string> images(left_.begin(), left_.begin() + 3);
  images.push_back((tmp_ / "nothere.jpg").string());
  const auto r = testing::RunPtzmr(
      Concat({"calib", "intrinsics", "--out", (tmp_ / "c.yml").string(), "--images"}, images));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("nothere.jpg"));
}

TEST(Intrinsics, CornerCountMismatchIsAnError) {
  IntrinsicsOptions o;
  std::vector<std::vector<cv::Point2f>> views(3, std::vector<cv::Point2f>(10));
  EXPECT_THROW(CalibrateIntrinsics(views, {640, 480}, o, {"a.png", "b.png", "c.png"}), Error);
}

} // namespace
} // namespace ptzmr::calib
