// Benchmark of the render layer (headless, OSMesa/llvmpipe), each figure beside a CPU baseline
// measured in the same run on the same panorama view:
//   - frames per second of SceneRenderer::Render (draw + read back) at 1280 × 720 for the camera,
//     above and orbit views, with the panorama, a projected 1280 × 720 live frame and its outline;
//   - the same camera view warped on the CPU by OpenCV remap: with maps precomputed (remap only, the
//     most favourable case for the CPU) and with the maps computed per frame (as a moving camera
//     needs), single-threaded and with OpenCV's threads.
// Release build; prints a table. --panorama defaults to a real 4096 × 2048 panorama of shared/data.
#include "ptzmr/geometry/camera.h"
#include "ptzmr/geometry/equirect.h"
#include "ptzmr/render/context.h"
#include "ptzmr/render/scene_renderer.h"

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

namespace {

using Clock = std::chrono::steady_clock;

template <typename F> double FramesPerSecond(double min_seconds, int min_frames, F&& frame) {
  frame(); // warm up (shader compilation, texture residency)
  int n = 0;
  const auto start = Clock::now();
  double elapsed = 0.0;
  while (n < min_frames || elapsed < min_seconds) {
    frame();
    ++n;
    elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  }
  return n / elapsed;
}

void ComputeMaps(const cv::Size& panorama_size, const ptzmr::PtzPose& pose,
                 const ptzmr::CameraIntrinsics& intrinsics, cv::Mat* map_x, cv::Mat* map_y) {
  const ptzmr::EquirectMapping mapping(panorama_size.width, panorama_size.height);
  map_x->create(intrinsics.height, intrinsics.width, CV_32FC1);
  map_y->create(intrinsics.height, intrinsics.width, CV_32FC1);
  for (int y = 0; y < intrinsics.height; ++y) {
    float* mx = map_x->ptr<float>(y);
    float* my = map_y->ptr<float>(y);
    for (int x = 0; x < intrinsics.width; ++x) {
      const Eigen::Vector2d p =
          mapping.PixelFromRay(ptzmr::PixelToRayInMount(Eigen::Vector2d(x, y), pose, intrinsics));
      mx[x] = static_cast<float>(p.x());
      my[x] = static_cast<float>(p.y());
    }
  }
}

} // namespace

int main(int argc, char** argv) {
  CLI::App app{"Render layer benchmark: headless frames per second vs OpenCV remap"};
  std::string panorama_path = std::string(PTZMR_DEFAULT_SHARED_DATA) + "/panoramas/pannellum-examplepano.jpg";
  int width = 1280, height = 720;
  double seconds = 3.0;
  app.add_option("--panorama", panorama_path, "Equirectangular panorama")->capture_default_str();
  app.add_option("--width", width, "Output width")->capture_default_str();
  app.add_option("--height", height, "Output height")->capture_default_str();
  app.add_option("--seconds", seconds, "Minimum time per figure")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  const cv::Mat panorama = cv::imread(panorama_path, cv::IMREAD_COLOR);
  if (panorama.empty()) {
    std::fprintf(stderr, "render_bench: cannot read %s\n", panorama_path.c_str());
    return 1;
  }
  using namespace ptzmr::render;
  std::unique_ptr<GlContext> context = CreateOffscreenContext();
  std::printf("renderer: %s (%s); panorama %dx%d; output %dx%d\n", context->RendererName().c_str(),
              context->VersionString().c_str(), panorama.cols, panorama.rows, width, height);
  SceneRenderer renderer(*context);
  renderer.SetPanorama(panorama);
  const ptzmr::CameraIntrinsics intrinsics = ptzmr::CameraIntrinsics::Centered(width, height);
  const ptzmr::PtzPose pose = ptzmr::PtzPose::FromDegrees(25.0, -15.0, 1.2 * width);
  cv::Mat frame(height, width, CV_8UC3);
  cv::randu(frame, cv::Scalar::all(0), cv::Scalar::all(255));
  renderer.SetFrame(frame, pose, intrinsics);

  std::printf("%-46s %10s\n", "what", "frames/s");
  const cv::Size size(width, height);
  const ViewCamera views[] = {CameraView(pose, intrinsics, 1.5, size, 50.0), AboveView(50.0, size, 90.0),
                              OrbitView(50.0, size, 30.0, 35.0, 2.2, 60.0)};
  const char* names[] = {"camera (widen 1.5)", "above", "orbit"};
  double camera_fps = 0.0;
  for (int i = 0; i < 3; ++i) {
    const double fps = FramesPerSecond(seconds, 5, [&] { (void)renderer.Render(views[i]); });
    if (i == 0)
      camera_fps = fps;
    std::printf("GL render + read back, %-23s %10.1f\n", names[i], fps);
  }
  const double set_frame_fps =
      FramesPerSecond(seconds, 5, [&] { renderer.SetFrame(frame, pose, intrinsics); });
  std::printf("%-46s %10.1f\n", "GL frame upload (SetFrame, mipmaps, outline)", set_frame_fps);
  const double panorama_only_fps = FramesPerSecond(seconds, 5, [&] {
    (void)renderer.Render(CameraView(pose, intrinsics, 1.0, size, 50.0), Layers::Parse("panorama"));
  });
  std::printf("%-46s %10.1f\n", "GL camera view, panorama layer only", panorama_only_fps);

  // CPU baselines: the panorama layer of the camera view (widen 1) by remap.
  cv::Mat map_x, map_y, out;
  ComputeMaps(panorama.size(), pose, intrinsics, &map_x, &map_y);
  for (const int threads : {1, cv::getNumberOfCPUs()}) {
    cv::setNumThreads(threads);
    const double remap_fps = FramesPerSecond(
        seconds, 5, [&] { cv::remap(panorama, out, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_WRAP); });
    const double full_fps = FramesPerSecond(seconds, 3, [&] {
      ComputeMaps(panorama.size(), pose, intrinsics, &map_x, &map_y);
      cv::remap(panorama, out, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_WRAP);
    });
    std::printf("CPU remap, maps precomputed, %d thread(s)%*s %10.1f   (GL panorama-only / CPU: %.2fx)\n",
                threads, threads > 9 ? 6 : 7, "", remap_fps, panorama_only_fps / remap_fps);
    std::printf("CPU maps + remap per frame, %d thread(s)%*s %10.1f   (GL panorama-only / CPU: %.2fx)\n",
                threads, threads > 9 ? 7 : 8, "", full_fps, panorama_only_fps / full_fps);
  }
  std::printf("GL camera view with all layers: %.1f frames/s\n", camera_fps);
  return 0;
}
