// ptzmr motion fit --poses poses.csv --commands commands.csv --out MOTION.json
// Fits the PTZ motion model (seed paper Sec. III) of one camera from a calibration run and prints the
// fit error in the form of the paper's Table I.
#include "command.h"
#include "ptzmr/io/atomic_file.h"
#include "ptzmr/io/dataset.h"
#include "ptzmr/tracking/motion_fit.h"
#include "ptzmr/util/error.h"

#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

namespace {

struct MotionFitCliOptions {
  std::string poses, commands, out, initial;
  double max_horizon_s = 4.0;
  bool use_predicted = false;
};

nlohmann::ordered_json StatsJson(const ptzmr::PredictionErrorStats& s) {
  return {{"count", s.count},
          {"pan_mean_deg", s.pan_mean_deg},
          {"pan_std_deg", s.pan_std_deg},
          {"tilt_mean_deg", s.tilt_mean_deg},
          {"tilt_std_deg", s.tilt_std_deg},
          {"focal_mean_pct", s.focal_mean_pct},
          {"focal_std_pct", s.focal_std_pct}};
}

void RunMotionFit(const MotionFitCliOptions& o) {
  using namespace ptzmr;
  RequireReadableFile(o.poses, "poses file");
  RequireReadableFile(o.commands, "commands file");
  const std::vector<FramePoseRow> poses = ReadFramePoses(o.poses);
  const std::vector<CommandRow> commands = ReadCommands(o.commands);
  MotionFitOptions options;
  options.max_horizon_s = o.max_horizon_s;
  options.use_predicted_poses = o.use_predicted;
  const MotionModelParams initial = o.initial.empty() ? MotionModelParams{} : LoadMotionModel(o.initial);
  const MotionFitReport report = FitMotionModel(poses, commands, options, initial);
  Require(report.success, "motion fit failed");

  const MotionModel model(report.params, commands);
  const PredictionErrorStats next_frame = EvaluatePrediction(poses, &model, 1);
  const PredictionErrorStats cv = EvaluatePrediction(poses, nullptr, 1);
  nlohmann::ordered_json fit;
  fit["poses"] = o.poses;
  fit["commands"] = o.commands;
  fit["num_poses"] = report.num_poses;
  fit["num_commands"] = report.num_commands;
  fit["axes_fitted"] = {
      {"pan", report.pan_fitted}, {"tilt", report.tilt_fitted}, {"zoom", report.zoom_fitted}};
  fit["zoom_rms_rel"] = {{"log_focal", report.zoom_rms_log}, {"focal", report.zoom_rms_linear}};
  fit["error_anchored_at_commands"] = StatsJson(report.fit_error);
  fit["error_next_frame"] = StatsJson(next_frame);
  fit["error_next_frame_constant_velocity"] = StatsJson(cv);
  nlohmann::ordered_json extra;
  extra["fit"] = fit;
  SaveMotionModel(o.out, report.params, extra.dump());

  std::printf("motion model of %d poses, %d commands (zoom in %s; relative focal RMS ln f %.5f, f %.5f)\n",
              report.num_poses, report.num_commands, ZoomSpaceName(report.params.zoom_space),
              report.zoom_rms_log, report.zoom_rms_linear);
  const auto axis = [](const char* name, const AxisMotionParams& p, bool fitted, const char* unit) {
    std::printf("  %-5s latency %.3f s  max speed %.4g %s/s  accel %.4g %s/s²  decel %.4g %s/s²%s\n", name,
                p.latency_s, p.max_speed, unit, p.accel, unit, p.decel, unit,
                fitted ? "" : "  (not commanded: default)");
  };
  axis("pan", report.params.pan, report.pan_fitted, "deg");
  axis("tilt", report.params.tilt, report.tilt_fitted, "deg");
  axis("zoom", report.params.zoom, report.zoom_fitted,
       report.params.zoom_space == ZoomSpace::kLogFocal ? "ln f" : "px");
  std::printf("%s", FormatTableI({{"fit (predicted from each command)", report.fit_error},
                                  {"motion model, next frame", next_frame},
                                  {"constant velocity, next frame", cv}})
                        .c_str());
  std::printf("wrote %s\n", o.out.c_str());
}

void AddMotionCommand(CLI::App& app) {
  CLI::App* motion =
      app.add_subcommand("motion", "PTZ motion model (seed paper Sec. III): fit from a calibration run");
  motion->require_subcommand(1);
  auto opts = std::make_shared<MotionFitCliOptions>();
  CLI::App* fit = motion->add_subcommand(
      "fit",
      "Fit the per-axis latency, max speed, acceleration and deceleration by least squares from the\n"
      "poses of a commanded run (e.g. ptzmr track's poses.csv) and the commands sent; writes MOTION.json\n"
      "for `ptzmr track --motion` and prints the error like the paper's Table I");
  fit->add_option("--poses", opts->poses, "poses.csv (frame,t_s,pan_deg,tilt_deg,focal_px[,inliers,status])")
      ->required();
  fit->add_option("--commands", opts->commands, "commands.csv (t_s,pan_speed,tilt_speed,zoom_speed)")
      ->required();
  fit->add_option("--out", opts->out, "MOTION.json to write")->required();
  fit->add_option("--initial", opts->initial, "MOTION.json to start from (default: built-in values)");
  fit->add_option("--max-horizon", opts->max_horizon_s, "Longest prediction in the fit, seconds")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  fit->add_flag("--use-predicted", opts->use_predicted, "Also fit on poses whose status is not `tracked`");
  fit->callback([opts] { RunMotionFit(*opts); });
}

} // namespace

PTZMR_REGISTER_COMMAND(AddMotionCommand, 40);
