// SynthesizeDataset (dataset_synth.h): background grid, live sequence, scene.json.
#include "ptzmr/synth/dataset_synth.h"

#include "occluders.h"
#include "ptzmr/geometry/angles.h"
#include "ptzmr/io/atomic_file.h"
#include "ptzmr/synth/view_render.h"
#include "ptzmr/util/error.h"
#include "ptzmr/util/progress.h"

#include <cmath>
#include <cstdio>
#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <random>

namespace ptzmr {
namespace {

namespace fs = std::filesystem;
using synth_internal::Occluder;

// Independent, reproducible random streams per purpose and item (no dependence on thread order).
std::uint32_t StreamSeed(std::uint32_t seed, std::uint32_t purpose, std::uint32_t item) {
  std::seed_seq seq{seed, purpose, item};
  std::uint32_t out = 0;
  seq.generate(&out, &out + 1);
  return out;
}

// Sensor model on a float BGR image (levels 0..255): gain, then Gaussian noise with
// σ² = read² + shot · level (read noise plus a photon-noise-like part), then 8-bit rounding. Each row
// draws from its own generator seeded by (seed, row), so the result does not depend on threads.
void ApplySensor(const cv::Mat& image_f, double gain, const RealismOptions& r, std::uint32_t seed,
                 cv::Mat* out) {
  out->create(image_f.size(), CV_8UC3);
  const auto g = static_cast<float>(gain);
  const auto read2 = static_cast<float>(r.read_noise * r.read_noise), shot = static_cast<float>(r.shot_noise);
  const bool noisy = r.read_noise > 0.0 || r.shot_noise > 0.0;
  cv::parallel_for_(cv::Range(0, image_f.rows), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      cv::RNG rng((static_cast<std::uint64_t>(seed) << 32) ^
                  (static_cast<std::uint64_t>(y) * 0x9E3779B97F4A7C15ULL) ^ 1ULL);
      const float* src = image_f.ptr<float>(y);
      uchar* dst = out->ptr<uchar>(y);
      for (int i = 0; i < image_f.cols * 3; ++i) {
        float v = g * src[i];
        if (noisy)
          v += std::sqrt(read2 + shot * std::max(v, 0.0f)) * static_cast<float>(rng.gaussian(1.0));
        dst[i] = cv::saturate_cast<uchar>(v);
      }
    }
  });
}

CameraIntrinsics Intrinsics(int width, int height, const RealismOptions& r) {
  CameraIntrinsics intr = CameraIntrinsics::Centered(width, height);
  intr.distortion = r.distortion;
  return intr;
}

ViewRenderOptions RenderOptions(const RealismOptions& r) {
  ViewRenderOptions o;
  o.supersample = r.supersample;
  return o;
}

void WriteImage(const fs::path& path, const cv::Mat& image, const std::vector<int>& params) {
  bool ok = false;
  try {
    ok = cv::imwrite(path.string(), image, params);
  } catch (const cv::Exception& e) {
    throw Error("cannot write " + path.string() + ": " + e.err);
  }
  Require(ok, "cannot write " + path.string());
}

std::size_t BackgroundFrameCount(const SynthOptions& o) {
  return o.make_background
             ? BackgroundGrid(o.background).size() * static_cast<std::size_t>(o.background.frames_per_view)
             : 0;
}

void WriteBackground(const cv::Mat& pano, const fs::path& dir, const SynthOptions& o, Progress* progress) {
  const BackgroundOptions& b = o.background;
  fs::create_directories(dir);
  const CameraIntrinsics intr = Intrinsics(b.width, b.height, o.realism);
  const std::vector<GridView> grid = BackgroundGrid(b);
  std::vector<ViewRow> views;
  std::vector<ViewPoseRow> truth;
  const std::string ext = b.png ? ".png" : ".jpg";
  const std::vector<int> params = b.png ? std::vector<int>{cv::IMWRITE_PNG_COMPRESSION, 3}
                                        : std::vector<int>{cv::IMWRITE_JPEG_QUALITY, b.jpeg_quality};
  for (std::size_t v = 0; v < grid.size(); ++v) {
    const GridView& g = grid[v];
    const PtzPose pose = PtzPose::FromDegrees(g.pan_deg, g.tilt_deg, g.focal_px);
    const cv::Mat clean = RenderView(pano, pose, intr, RenderOptions(o.realism));
    truth.push_back({g.name, g.pan_deg, g.tilt_deg, g.focal_px});

    // The camera's own readings: one per position, shared by its frames.
    std::mt19937 rng(StreamSeed(o.seed, 1, static_cast<std::uint32_t>(v)));
    std::normal_distribution<double> normal(0.0, 1.0);
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    ViewRow reading;
    reading.view = g.name;
    reading.pan_deg = WrapDeg(g.pan_deg + b.pan_noise_deg * normal(rng));
    reading.tilt_deg = g.tilt_deg + b.tilt_noise_deg * normal(rng);
    reading.focal_px = g.focal_px * (1.0 + b.focal_noise_rel * normal(rng));
    if (uni(rng) < b.empty_reading_fraction)
      reading.pan_deg.reset();
    if (uni(rng) < b.empty_reading_fraction)
      reading.tilt_deg.reset();
    if (uni(rng) < b.empty_reading_fraction)
      reading.focal_px.reset();

    for (int f = 0; f < b.frames_per_view; ++f) {
      cv::Mat frame = clean.clone();
      std::mt19937 occ_rng(StreamSeed(o.seed, 2, static_cast<std::uint32_t>(v * 1000 + f)));
      for (int k = 0; k < o.occluders.people_per_frame + o.occluders.cars_per_frame; ++k) {
        const auto ground = synth_internal::RandomGroundPointInView(pose, intr, o.occluders, occ_rng);
        if (!ground)
          break;
        const Occluder occ =
            synth_internal::RandomOccluder(k >= o.occluders.people_per_frame, *ground, 0.0, occ_rng);
        synth_internal::DrawOccluder(occ, 0.0, pose, intr, &frame);
      }
      cv::Mat frame_f, out;
      frame.convertTo(frame_f, CV_32F);
      ApplySensor(frame_f, 1.0, o.realism, StreamSeed(o.seed, 3, static_cast<std::uint32_t>(v * 1000 + f)),
                  &out);
      ViewRow row = reading;
      row.file = g.name + "_" + std::to_string(f) + ext;
      WriteImage(dir / row.file, out, params);
      views.push_back(row);
      progress->Advance();
    }
  }
  WriteViews(dir / "views.csv", views);
  WriteViewPoses(dir / "truth.csv", truth);
}

// Number of sub-frames for an exposure from pose a to pose b: consecutive sub-frames move ≤ 1.5 px
// (largest motion of the image's centre and corners).
int SubframeCount(const PtzPose& a, const PtzPose& b, const CameraIntrinsics& intr, int max_subframes) {
  double widest_px = 0.0;
  const double xs[3] = {0.0, 0.5 * (intr.width - 1), intr.width - 1.0};
  const double ys[3] = {0.0, 0.5 * (intr.height - 1), intr.height - 1.0};
  for (double x : xs) {
    for (double y : ys) {
      const Eigen::Vector3d ray = PixelToRayInMount({x, y}, a, intr);
      if (ray.isZero())
        continue;
      const Projection p = ProjectRayInMount(ray, b, intr);
      if (!p.in_front)
        return max_subframes;
      widest_px = std::max(widest_px, (p.pixel - Eigen::Vector2d(x, y)).norm());
    }
  }
  return std::clamp(static_cast<int>(std::ceil(widest_px / 1.5)), 1, max_subframes);
}

struct LiveSource {
  std::function<TimedPose(double)> pose_at;
  int frames = 0;
  double pan_min_deg = 0.0, pan_max_deg = 0.0; // where live occluders are placed
  std::vector<CommandRow> commands;            // commanded moves only
};

LiveSource MakeLiveSource(const SynthOptions& o) {
  const LiveOptions& l = o.live;
  LiveSource src;
  if (!l.trajectory_csv.empty()) {
    const std::vector<TrajectoryRow> rows = ReadTrajectory(l.trajectory_csv);
    Require(rows.size() >= 2, l.trajectory_csv.string() + ": a trajectory needs at least two rows");
    auto interp = std::make_shared<TrajectoryInterpolator>(rows, l.trajectory_fps,
                                                           static_cast<double>(l.width) / l.trajectory_width);
    const int available = static_cast<int>(std::floor(interp->duration_s() * l.fps + 1e-9)) + 1;
    src.frames = l.frames > 0 ? std::min(l.frames, available) : available;
    src.pose_at = [interp](double t) { return interp->At(t); };
    double lo = 1e9, hi = -1e9;
    for (const TrajectoryRow& r : rows) {
      lo = std::min(lo, r.pan_deg);
      hi = std::max(hi, r.pan_deg);
    }
    src.pan_min_deg = lo - 15.0;
    src.pan_max_deg = hi + 15.0;
  } else {
    src.frames = l.frames;
    src.commands = MakeCommandSchedule(l.commanded, l.frames / l.fps, StreamSeed(o.seed, 4, 0));
    auto motion = std::make_shared<CommandedMotion>(l.commanded, src.commands);
    src.pose_at = [motion](double t) { return motion->At(t); };
    src.pan_min_deg = l.commanded.pan_min_deg;
    src.pan_max_deg = l.commanded.pan_max_deg;
  }
  return src;
}

PtzPose ToPose(const TimedPose& p) {
  return PtzPose::FromDegrees(p.pan_deg, p.tilt_deg, p.focal_px);
}

void WriteLive(const cv::Mat& pano, const fs::path& dir, const SynthOptions& o, const LiveSource& src,
               Progress* progress) {
  const LiveOptions& l = o.live;
  const RealismOptions& r = o.realism;
  fs::create_directories(dir);
  const CameraIntrinsics intr = Intrinsics(l.width, l.height, r);

  std::mt19937 rng(StreamSeed(o.seed, 5, 0));
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::vector<Occluder> occluders;
  for (int k = 0; k < o.occluders.live_people + o.occluders.live_cars; ++k) {
    const bool car = k >= o.occluders.live_people;
    const Eigen::Vector3d ground =
        synth_internal::RandomGroundPointInPanRange(src.pan_min_deg, src.pan_max_deg, o.occluders, rng);
    occluders.push_back(
        synth_internal::RandomOccluder(car, ground, car ? 5.0 + 5.0 * uni(rng) : 1.0 + 0.6 * uni(rng), rng));
    occluders.back().span_m = car ? 12.0 : 5.0;
  }
  const double phase1 = 2.0 * kPi * uni(rng), phase2 = 2.0 * kPi * uni(rng);
  const auto gain_at = [&](double t) {
    return 1.0 + r.gain_drift * (0.7 * std::sin(2.0 * kPi * t / 11.0 + phase1) +
                                 0.3 * std::sin(2.0 * kPi * t / 4.3 + phase2));
  };

  const fs::path video_path = dir / "video.avi";
  cv::VideoWriter writer;
  // OpenCV's built-in MJPEG encoder: always available, and it honours the quality setting.
  writer.open(video_path.string(), cv::CAP_OPENCV_MJPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), l.fps,
              cv::Size(l.width, l.height), true);
  Require(writer.isOpened(), "cannot write the video " + video_path.string());
  writer.set(cv::VIDEOWRITER_PROP_QUALITY, l.video_quality);

  std::vector<FrameTimeRow> times;
  std::vector<FramePoseRow> truth;
  const ViewRenderOptions render = RenderOptions(r);
  cv::Mat sum, color_sum, alpha_sum, color, alpha, frame; // reused: no page faults per frame
  for (int k = 0; k < src.frames; ++k) {
    const double t = k / l.fps;
    const TimedPose mid = src.pose_at(t);
    const PtzPose mid_pose = ToPose(mid);
    ViewRenderOptions sub_render = render;
    if (sub_render.supersample == 0)
      sub_render.supersample = AutomaticSupersample(mid_pose, intr, pano.size(), render.max_supersample);
    const double half = 0.5 * r.exposure_s;
    const int subframes = r.exposure_s > 0.0
                              ? SubframeCount(ToPose(src.pose_at(t - half)), ToPose(src.pose_at(t + half)),
                                              intr, r.max_subframes)
                              : 1;
    std::vector<double> sub_t;
    std::vector<PtzPose> sub_poses;
    for (int i = 0; i < subframes; ++i) {
      sub_t.push_back(subframes == 1 ? t : t - half + (i + 0.5) * r.exposure_s / subframes);
      sub_poses.push_back(subframes == 1 ? mid_pose : ToPose(src.pose_at(sub_t.back())));
    }
    RenderExposure(pano, sub_poses, intr, sub_render).convertTo(sum, CV_32F);
    if (!occluders.empty()) {
      // Occluders blur too: their premultiplied colour and coverage averaged over the sub-frames.
      color_sum.create(sum.size(), CV_32FC3);
      alpha_sum.create(sum.size(), CV_32FC1);
      color_sum.setTo(0.0);
      alpha_sum.setTo(0.0);
      for (int i = 0; i < subframes; ++i) {
        color.create(sum.size(), CV_8UC3);
        alpha.create(sum.size(), CV_8UC1);
        color.setTo(0);
        alpha.setTo(0);
        for (const Occluder& occ : occluders)
          synth_internal::DrawOccluder(occ, sub_t[static_cast<std::size_t>(i)],
                                       sub_poses[static_cast<std::size_t>(i)], intr, &color, &alpha);
        cv::accumulate(color, color_sum);
        cv::accumulate(alpha, alpha_sum);
      }
      const float inv_n = 1.0f / static_cast<float>(subframes), inv_a = inv_n / 255.0f;
      for (int y = 0; y < sum.rows; ++y) {
        float* p = sum.ptr<float>(y);
        const float* c = color_sum.ptr<float>(y);
        const float* a = alpha_sum.ptr<float>(y);
        for (int x = 0; x < sum.cols; ++x) {
          if (a[x] == 0.0f)
            continue;
          const float keep = 1.0f - a[x] * inv_a;
          for (int ch = 0; ch < 3; ++ch)
            p[3 * x + ch] = p[3 * x + ch] * keep + c[3 * x + ch] * inv_n;
        }
      }
    }
    ApplySensor(sum, gain_at(t), r, StreamSeed(o.seed, 6, static_cast<std::uint32_t>(k)), &frame);
    writer.write(frame);
    times.push_back({k, t});
    FramePoseRow row;
    row.frame = k;
    row.t_s = t;
    row.pan_deg = mid.pan_deg;
    row.tilt_deg = mid.tilt_deg;
    row.focal_px = mid.focal_px;
    truth.push_back(row);
    progress->Advance();
  }
  writer.release();

  // The video must open again and hold every frame (a codec that silently wrote nothing is an error).
  cv::VideoCapture check(video_path.string());
  Require(check.isOpened(), "the written video " + video_path.string() + " does not open again");
  const auto count = static_cast<long long>(std::llround(check.get(cv::CAP_PROP_FRAME_COUNT)));
  cv::Mat first;
  Require(check.read(first) && first.cols == l.width && first.rows == l.height && count == src.frames,
          "the written video " + video_path.string() + " does not read back with " +
              std::to_string(src.frames) + " frames of " + std::to_string(l.width) + "x" +
              std::to_string(l.height));

  WriteFrameTimes(dir / "frames.csv", times);
  WriteTruthPoses(dir / "truth.csv", truth);
  if (l.trajectory_csv.empty())
    WriteCommands(dir / "commands.csv", src.commands);
}

nlohmann::json SceneJson(const cv::Mat& pano, const SynthOptions& o) {
  using nlohmann::json;
  const LensDistortion& d = o.realism.distortion;
  json scene = {
      {"format", "ptzmr synthetic data set"},
      {"version", 1},
      {"panorama", {{"name", o.panorama_name}, {"width", pano.cols}, {"height", pano.rows}}},
      {"seed", o.seed},
      {"distortion", {{"k1", d.k1}, {"k2", d.k2}, {"p1", d.p1}, {"p2", d.p2}, {"k3", d.k3}}},
      {"principal_point", "image centre ((W - 1) / 2, (H - 1) / 2)"},
      {"occluders",
       {{"people_per_frame", o.occluders.people_per_frame},
        {"cars_per_frame", o.occluders.cars_per_frame},
        {"live_people", o.occluders.live_people},
        {"live_cars", o.occluders.live_cars},
        {"ground_height_m", o.occluders.ground_height_m}}},
      {"realism",
       {{"exposure_s", o.realism.exposure_s},
        {"max_subframes", o.realism.max_subframes},
        {"read_noise", o.realism.read_noise},
        {"shot_noise", o.realism.shot_noise},
        {"gain_drift", o.realism.gain_drift},
        {"supersample", o.realism.supersample}}},
  };
  if (o.make_background) {
    const BackgroundOptions& b = o.background;
    scene["background"] = {{"width", b.width},
                           {"height", b.height},
                           {"focal_px", b.focal_px},
                           {"pan_range_deg", {b.pan_min_deg, b.pan_max_deg}},
                           {"tilt_range_deg", {b.tilt_min_deg, b.tilt_max_deg}},
                           {"overlap", b.overlap},
                           {"frames_per_view", b.frames_per_view},
                           {"pan_noise_deg", b.pan_noise_deg},
                           {"tilt_noise_deg", b.tilt_noise_deg},
                           {"focal_noise_rel", b.focal_noise_rel},
                           {"empty_reading_fraction", b.empty_reading_fraction},
                           {"format", b.png ? "png" : "jpeg"}};
  }
  if (o.make_live) {
    const LiveOptions& l = o.live;
    json live = {{"width", l.width},
                 {"height", l.height},
                 {"fps", l.fps},
                 {"video_quality", l.video_quality},
                 {"t_s", "middle of the exposure; truth is the pose at t_s"}};
    if (!l.trajectory_csv.empty()) {
      live["mode"] = "trajectory";
      live["trajectory"] = {
          {"file", l.trajectory_csv.filename().string()},
          {"fps", l.trajectory_fps},
          {"width", l.trajectory_width},
          {"interpolation", "cubic Hermite, finite-difference tangents, on pan, tilt, ln focal"}};
    } else {
      const CommandedMoveOptions& c = l.commanded;
      live["mode"] = "commanded";
      live["motion_law"] = {
          {"description",
           "per axis: a command u takes effect after latency_s; the velocity then moves toward u * max_speed "
           "at "
           "constant acceleration, then cruises; position is its exact integral. Zoom acts on ln(focal_px)."},
          {"latency_s", c.latency_s},
          {"pan", {{"max_speed_deg_s", c.pan_max_speed_deg_s}, {"accel_deg_s2", c.pan_accel_deg_s2}}},
          {"tilt", {{"max_speed_deg_s", c.tilt_max_speed_deg_s}, {"accel_deg_s2", c.tilt_accel_deg_s2}}},
          {"zoom", {{"max_speed_log_s", c.zoom_max_speed_log_s}, {"accel_log_s2", c.zoom_accel_log_s2}}},
          {"start",
           {{"pan_deg", c.start_pan_deg}, {"tilt_deg", c.start_tilt_deg}, {"focal_px", c.start_focal_px}}},
          {"limits",
           {{"pan_deg", {c.pan_min_deg, c.pan_max_deg}},
            {"tilt_deg", {c.tilt_min_deg, c.tilt_max_deg}},
            {"focal_px", {c.focal_min_px, c.focal_max_px}}}}};
    }
    scene["live"] = live;
  }
  return scene;
}

} // namespace

void SynthesizeDataset(const cv::Mat& panorama, const fs::path& out_dir, const SynthOptions& options) {
  options.Check();
  Require(!panorama.empty(), "the panorama is empty");
  Require(panorama.depth() == CV_8U &&
              (panorama.channels() == 1 || panorama.channels() == 3 || panorama.channels() == 4),
          "the panorama must be an 8-bit gray, BGR or BGRA image");
  Require(panorama.cols == 2 * panorama.rows, "the panorama must be twice as wide as high (equirectangular)");
  Require(!out_dir.empty(), "no output folder given");
  cv::Mat pano = panorama;
  if (pano.channels() == 1)
    cv::cvtColor(panorama, pano, cv::COLOR_GRAY2BGR);
  if (pano.channels() == 4)
    cv::cvtColor(panorama, pano, cv::COLOR_BGRA2BGR);

  // Inputs are read before anything is written, so bad input leaves no trace.
  LiveSource live;
  if (options.make_live)
    live = MakeLiveSource(options);

  AtomicDirectory dir(out_dir);
  Progress progress("synth", BackgroundFrameCount(options) + static_cast<std::size_t>(live.frames),
                    options.quiet);
  if (options.make_background)
    WriteBackground(pano, dir.path() / "background", options, &progress);
  if (options.make_live)
    WriteLive(pano, dir.path() / "live", options, live, &progress);
  AtomicWriteText(dir.path() / "scene.json", SceneJson(pano, options).dump(2) + "\n");
  progress.Finish();
  dir.Commit();
}

} // namespace ptzmr
