// The motion model: exact profiles, the JSON file, the fit against the synth generator's commanded
// moves (a law of the same family with accel = decel, so the fit must recover it), and prediction on
// another run of the same camera compared with constant-velocity prediction (Table I form).
#include "ptzmr/synth/dataset_synth.h"
#include "ptzmr/tracking/motion_fit.h"
#include "ptzmr/tracking/motion_model.h"
#include "ptzmr/util/error.h"
#include "testing/testing.h"

#include <fstream>
#include <gtest/gtest.h>
#include <random>

namespace ptzmr {
namespace {

TEST(AxisProfile, AccelerationCruiseDecelerationIsExact) {
  // u = 1 at t = 0, stop at t = 2; latency 0.1 s, 10 units/s, accel 20 units/s², decel 40 units/s².
  const AxisProfile p({0.1, 10.0, 20.0, 40.0}, {0.0, 2.0}, {1.0, 0.0});
  EXPECT_DOUBLE_EQ(p.Position(0.1), 0.0);
  EXPECT_NEAR(p.Position(0.35), 0.5 * 20.0 * 0.25 * 0.25, 1e-12); // accelerating
  EXPECT_NEAR(p.Position(0.6), 2.5, 1e-12);                       // reaches 10 after 0.5 s
  EXPECT_NEAR(p.Position(1.0), 2.5 + 4.0, 1e-12);                 // cruising
  EXPECT_NEAR(p.Velocity(2.1), 10.0, 1e-12);                      // stop takes effect at 2.1
  EXPECT_NEAR(p.Position(2.1 + 0.25), 2.5 + 15.0 + 10.0 * 0.25 - 0.5 * 40.0 * 0.0625, 1e-12);
  EXPECT_NEAR(p.Position(5.0), 2.5 + 15.0 + 1.25, 1e-12); // at rest after 0.25 s decel
  EXPECT_DOUBLE_EQ(p.Velocity(5.0), 0.0);
}

TEST(AxisProfile, ReversalDeceleratesThroughZeroThenAccelerates) {
  const AxisProfile p({0.0, 10.0, 20.0, 40.0}, {0.0, 1.0}, {1.0, -0.5});
  EXPECT_NEAR(p.Velocity(1.0), 10.0, 1e-12);
  EXPECT_NEAR(p.Velocity(1.25), 0.0, 1e-12);        // decel 40: 10 → 0 in 0.25 s
  EXPECT_NEAR(p.Velocity(1.25 + 0.1), -2.0, 1e-12); // then accel 20 toward −5
  EXPECT_NEAR(p.Velocity(3.0), -5.0, 1e-12);
  // Continuous position (no jumps at the phase boundaries).
  for (double t = 0.0; t < 3.0; t += 0.001) {
    EXPECT_NEAR(p.Position(t + 1e-7) - p.Position(t), p.Velocity(t) * 1e-7, 1e-9) << t;
  }
}

TEST(MotionModel, JsonRoundTripAndBadFiles) {
  ptzmr::testing::TempDir dir;
  MotionModelParams params;
  params.pan = {0.07, 41.0, 77.0, 90.0};
  params.zoom_space = ZoomSpace::kFocal;
  SaveMotionModel(dir / "m.json", params, R"({"fit": {"n": 3}})");
  const MotionModelParams back = LoadMotionModel(dir / "m.json");
  EXPECT_EQ(back.pan.latency_s, 0.07);
  EXPECT_EQ(back.pan.decel, 90.0);
  EXPECT_EQ(back.zoom_space, ZoomSpace::kFocal);
  std::ofstream(dir / "bad.json") << "{not json";
  EXPECT_THROW(LoadMotionModel(dir / "bad.json"), Error);
  EXPECT_THROW(LoadMotionModel(dir / "missing.json"), Error);
  std::ofstream(dir / "newer.json") << R"({"format": "ptzmr-motion", "version": 99})";
  try {
    LoadMotionModel(dir / "newer.json");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("newer"), std::string::npos);
  }
}

// A commanded run of the synth generator's camera, poses at fps with Gaussian measurement noise.
struct CommandedRun {
  std::vector<FramePoseRow> poses;
  std::vector<CommandRow> commands;
};

CommandedRun MakeRun(std::uint32_t seed, double duration_s, double noise_deg, double noise_focal_rel) {
  CommandedMoveOptions law;
  CommandedRun run;
  run.commands = MakeCommandSchedule(law, duration_s, seed);
  const CommandedMotion motion(law, run.commands);
  std::mt19937 rng(seed + 100);
  std::normal_distribution<double> n(0.0, 1.0);
  const double fps = 25.0;
  for (int i = 0; i < static_cast<int>(duration_s * fps); ++i) {
    const TimedPose p = motion.At(i / fps);
    run.poses.push_back({i, p.t_s, p.pan_deg + noise_deg * n(rng), p.tilt_deg + noise_deg * n(rng),
                         p.focal_px * (1.0 + noise_focal_rel * n(rng)), 50, PoseStatus::kTracked});
  }
  return run;
}

TEST(MotionFit, RecoversTheGeneratorsLawFromNoiseFreePoses) {
  const CommandedRun run = MakeRun(3, 40.0, 0.0, 0.0);
  const MotionFitReport report = FitMotionModel(run.poses, run.commands, MotionFitOptions{});
  ASSERT_TRUE(report.success);
  const CommandedMoveOptions law;
  EXPECT_NEAR(report.params.pan.latency_s, law.latency_s, 2e-3);
  EXPECT_NEAR(report.params.pan.max_speed, law.pan_max_speed_deg_s, 0.01 * law.pan_max_speed_deg_s);
  EXPECT_NEAR(report.params.pan.accel, law.pan_accel_deg_s2, 0.03 * law.pan_accel_deg_s2);
  EXPECT_NEAR(report.params.pan.decel, law.pan_accel_deg_s2, 0.03 * law.pan_accel_deg_s2);
  EXPECT_NEAR(report.params.tilt.max_speed, law.tilt_max_speed_deg_s, 0.01 * law.tilt_max_speed_deg_s);
  EXPECT_EQ(report.params.zoom_space, ZoomSpace::kLogFocal); // the generator zooms in ln f
  EXPECT_NEAR(report.params.zoom.max_speed, law.zoom_max_speed_log_s, 0.02 * law.zoom_max_speed_log_s);
  EXPECT_LT(report.fit_error.pan_mean_deg, 0.01);
  EXPECT_LT(report.fit_error.focal_mean_pct, 0.05);
}

TEST(MotionFit, FittedOnOneRunPredictsAnotherBetterThanConstantVelocity) {
  // Tracker-like measurement noise on both runs.
  const CommandedRun calibration = MakeRun(11, 60.0, 0.003, 0.0003);
  const CommandedRun test_run = MakeRun(12, 40.0, 0.003, 0.0003);
  const MotionFitReport fit = FitMotionModel(calibration.poses, calibration.commands, MotionFitOptions{});
  ASSERT_TRUE(fit.success);
  const MotionModel model(fit.params, test_run.commands);
  std::vector<std::pair<std::string, PredictionErrorStats>> rows = {
      {"fit residual (calibration run)", fit.fit_error}};
  for (int horizon : {1, 5, 12}) {
    const PredictionErrorStats m = EvaluatePrediction(test_run.poses, &model, horizon);
    const PredictionErrorStats cv = EvaluatePrediction(test_run.poses, nullptr, horizon);
    rows.push_back({"motion model, " + std::to_string(horizon) + " frame(s) ahead", m});
    rows.push_back({"constant velocity, " + std::to_string(horizon) + " frame(s)", cv});
    EXPECT_LT(m.pan_mean_deg, cv.pan_mean_deg) << horizon;
    EXPECT_LT(m.tilt_mean_deg, cv.tilt_mean_deg) << horizon;
    EXPECT_LT(m.focal_mean_pct, cv.focal_mean_pct) << horizon;
  }
  std::printf("%s", FormatTableI(rows).c_str());
}

} // namespace
} // namespace ptzmr
