// Benchmark of the render layer (headless, OSMesa/llvmpipe), each figure beside a baseline measured in
// the same run:
//   - frames per second of SceneRenderer::Render (draw + read back) at 1280 × 720 for the camera,
//     above and orbit views, with the panorama, a projected 1280 × 720 live frame and its outline; with
//     the process CPU time per frame (llvmpipe's threads included), which the machine's load disturbs
//     less than the wall time;
//   - the camera view's panorama layer beside the same view warped on the CPU by OpenCV remap: with
//     maps precomputed (remap only, the most favourable case for the CPU) and with the maps computed per
//     frame (as a moving camera needs), single-threaded and with OpenCV's threads;
//   - `ptzmr track --show`'s per-frame work (frame upload with mipmaps, camera view drawn and read
//     back, in place of the window's blit) beside the tracker's own rate on a 1280 × 720 sequence of the
//     built-in scene tracked against a key-ray map of it: rendering must not be what limits `track --show`.
// Release build; prints a table and the load average (other processes share the machine).
#include "cpu_clock.h"
#include "ptzmr/features/sift.h"
#include "ptzmr/geometry/camera.h"
#include "ptzmr/geometry/equirect.h"
#include "ptzmr/map/keyray_map.h"
#include "ptzmr/render/context.h"
#include "ptzmr/render/scene_renderer.h"
#include "ptzmr/synth/builtin_scene.h"
#include "ptzmr/synth/view_render.h"
#include "ptzmr/tracking/tracker.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

namespace {

using ptzmr::bench::ProcessCpuSeconds;

using Clock = std::chrono::steady_clock;

std::string LoadAverage() {
  std::ifstream in("/proc/loadavg");
  std::string one, five, fifteen;
  in >> one >> five >> fifteen;
  return one + " " + five + " " + fifteen;
}

struct Rate {
  double frames_per_s = 0.0;
  double cpu_ms_per_frame = 0.0;
};

template <typename F> Rate Measure(double min_seconds, int min_frames, F&& frame) {
  frame(); // warm up (shader compilation, texture residency)
  int n = 0;
  const auto start = Clock::now();
  const double cpu_start = ProcessCpuSeconds();
  double elapsed = 0.0;
  while (n < min_frames || elapsed < min_seconds) {
    frame();
    ++n;
    elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  }
  return {n / elapsed, 1e3 * (ProcessCpuSeconds() - cpu_start) / n};
}

void PrintRate(const std::string& what, const Rate& r, const std::string& note = "") {
  std::printf("%-50s %9.1f %10.1f   %s\n", what.c_str(), r.frames_per_s, r.cpu_ms_per_frame, note.c_str());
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

// The tracker's rate on `frames` frames of a slow pan of the built-in scene at the given size, against
// a key-ray map of six exact views around it (the map's build is not timed).
Rate TrackerRate(int width, int height, int frames) {
  using namespace ptzmr;
  const cv::Mat panorama = MakeBuiltinPanorama(4096, 1);
  const CameraIntrinsics camera = CameraIntrinsics::Centered(width, height);
  const double focal = 1.1 * width;
  std::vector<ViewObservations> views;
  for (double tilt : {-14.0, 4.0}) {
    for (double pan : {-22.0, 0.0, 22.0}) {
      ViewObservations v;
      v.pose = PtzPose::FromDegrees(pan, tilt, focal);
      v.intrinsics = camera;
      v.features = DetectSift(RenderView(panorama, v.pose, camera), SiftOptions{});
      views.push_back(std::move(v));
    }
  }
  const KeyRayMap map = KeyRayMap::Build(views, KeyRayBuildOptions{});
  std::vector<cv::Mat> images;
  for (int i = 0; i < frames; ++i)
    images.push_back(RenderView(panorama, PtzPose::FromDegrees(-10.0 + 0.4 * i, -5.0, focal), camera));
  Tracker tracker(map, camera, TrackerOptions{});
  int tracked = 0;
  const auto start = Clock::now();
  const double cpu_start = ProcessCpuSeconds();
  for (int i = 0; i < frames; ++i)
    tracked += tracker.Track(images[static_cast<std::size_t>(i)], i / 25.0).status == PoseStatus::kTracked;
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  std::printf("(tracker: %d of %d frames tracked, %zu key-rays)\n", tracked, frames, map.size());
  return {frames / elapsed, 1e3 * (ProcessCpuSeconds() - cpu_start) / frames};
}

} // namespace

int main(int argc, char** argv) {
  CLI::App app{"Render layer benchmark: headless frames per second vs OpenCV remap and vs tracking"};
  std::string panorama_path = std::string(PTZMR_DEFAULT_SHARED_DATA) + "/panoramas/pannellum-examplepano.jpg";
  int width = 1280, height = 720, track_frames = 60;
  double seconds = 3.0;
  app.add_option("--panorama", panorama_path, "Equirectangular panorama")->capture_default_str();
  app.add_option("--width", width, "Output width")->capture_default_str();
  app.add_option("--height", height, "Output height")->capture_default_str();
  app.add_option("--seconds", seconds, "Minimum time per figure")->capture_default_str();
  app.add_option("--track-frames", track_frames, "Frames tracked for the tracker's rate (0: skip)")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  std::setvbuf(stdout, nullptr, _IOLBF, 0); // each figure as soon as it is measured

  const cv::Mat panorama = cv::imread(panorama_path, cv::IMREAD_COLOR);
  if (panorama.empty()) {
    std::fprintf(stderr, "render_bench: cannot read %s\n", panorama_path.c_str());
    return 1;
  }
  using namespace ptzmr::render;
  std::unique_ptr<GlContext> context = CreateOffscreenContext();
  std::printf("renderer: %s (%s); panorama %dx%d; output %dx%d; load average at start %s\n",
              context->RendererName().c_str(), context->VersionString().c_str(), panorama.cols, panorama.rows,
              width, height, LoadAverage().c_str());
  SceneRenderer renderer(*context); // the half-sphere (default)
  renderer.SetPanorama(panorama);
  const ptzmr::CameraIntrinsics intrinsics = ptzmr::CameraIntrinsics::Centered(width, height);
  const ptzmr::PtzPose pose = ptzmr::PtzPose::FromDegrees(25.0, -15.0, 1.2 * width);
  cv::Mat frame(height, width, CV_8UC3);
  cv::randu(frame, cv::Scalar::all(0), cv::Scalar::all(255));
  renderer.SetFrame(frame, pose, intrinsics);

  std::printf("%-50s %9s %10s\n", "what", "frames/s", "CPU ms/fr");
  const cv::Size size(width, height);
  const ViewCamera views[] = {CameraView(pose, intrinsics, 1.5, size, 50.0), AboveView(50.0, size, 90.0),
                              OrbitView(50.0, size, 30.0, 35.0, 2.2, 60.0)};
  const char* names[] = {"camera (widen 1.5)", "above", "orbit"};
  for (int i = 0; i < 3; ++i) {
    PrintRate(std::string("GL render + read back, all layers, ") + names[i],
              Measure(seconds, 5, [&] { (void)renderer.Render(views[i]); }));
  }
  PrintRate("GL frame upload (SetFrame: mipmaps, outline)",
            Measure(seconds, 5, [&] { renderer.SetFrame(frame, pose, intrinsics); }));
  const ViewCamera camera_view = CameraView(pose, intrinsics, 1.0, size, 50.0);
  const Rate panorama_only =
      Measure(seconds, 5, [&] { (void)renderer.Render(camera_view, Layers::Parse("panorama")); });
  PrintRate("GL camera view, panorama layer only", panorama_only);

  // CPU baselines: the panorama layer of the camera view (widen 1) by remap.
  cv::Mat map_x, map_y, out;
  ComputeMaps(panorama.size(), pose, intrinsics, &map_x, &map_y);
  const int default_threads = cv::getNumThreads();
  for (const int threads : {1, cv::getNumberOfCPUs()}) {
    cv::setNumThreads(threads);
    const Rate remap = Measure(
        seconds, 5, [&] { cv::remap(panorama, out, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_WRAP); });
    const Rate full = Measure(seconds, 3, [&] {
      ComputeMaps(panorama.size(), pose, intrinsics, &map_x, &map_y);
      cv::remap(panorama, out, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_WRAP);
    });
    char note[96];
    std::snprintf(note, sizeof(note), "GL panorama-only / CPU: %.2fx",
                  panorama_only.frames_per_s / remap.frames_per_s);
    PrintRate("CPU remap, maps precomputed, " + std::to_string(threads) + " thread(s)", remap, note);
    std::snprintf(note, sizeof(note), "GL panorama-only / CPU: %.2fx",
                  panorama_only.frames_per_s / full.frames_per_s);
    PrintRate("CPU maps + remap per frame, " + std::to_string(threads) + " thread(s)", full, note);
  }
  cv::setNumThreads(default_threads);

  // `ptzmr track --show`: per frame, the new frame uploaded at its pose and the camera view drawn.
  const Rate show = Measure(seconds, 5, [&] {
    renderer.SetFrame(frame, pose, intrinsics);
    (void)renderer.Render(views[0]); // the read back stands in for the window's blit and swap
  });
  PrintRate("track --show per frame: upload + camera view", show);
  // The same at the window's default size (LiveViewerOptions: at most 960 x 540), the frame still
  // uploaded at its own size.
  const double window_scale = std::min({1.0, 960.0 / width, 540.0 / height});
  const cv::Size window_size(static_cast<int>(std::lround(width * window_scale)),
                             static_cast<int>(std::lround(height * window_scale)));
  const ViewCamera window_view = CameraView(pose, intrinsics, 1.5, window_size, 50.0);
  const Rate show_window = Measure(seconds, 5, [&] {
    renderer.SetFrame(frame, pose, intrinsics);
    (void)renderer.Render(window_view);
  });
  PrintRate("track --show per frame, " + std::to_string(window_size.width) + "x" +
                std::to_string(window_size.height) + " window",
            show_window);
  if (track_frames > 0) {
    Rate track;
    try {
      track = TrackerRate(width, height, track_frames);
    } catch (const std::exception& e) {
      std::printf("tracker: %s\n", e.what());
      return 1;
    }
    char note[128];
    std::snprintf(note, sizeof(note), "render / tracking rate: %.2fx (%s window: %.2fx)",
                  show.frames_per_s / track.frames_per_s,
                  (std::to_string(window_size.width) + "x" + std::to_string(window_size.height)).c_str(),
                  show_window.frames_per_s / track.frames_per_s);
    PrintRate("tracker on the built-in scene (ptzmr track)", track, note);
  }
  std::printf("load average at the end %s\n", LoadAverage().c_str());
  return 0;
}
