#include "ptzmr/tracking/motion_fit.h"

#include "ptzmr/geometry/angles.h"
#include "ptzmr/util/error.h"

#include <algorithm>
#include <ceres/ceres.h>
#include <cmath>
#include <cstdio>
#include <limits>

namespace ptzmr {
namespace {

// One axis' data: observed positions (unwrapped), their times and anchors, and the commands.
struct AxisData {
  std::vector<double> t, y;
  std::vector<int> anchor;
  std::vector<double> command_t, command_u;
};

struct AxisCost {
  const AxisData* data;
  bool operator()(double const* const* parameters, double* residuals) const {
    const double* p = parameters[0];
    const AxisMotionParams params{p[0], p[1], p[2], p[3]};
    const AxisProfile profile(params, data->command_t, data->command_u);
    for (std::size_t i = 0; i < data->t.size(); ++i) {
      const std::size_t a = static_cast<std::size_t>(data->anchor[i]);
      const double predicted = profile.Position(data->t[i]) - profile.Position(data->t[a]);
      residuals[i] = (data->y[i] - data->y[a]) - predicted;
    }
    return true;
  }
};

double Cost(const AxisData& data, const AxisMotionParams& params) {
  std::vector<double> r(data.t.size());
  const double p[4] = {params.latency_s, params.max_speed, params.accel, params.decel};
  const double* blocks[1] = {p};
  AxisCost{&data}(blocks, r.data());
  double sum = 0;
  for (double v : r)
    sum += v * v;
  return sum;
}

// Least-squares max speed for a given latency with instant acceleration (a starting point).
double InitialSpeed(const AxisData& data, double latency_s) {
  const AxisProfile unit({latency_s, 1.0, 1e6, 1e6}, data.command_t, data.command_u);
  double num = 0, den = 0;
  for (std::size_t i = 0; i < data.t.size(); ++i) {
    const std::size_t a = static_cast<std::size_t>(data.anchor[i]);
    const double integral = unit.Position(data.t[i]) - unit.Position(data.t[a]);
    num += integral * (data.y[i] - data.y[a]);
    den += integral * integral;
  }
  return den > 0 ? std::max(num / den, 1e-6) : 1.0;
}

AxisMotionParams FitAxis(const AxisData& data, const AxisMotionParams& initial, int max_iterations) {
  AxisMotionParams best = initial;
  double best_cost = Cost(data, initial);
  for (double latency : {0.0, 0.15, 0.4}) {
    for (double ramp_s : {0.1, 0.5}) {
      const double speed = InitialSpeed(data, latency);
      double p[4] = {latency, speed, speed / ramp_s, speed / ramp_s};
      ceres::Problem problem;
      auto* cost = new ceres::DynamicNumericDiffCostFunction<AxisCost, ceres::CENTRAL>(new AxisCost{&data});
      cost->AddParameterBlock(4);
      cost->SetNumResiduals(static_cast<int>(data.t.size()));
      problem.AddResidualBlock(cost, nullptr, p);
      problem.SetParameterLowerBound(p, 0, 0.0);
      problem.SetParameterUpperBound(p, 0, 5.0);
      problem.SetParameterLowerBound(p, 1, 0.0);
      problem.SetParameterLowerBound(p, 2, 1e-3 * std::max(speed, 1e-6));
      problem.SetParameterLowerBound(p, 3, 1e-3 * std::max(speed, 1e-6));
      ceres::Solver::Options options;
      options.linear_solver_type = ceres::DENSE_QR;
      options.max_num_iterations = max_iterations;
      options.logging_type = ceres::SILENT;
      options.num_threads = 1;
      ceres::Solver::Summary summary;
      ceres::Solve(options, &problem, &summary);
      const AxisMotionParams fitted{p[0], p[1], p[2], p[3]};
      const double c = Cost(data, fitted);
      if (std::isfinite(c) && c < best_cost) {
        best_cost = c;
        best = fitted;
      }
    }
  }
  return best;
}

struct Accumulator {
  double sum = 0, sum2 = 0;
  void Add(double v) {
    sum += v;
    sum2 += v * v;
  }
  void Finish(int n, double* mean, double* stddev) const {
    if (n == 0)
      return;
    *mean = sum / n;
    *stddev = std::sqrt(std::max(0.0, sum2 / n - *mean * *mean));
  }
};

struct ErrorAccumulator {
  Accumulator pan, tilt, focal;
  int n = 0;
  void Add(const PtzPose& predicted, const FramePoseRow& truth) {
    pan.Add(std::abs(WrapDeg(predicted.pan_deg() - truth.pan_deg)));
    tilt.Add(std::abs(predicted.tilt_deg() - truth.tilt_deg));
    focal.Add(100.0 * std::abs(predicted.focal_px - truth.focal_px) / truth.focal_px);
    ++n;
  }
  PredictionErrorStats Stats() const {
    PredictionErrorStats s;
    s.count = n;
    pan.Finish(n, &s.pan_mean_deg, &s.pan_std_deg);
    tilt.Finish(n, &s.tilt_mean_deg, &s.tilt_std_deg);
    focal.Finish(n, &s.focal_mean_pct, &s.focal_std_pct);
    return s;
  }
};

PtzPose PoseOf(const FramePoseRow& r) {
  return PtzPose::FromDegrees(r.pan_deg, r.tilt_deg, r.focal_px);
}

} // namespace

void MotionFitOptions::Check() const {
  Require(max_horizon_s > 0, "motion fit: max horizon must be positive");
  Require(max_iterations > 0, "motion fit: max iterations must be positive");
}

MotionFitReport FitMotionModel(const std::vector<FramePoseRow>& all_poses,
                               const std::vector<CommandRow>& commands, const MotionFitOptions& options,
                               const MotionModelParams& initial) {
  options.Check();
  initial.Check();
  MotionFitReport report;
  report.params = initial;
  std::vector<FramePoseRow> poses;
  for (const FramePoseRow& r : all_poses) {
    if (r.status == PoseStatus::kTracked || options.use_predicted_poses)
      poses.push_back(r);
  }
  std::stable_sort(poses.begin(), poses.end(), [](const auto& a, const auto& b) { return a.t_s < b.t_s; });
  std::vector<CommandRow> sorted = commands;
  std::stable_sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a.t_s < b.t_s; });
  report.num_poses = static_cast<int>(poses.size());
  report.num_commands = static_cast<int>(sorted.size());
  Require(poses.size() >= 10,
          "motion fit: need at least 10 tracked poses, got " + std::to_string(poses.size()));
  Require(!sorted.empty(), "motion fit: no commands");

  // Anchors: the last pose at or before the latest command before pose i, at most max_horizon_s back.
  AxisData base;
  std::size_t c = 0;
  int anchor = 0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    while (c < sorted.size() && sorted[c].t_s <= poses[i].t_s) {
      // The latest pose at or before this command.
      int j = static_cast<int>(i);
      while (j > 0 && poses[static_cast<std::size_t>(j)].t_s > sorted[c].t_s)
        --j;
      anchor = j;
      ++c;
    }
    while (poses[i].t_s - poses[static_cast<std::size_t>(anchor)].t_s > options.max_horizon_s)
      ++anchor;
    base.t.push_back(poses[i].t_s);
    base.anchor.push_back(anchor);
  }
  for (const CommandRow& cmd : sorted)
    base.command_t.push_back(cmd.t_s);

  AxisData pan = base, tilt = base, zoom_log = base, zoom_lin = base;
  double unwrap = 0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    if (i > 0)
      unwrap += WrapDeg(poses[i].pan_deg - poses[i - 1].pan_deg) - (poses[i].pan_deg - poses[i - 1].pan_deg);
    pan.y.push_back(poses[i].pan_deg + unwrap);
    tilt.y.push_back(poses[i].tilt_deg);
    zoom_log.y.push_back(std::log(poses[i].focal_px));
    zoom_lin.y.push_back(poses[i].focal_px);
  }
  bool moves[3] = {false, false, false};
  for (const CommandRow& cmd : sorted) {
    pan.command_u.push_back(cmd.pan_speed);
    tilt.command_u.push_back(cmd.tilt_speed);
    zoom_log.command_u.push_back(cmd.zoom_speed);
    moves[0] |= cmd.pan_speed != 0;
    moves[1] |= cmd.tilt_speed != 0;
    moves[2] |= cmd.zoom_speed != 0;
  }
  zoom_lin.command_u = zoom_log.command_u;

  MotionModelParams& p = report.params;
  if (moves[0])
    p.pan = FitAxis(pan, initial.pan, options.max_iterations);
  if (moves[1])
    p.tilt = FitAxis(tilt, initial.tilt, options.max_iterations);
  report.pan_fitted = moves[0];
  report.tilt_fitted = moves[1];
  report.zoom_fitted = moves[2];
  if (moves[2]) {
    MotionModelParams linear_start = initial;
    const double f_mean = std::exp(zoom_log.y[zoom_log.y.size() / 2]);
    linear_start.zoom = {initial.zoom.latency_s, initial.zoom.max_speed * f_mean, initial.zoom.accel * f_mean,
                         initial.zoom.decel * f_mean};
    const AxisMotionParams log_fit = FitAxis(zoom_log, initial.zoom, options.max_iterations);
    const AxisMotionParams lin_fit = FitAxis(zoom_lin, linear_start.zoom, options.max_iterations);
    // Compare the two spaces by relative focal error.
    const AxisProfile log_profile(log_fit, zoom_log.command_t, zoom_log.command_u);
    const AxisProfile lin_profile(lin_fit, zoom_lin.command_t, zoom_lin.command_u);
    double sum_log = 0, sum_lin = 0;
    for (std::size_t i = 0; i < poses.size(); ++i) {
      const std::size_t a = static_cast<std::size_t>(base.anchor[i]);
      const double f = zoom_lin.y[i], fa = zoom_lin.y[a];
      const double f_log = fa * std::exp(log_profile.Position(base.t[i]) - log_profile.Position(base.t[a]));
      const double f_lin = fa + lin_profile.Position(base.t[i]) - lin_profile.Position(base.t[a]);
      sum_log += std::pow((f_log - f) / f, 2);
      sum_lin += std::pow((f_lin - f) / f, 2);
    }
    const double n = static_cast<double>(poses.size());
    report.zoom_rms_log = std::sqrt(sum_log / n);
    report.zoom_rms_linear = std::sqrt(sum_lin / n);
    p.zoom_space = report.zoom_rms_log <= report.zoom_rms_linear ? ZoomSpace::kLogFocal : ZoomSpace::kFocal;
    p.zoom = p.zoom_space == ZoomSpace::kLogFocal ? log_fit : lin_fit;
  }

  // The fit's residuals in Table I form.
  const MotionModel model(p, sorted);
  ErrorAccumulator acc;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const std::size_t a = static_cast<std::size_t>(base.anchor[i]);
    acc.Add(model.Predict(PoseOf(poses[a]), poses[a].t_s, poses[i].t_s), poses[i]);
  }
  report.fit_error = acc.Stats();
  report.success = true;
  return report;
}

PredictionErrorStats EvaluatePrediction(const std::vector<FramePoseRow>& poses, const MotionModel* model,
                                        int horizon_frames) {
  ErrorAccumulator acc;
  const std::size_t h = static_cast<std::size_t>(std::max(horizon_frames, 1));
  for (std::size_t i = h + 1; i < poses.size(); ++i) {
    const FramePoseRow& target = poses[i];
    const FramePoseRow& b = poses[i - h];
    const FramePoseRow& a = poses[i - h - 1];
    if (target.status != PoseStatus::kTracked || b.status != PoseStatus::kTracked ||
        a.status != PoseStatus::kTracked) {
      continue;
    }
    const PtzPose predicted = model != nullptr
                                  ? model->Predict(PoseOf(b), b.t_s, target.t_s)
                                  : PredictConstantVelocity(PoseOf(a), a.t_s, PoseOf(b), b.t_s, target.t_s);
    acc.Add(predicted, target);
  }
  return acc.Stats();
}

std::string FormatTableI(const std::vector<std::pair<std::string, PredictionErrorStats>>& rows) {
  std::string out;
  char line[256];
  std::snprintf(line, sizeof(line), "%-34s %20s %20s %20s %6s\n", "prediction error (mean ± std)",
                "pan [deg]", "tilt [deg]", "focal [%]", "n");
  out += line;
  for (const auto& [label, s] : rows) {
    char pan[64], tilt[64], focal[64];
    std::snprintf(pan, sizeof(pan), "%.4f ± %.4f", s.pan_mean_deg, s.pan_std_deg);
    std::snprintf(tilt, sizeof(tilt), "%.4f ± %.4f", s.tilt_mean_deg, s.tilt_std_deg);
    std::snprintf(focal, sizeof(focal), "%.4f ± %.4f", s.focal_mean_pct, s.focal_std_pct);
    // "±" is two bytes in UTF-8: pad by one more.
    std::snprintf(line, sizeof(line), "%-34s %21s %21s %21s %6d\n", label.c_str(), pan, tilt, focal, s.count);
    out += line;
  }
  return out;
}

} // namespace ptzmr
