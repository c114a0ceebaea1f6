// The OpenCV-to-OpenGL conversion of ViewCamera: clip space of a mount point maps to exactly the pixel
// the camera model predicts (CONVENTIONS §1), for every view kind; tiling covers the panorama.
#include "ptzmr/render/panorama_tiles.h"
#include "ptzmr/render/view_camera.h"
#include "ptzmr/util/error.h"

#include <gtest/gtest.h>
#include <random>

namespace ptzmr::render {
namespace {

// Pixel (OpenCV convention, row 0 at the top) of a clip-space point after the GL viewport transform
// and glReadPixels' row flip.
Eigen::Vector2d PixelFromClip(const Eigen::Vector4f& clip, int width, int height) {
  const double x_ndc = clip.x() / clip.w(), y_ndc = clip.y() / clip.w();
  const double x_window = (x_ndc + 1.0) * 0.5 * width; // pixel edges at integers
  const double y_window_from_bottom = (y_ndc + 1.0) * 0.5 * height;
  return Eigen::Vector2d(x_window - 0.5, height - y_window_from_bottom - 0.5);
}

TEST(ViewCamera, ClipSpaceMatchesTheCameraModel) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const CameraIntrinsics intrinsics = [] {
    CameraIntrinsics c = CameraIntrinsics::Centered(640, 360);
    c.cx += 7.0;
    c.cy -= 4.0;
    return c;
  }();
  const ViewCamera views[] = {
      CameraView(PtzPose::FromDegrees(37.0, -21.0, 500.0), intrinsics, 1.3, {640, 360}, 50.0),
      AboveView(50.0, {320, 240}, 90.0), OrbitView(50.0, {320, 240}, -60.0, 30.0, 2.2, 60.0)};
  for (const ViewCamera& view : views) {
    const Eigen::Matrix4f clip_from_mount = view.ClipFromMount();
    int checked = 0;
    for (int i = 0; i < 2000; ++i) {
      const Eigen::Vector3d point(30.0 * u(rng), 30.0 * u(rng), 30.0 * u(rng));
      const Projection p = view.Project(point);
      if (!p.in_image)
        continue;
      const Eigen::Vector4f clip =
          clip_from_mount *
          Eigen::Vector4f(point.cast<float>().x(), point.cast<float>().y(), point.cast<float>().z(), 1.0f);
      ASSERT_GT(clip.w(), 0.0f);
      EXPECT_LT((PixelFromClip(clip, view.width, view.height) - p.pixel).norm(), 2e-3);
      ++checked;
    }
    EXPECT_GT(checked, 50);
  }
}

TEST(ViewCamera, CameraViewLooksAlongThePose) {
  // Pan 90° (right), tilt 0: the optical axis is mount +X; tilt +30° looks up (mount −Y).
  const CameraIntrinsics intrinsics = CameraIntrinsics::Centered(101, 51);
  const ViewCamera right =
      CameraView(PtzPose::FromDegrees(90.0, 0.0, 100.0), intrinsics, 1.0, {101, 51}, 50.0);
  EXPECT_NEAR((right.Project(Eigen::Vector3d(10.0, 0.0, 0.0)).pixel - Eigen::Vector2d(50.0, 25.0)).norm(),
              0.0, 1e-9);
  const ViewCamera up = CameraView(PtzPose::FromDegrees(0.0, 30.0, 100.0), intrinsics, 1.0, {101, 51}, 50.0);
  const Eigen::Vector3d ahead_up(0.0, -std::sin(30.0 * M_PI / 180.0), std::cos(30.0 * M_PI / 180.0));
  EXPECT_NEAR((up.Project(ahead_up).pixel - Eigen::Vector2d(50.0, 25.0)).norm(), 0.0, 1e-9);
  // Something above the optical axis appears higher in the image (smaller row).
  EXPECT_LT(up.Project(Eigen::Vector3d(0.0, -0.8, 1.0)).pixel.y(), 25.0);
  // Above view: straight down with pan 0 (mount +Z) at the top and mount +X on the right.
  const ViewCamera above = AboveView(50.0, {200, 200}, 90.0);
  EXPECT_LT(above.Project(Eigen::Vector3d(0.0, 0.0, 20.0)).pixel.y(), 99.5);
  EXPECT_GT(above.Project(Eigen::Vector3d(20.0, 0.0, 0.0)).pixel.x(), 99.5);
}

TEST(PanoramaTiles, TilesCoverThePanoramaWithWrappedMargins) {
  const PanoramaTiling single = ComputePanoramaTiling({4096, 2048}, 16384, 16);
  EXPECT_EQ(single.count(), 1);
  const PanoramaTiling tiling = ComputePanoramaTiling({1000, 500}, 300, 10);
  EXPECT_LE(tiling.texture_width(), 300);
  EXPECT_GE(tiling.cols * tiling.tile_width, 1000);
  EXPECT_GE(tiling.rows * tiling.tile_height, 500);
  cv::Mat panorama(500, 1000, CV_8UC1);
  for (int x = 0; x < 1000; ++x)
    panorama.col(x).setTo(x % 251);
  const std::vector<cv::Mat> tiles = CutPanoramaTiles(panorama, tiling);
  ASSERT_EQ(static_cast<int>(tiles.size()), tiling.count());
  // Texel (margin + j) of tile c is panorama column c · tile_width + j, wrapping in pan.
  for (int c = 0; c < tiling.cols; ++c) {
    for (int j = -tiling.margin; j < tiling.tile_width + tiling.margin; ++j) {
      const int column = ((c * tiling.tile_width + j) % 1000 + 1000) % 1000;
      if (c * tiling.tile_width + j >= 1000 && c == tiling.cols - 1 && j < tiling.tile_width)
        continue; // padding
      EXPECT_EQ(tiles[static_cast<std::size_t>(c)].at<uchar>(tiling.margin + 5, tiling.margin + j),
                column % 251)
          << "tile " << c << " offset " << j;
    }
  }
  EXPECT_THROW(ComputePanoramaTiling({100, 50}, 20, 10), Error);
}

} // namespace
} // namespace ptzmr::render
