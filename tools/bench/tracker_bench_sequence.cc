#include "tracker_bench_sequence.h"

#include "ptzmr/io/video_source.h"
#include "ptzmr/synth/view_render.h"
#include "ptzmr/util/error.h"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <opencv2/videoio.hpp>
#include <random>
#include <string>
#include <unistd.h>

namespace ptzmr::tracker_bench {
namespace {

bool PoseChanged(const PtzPose& a, const PtzPose& b) {
  return std::abs(a.pan_rad - b.pan_rad) > 1e-12 || std::abs(a.tilt_rad - b.tilt_rad) > 1e-12 ||
         std::abs(a.focal_px / b.focal_px - 1.0) > 1e-12;
}

} // namespace

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty())
    return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

Sequence MakeSequence(const cv::Mat& pano, const CameraIntrinsics& cam, const CommandedMoveOptions& law,
                      int frames, unsigned seed) {
  Sequence s;
  s.seed = seed;
  const CommandedMotion motion(law, MakeCommandSchedule(law, frames / 25.0, seed));
  const std::filesystem::path video =
      std::filesystem::temp_directory_path() /
      ("ptzmr_tracker_bench." + std::to_string(getpid()) + "." + std::to_string(seed) + ".avi");
  {
    cv::VideoWriter writer(video.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25.0,
                           {cam.width, cam.height});
    for (int i = 0; i < frames; ++i) {
      const TimedPose p = motion.At(i / 25.0);
      s.truth.push_back(PtzPose::FromDegrees(p.pan_deg, p.tilt_deg, p.focal_px));
      s.moving.push_back(i > 0 && PoseChanged(s.truth[static_cast<std::size_t>(i)],
                                              s.truth[static_cast<std::size_t>(i - 1)]));
      writer.write(RenderView(pano, s.truth.back(), cam));
    }
  }
  VideoSourceOptions vo;
  vo.quiet = true;
  auto source = VideoSource::Open(video.string(), vo);
  VideoFrame f;
  while (source->Read(&f))
    s.images.push_back(f.image);
  s.decode_s = source->stats().decode_s;
  std::filesystem::remove(video);
  Require(s.images.size() == s.truth.size(), "the bench's video decoded to " +
                                                 std::to_string(s.images.size()) + " frames of " +
                                                 std::to_string(frames));
  return s;
}

CommandedMoveOptions SeedStart(CommandedMoveOptions law, unsigned seed) {
  std::mt19937 rng(seed * 7919u + 17u);
  const auto uniform = [&](double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(rng);
  };
  law.start_pan_deg = uniform(law.pan_min_deg + 5.0, law.pan_max_deg - 5.0);
  law.start_tilt_deg = uniform(law.tilt_min_deg + 5.0, law.tilt_max_deg - 5.0);
  law.start_focal_px =
      std::exp(uniform(std::log(law.focal_min_px * 1.05), std::log(law.focal_max_px / 1.05)));
  return law;
}

} // namespace ptzmr::tracker_bench
