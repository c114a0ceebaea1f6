// The data set generator: grid, motion laws, layout and exact truth.
#include "ptzmr/geometry/angles.h"
#include "ptzmr/io/csv.h"
#include "ptzmr/synth/builtin_scene.h"
#include "ptzmr/synth/dataset_synth.h"
#include "ptzmr/synth/view_render.h"
#include "ptzmr/util/error.h"
#include "testing/testing.h"

#include <cmath>
#include <fstream>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <set>

namespace ptzmr {
namespace {

namespace fs = std::filesystem;

const cv::Mat& Pano() {
  static const cv::Mat pano = MakeBuiltinPanorama(512, 2);
  return pano;
}

// A small, fast data set: tiny views, few frames, no noise and no occluders unless a test adds them.
SynthOptions SmallOptions() {
  SynthOptions o;
  o.quiet = true;
  o.background.width = 96;
  o.background.height = 64;
  o.background.focal_px = 80.0;
  o.background.pan_min_deg = -60.0;
  o.background.pan_max_deg = 60.0;
  o.background.tilt_min_deg = -30.0;
  o.background.tilt_max_deg = 20.0;
  o.background.frames_per_view = 2;
  o.background.png = true;
  o.live.width = 96;
  o.live.height = 64;
  o.live.frames = 12;
  o.live.commanded.start_focal_px = 90.0;
  o.live.commanded.focal_min_px = 70.0;
  o.live.commanded.focal_max_px = 160.0;
  o.occluders.people_per_frame = o.occluders.cars_per_frame = 0;
  o.occluders.live_people = o.occluders.live_cars = 0;
  o.realism.read_noise = o.realism.shot_noise = o.realism.gain_drift = 0.0;
  return o;
}

TEST(BackgroundGrid, CoversTheRangeWithOverlap) {
  BackgroundOptions o; // defaults: 1280x720 at f = 900, pan -90..90, tilt -45..25
  const std::vector<GridView> grid = BackgroundGrid(o);
  const double hfov = RadToDeg(2 * std::atan(640.0 / 900.0)), vfov = RadToDeg(2 * std::atan(360.0 / 900.0));
  std::set<double> tilts;
  double pan_lo = 1e9, pan_hi = -1e9;
  for (const GridView& v : grid) {
    tilts.insert(v.tilt_deg);
    pan_lo = std::min(pan_lo, v.pan_deg);
    pan_hi = std::max(pan_hi, v.pan_deg);
    EXPECT_EQ(v.focal_px, 900.0);
  }
  EXPECT_GE(grid.size(), 12u);
  EXPECT_LE(grid.size(), 30u);
  EXPECT_NEAR(*tilts.begin() - 0.5 * vfov, -45.0, 1e-9);
  EXPECT_NEAR(*tilts.rbegin() + 0.5 * vfov, 25.0, 1e-9);
  EXPECT_NEAR(pan_lo - 0.5 * hfov, -90.0, 1e-9);
  EXPECT_NEAR(pan_hi + 0.5 * hfov, 90.0, 1e-9);
  // Neighbours in a row and between rows overlap by at least the requested half.
  for (std::size_t i = 1; i < grid.size(); ++i) {
    if (grid[i].tilt_deg == grid[i - 1].tilt_deg) {
      EXPECT_LE(grid[i].pan_deg - grid[i - 1].pan_deg, 0.5 * hfov + 1e-9);
    }
  }
  for (auto it = std::next(tilts.begin()); it != tilts.end(); ++it) {
    EXPECT_LE(*it - *std::prev(it), 0.5 * vfov + 1e-9);
  }
  EXPECT_EQ(grid.front().name, "v000");
  EXPECT_GT(grid.front().tilt_deg, grid.back().tilt_deg); // top row first

  o.pan_min_deg = -180.0;
  o.pan_max_deg = 180.0;
  const std::vector<GridView> ring = BackgroundGrid(o);
  std::set<double> pans;
  for (const GridView& v : ring) {
    if (v.tilt_deg == ring.front().tilt_deg) {
      pans.insert(v.pan_deg);
    }
  }
  // A full turn: evenly spaced, no duplicate at ±180.
  const double spacing = 360.0 / static_cast<double>(pans.size());
  EXPECT_LE(spacing,
            0.5 * hfov / std::cos(DegToRad(std::max(0.0, std::abs(ring.front().tilt_deg) - 0.5 * vfov))) +
                1e-9);
}

TEST(Trajectory, InterpolatesSparseRowsExactlyAndSmoothly) {
  // Rows every 10 frames at 30 fps; pan crosses ±180.
  const std::vector<TrajectoryRow> rows = {{100, 176.0, -10.0, 1000.0},
                                           {110, 178.0, -9.0, 1100.0},
                                           {120, -180.0, -8.0, 1210.0},
                                           {130, -178.0, -7.0, 1331.0}};
  const TrajectoryInterpolator interp(rows, 30.0, 0.5);
  EXPECT_NEAR(interp.duration_s(), 1.0, 1e-12);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const TimedPose p = interp.At(static_cast<double>(rows[i].frame - 100) / 30.0);
    EXPECT_NEAR(WrapDeg(p.pan_deg - rows[i].pan_deg), 0.0, 1e-9);
    EXPECT_NEAR(p.tilt_deg, rows[i].tilt_deg, 1e-9);
    EXPECT_NEAR(p.focal_px, 0.5 * rows[i].focal_px, 1e-9); // focal scaled (e.g. 640 / 1280)
  }
  // Linear pan and tilt and geometric focal are reproduced exactly between rows, across the seam.
  for (int f = 100; f <= 130; ++f) {
    const TimedPose p = interp.At((f - 100) / 30.0);
    EXPECT_NEAR(WrapDeg(p.pan_deg - (176.0 + 0.2 * (f - 100))), 0.0, 1e-9) << f;
    EXPECT_NEAR(p.tilt_deg, -10.0 + 0.1 * (f - 100), 1e-9);
    EXPECT_NEAR(p.focal_px, 500.0 * std::pow(1.1, (f - 100) / 10.0), 1e-6);
    EXPECT_GT(p.pan_deg > 0 ? p.pan_deg : p.pan_deg + 360.0, 175.9); // never the long way round
  }
}

TEST(CommandedMotion, FollowsTheDocumentedLaw) {
  CommandedMoveOptions o;
  o.latency_s = 0.1;
  o.pan_max_speed_deg_s = 40.0;
  o.pan_accel_deg_s2 = 80.0;
  o.start_pan_deg = -10.0;
  // Pan at u = 0.5 (20°/s) from t = 1, stop at t = 3.
  const CommandedMotion motion(o, {{1.0, 0.5, 0.0, 0.0}, {3.0, 0.0, 0.0, 0.0}});
  EXPECT_DOUBLE_EQ(motion.At(1.05).pan_deg, -10.0); // latency
  // Ramp: 0.25 s to reach 20°/s; x = a t² / 2.
  EXPECT_NEAR(motion.At(1.1 + 0.2).pan_deg, -10.0 + 0.5 * 80.0 * 0.04, 1e-9);
  // Cruise: ramp distance 2.5° then 20°/s.
  EXPECT_NEAR(motion.At(2.0).pan_deg, -10.0 + 2.5 + 20.0 * (2.0 - 1.35), 1e-9);
  // Stop at 3 (effect 3.1): symmetric deceleration adds 2.5° more, then rest.
  const double end = -10.0 + 2.5 + 20.0 * (3.1 - 1.35) + 2.5;
  EXPECT_NEAR(motion.At(3.35).pan_deg, end, 1e-9);
  EXPECT_NEAR(motion.At(5.0).pan_deg, end, 1e-9);
  EXPECT_DOUBLE_EQ(motion.At(2.0).tilt_deg, o.start_tilt_deg);
  EXPECT_NEAR(motion.At(2.0).focal_px, o.start_focal_px, 1e-9);
  // Zoom acts on ln f: at cruise, focal grows by exp(speed · t).
  const CommandedMotion zoom(o, {{0.0, 0.0, 0.0, 1.0}});
  const double ramp = o.zoom_max_speed_log_s / o.zoom_accel_log_s2;
  const double t = 0.1 + ramp + 0.2;
  EXPECT_NEAR(std::log(zoom.At(t).focal_px / o.start_focal_px),
              0.5 * o.zoom_max_speed_log_s * ramp + o.zoom_max_speed_log_s * 0.2, 1e-9);
}

TEST(CommandedMotion, ScheduleStaysInsideTheBox) {
  const CommandedMoveOptions o;
  for (std::uint32_t seed = 1; seed <= 5; ++seed) {
    const std::vector<CommandRow> commands = MakeCommandSchedule(o, 20.0, seed);
    ASSERT_GE(commands.size(), 4u);
    const CommandedMotion motion(o, commands);
    double moved = 0.0;
    TimedPose last = motion.At(0.0);
    for (double t = 0.0; t <= 22.0; t += 0.02) {
      const TimedPose p = motion.At(t);
      EXPECT_GE(p.pan_deg, o.pan_min_deg);
      EXPECT_LE(p.pan_deg, o.pan_max_deg);
      EXPECT_GE(p.tilt_deg, o.tilt_min_deg);
      EXPECT_LE(p.tilt_deg, o.tilt_max_deg);
      EXPECT_GE(p.focal_px, o.focal_min_px);
      EXPECT_LE(p.focal_px, o.focal_max_px);
      moved += std::abs(p.pan_deg - last.pan_deg);
      last = p;
    }
    EXPECT_GT(moved, 30.0); // it does move
    const std::vector<CommandRow> again = MakeCommandSchedule(o, 20.0, seed);
    ASSERT_EQ(again.size(), commands.size());
    for (std::size_t i = 0; i < commands.size(); ++i) {
      EXPECT_EQ(again[i].t_s, commands[i].t_s);
      EXPECT_EQ(again[i].pan_speed, commands[i].pan_speed);
      EXPECT_EQ(again[i].tilt_speed, commands[i].tilt_speed);
      EXPECT_EQ(again[i].zoom_speed, commands[i].zoom_speed);
    }
  }
}

TEST(SynthesizeDataset, LayoutAndExactTruth) {
  testing::TempDir tmp;
  const fs::path out = tmp / "ds";
  const SynthOptions o = SmallOptions();
  SynthesizeDataset(Pano(), out, o);

  const std::vector<GridView> grid = BackgroundGrid(o.background);
  const std::vector<ViewRow> views = ReadViews(out / "background/views.csv");
  const std::vector<ViewPoseRow> truth = ReadViewPoses(out / "background/truth.csv");
  ASSERT_EQ(views.size(), grid.size() * 2);
  ASSERT_EQ(truth.size(), grid.size());
  CameraIntrinsics intr = CameraIntrinsics::Centered(96, 64);
  for (std::size_t i = 0; i < views.size(); ++i) {
    const ViewPoseRow& t = truth[i / 2];
    EXPECT_EQ(views[i].view, t.view);
    ASSERT_TRUE(views[i].pan_deg && views[i].tilt_deg && views[i].focal_px);
    EXPECT_LT(std::abs(WrapDeg(*views[i].pan_deg - t.pan_deg)), 5 * 0.5); // readings: 0.5° noise
    EXPECT_LT(std::abs(*views[i].focal_px / t.focal_px - 1.0), 5 * 0.03);
    // Without noise and occluders a frame is exactly the panorama seen at its truth pose.
    const cv::Mat image = cv::imread((out / "background" / views[i].file).string(), cv::IMREAD_COLOR);
    ASSERT_FALSE(image.empty()) << views[i].file;
    const cv::Mat expected =
        RenderView(Pano(), PtzPose::FromDegrees(t.pan_deg, t.tilt_deg, t.focal_px), intr);
    EXPECT_EQ(cv::norm(image, expected, cv::NORM_INF), 0.0) << views[i].file;
  }
  // Live: video, frame times, truth and commands; the video reads back frame for frame.
  const std::vector<FramePoseRow> live_truth = ReadFramePoses(out / "live/truth.csv");
  const std::vector<FrameTimeRow> times = ReadFrameTimes(out / "live/frames.csv");
  ASSERT_EQ(live_truth.size(), 12u);
  ASSERT_EQ(times.size(), 12u);
  for (std::size_t k = 0; k < 12; ++k) {
    EXPECT_EQ(live_truth[k].frame, static_cast<long long>(k));
    EXPECT_DOUBLE_EQ(times[k].t_s, static_cast<double>(k) / o.live.fps);
  }
  const std::vector<CommandRow> commands = ReadCommands(out / "live/commands.csv");
  const CommandedMotion motion(o.live.commanded, commands);
  for (const FramePoseRow& r : live_truth) {
    const TimedPose p = motion.At(r.t_s);
    EXPECT_NEAR(WrapDeg(p.pan_deg - r.pan_deg), 0.0, 1e-9);
    EXPECT_NEAR(p.tilt_deg, r.tilt_deg, 1e-9);
    EXPECT_NEAR(p.focal_px, r.focal_px, 1e-9);
  }
  cv::VideoCapture video((out / "live/video.avi").string());
  ASSERT_TRUE(video.isOpened());
  int frames = 0;
  cv::Mat frame;
  while (video.read(frame)) {
    EXPECT_EQ(frame.size(), cv::Size(96, 64));
    ++frames;
  }
  EXPECT_EQ(frames, 12);
  std::ifstream scene_file(out / "scene.json");
  const nlohmann::json scene = nlohmann::json::parse(scene_file);
  EXPECT_EQ(scene["live"]["mode"], "commanded");
  EXPECT_EQ(scene["distortion"]["k1"], 0.0);
  // Nothing else is left beside the data set (the temporary folder is gone).
  EXPECT_EQ(std::distance(fs::directory_iterator(tmp.path()), fs::directory_iterator()), 1);
}

TEST(SynthesizeDataset, DeterministicFromSeed) {
  testing::TempDir tmp;
  SynthOptions o = SmallOptions();
  o.make_live = false;
  o.occluders.people_per_frame = 3;
  o.occluders.cars_per_frame = 1;
  o.background.focal_px = 40.0; // wide: ground in view for the occluders
  o.background.pan_min_deg = -40.0;
  o.background.pan_max_deg = 40.0;
  o.background.tilt_min_deg = -50.0;
  o.background.tilt_max_deg = 0.0;
  o.realism.read_noise = 2.0;
  SynthesizeDataset(Pano(), tmp / "a", o);
  SynthesizeDataset(Pano(), tmp / "b", o);
  o.seed = 9;
  SynthesizeDataset(Pano(), tmp / "c", o);
  const std::vector<ViewRow> a = ReadViews(tmp / "a/background/views.csv");
  const std::vector<ViewRow> c = ReadViews(tmp / "c/background/views.csv");
  ASSERT_EQ(a.size(), c.size());
  bool readings_differ = false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const cv::Mat ia = cv::imread((tmp / "a/background" / a[i].file).string());
    const cv::Mat ib = cv::imread((tmp / "b/background" / a[i].file).string());
    EXPECT_EQ(cv::norm(ia, ib, cv::NORM_INF), 0.0);
    readings_differ |= a[i].pan_deg != c[i].pan_deg;
  }
  EXPECT_TRUE(readings_differ);
  // Frames of one view differ (noise, occluders moved), frames of different seeds too.
  const cv::Mat f0 = cv::imread((tmp / "a/background" / a[0].file).string());
  const cv::Mat f1 = cv::imread((tmp / "a/background" / a[1].file).string());
  EXPECT_GT(cv::norm(f0, f1, cv::NORM_L1), 0.0);
}

TEST(SynthesizeDataset, TrajectoryDrivesTheLiveCamera) {
  testing::TempDir tmp;
  const fs::path csv = tmp / "traj.csv";
  std::ofstream(csv) << "frame,pan_deg,tilt_deg,focal_px\n500,10,-5,1280\n510,12,-6,1400\n520,13,-6.5,1500\n";
  SynthOptions o = SmallOptions();
  o.make_background = false;
  o.live.trajectory_csv = csv;
  o.live.fps = 30.0;
  o.live.frames = 0; // all
  o.live.width = 128;
  o.live.height = 72;
  SynthesizeDataset(Pano(), tmp / "ds", o);
  const std::vector<FramePoseRow> truth = ReadFramePoses(tmp / "ds/live/truth.csv");
  ASSERT_EQ(truth.size(), 21u); // frames 500..520 at 30 fps
  EXPECT_NEAR(truth[10].pan_deg, 12.0, 1e-9);
  EXPECT_NEAR(truth[10].tilt_deg, -6.0, 1e-9);
  EXPECT_NEAR(truth[10].focal_px, 1400.0 * 128.0 / 1280.0, 1e-9); // scaled by width / 1280
  EXPECT_FALSE(fs::exists(tmp / "ds/live/commands.csv"));
  EXPECT_FALSE(fs::exists(tmp / "ds/background"));
}

TEST(SynthesizeDataset, BadInputLeavesNothing) {
  testing::TempDir tmp;
  SynthOptions o = SmallOptions();
  o.live.trajectory_csv = tmp / "missing.csv";
  EXPECT_THROW(SynthesizeDataset(Pano(), tmp / "ds", o), Error);
  std::ofstream(tmp / "bad.csv") << "frame,pan_deg,tilt_deg\n0,1,2\n10,2,3\n";
  o.live.trajectory_csv = tmp / "bad.csv";
  EXPECT_THROW(SynthesizeDataset(Pano(), tmp / "ds", o), Error);
  o = SmallOptions();
  o.background.overlap = 0.99;
  EXPECT_THROW(SynthesizeDataset(Pano(), tmp / "ds", o), Error);
  EXPECT_THROW(SynthesizeDataset(cv::Mat(10, 30, CV_8UC3), tmp / "ds", SmallOptions()), Error);
  EXPECT_EQ(std::distance(fs::directory_iterator(tmp.path()), fs::directory_iterator()), 1); // bad.csv only
  EXPECT_FALSE(fs::exists(tmp / "ds"));
}

} // namespace
} // namespace ptzmr
