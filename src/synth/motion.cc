// Live camera motion: trajectory interpolation and the commanded-move law (see dataset_synth.h).
#include "ptzmr/geometry/angles.h"
#include "ptzmr/synth/dataset_synth.h"
#include "ptzmr/util/error.h"

#include <algorithm>
#include <cmath>
#include <random>

namespace ptzmr {
namespace {

// Cubic Hermite interpolation with finite-difference (non-uniform Catmull-Rom) tangents
// m_i = (p_{i+1} − p_{i−1}) / (t_{i+1} − t_{i−1}), one-sided at the ends. Passes through every row and
// reproduces linear motion exactly.
double HermiteAt(const std::vector<double>& t, const std::vector<double>& p, double x) {
  const std::size_t n = t.size();
  if (x <= t.front())
    return p.front();
  if (x >= t.back())
    return p.back();
  const std::size_t i = static_cast<std::size_t>(std::upper_bound(t.begin(), t.end(), x) - t.begin()) - 1;
  const auto tangent = [&](std::size_t k) {
    const std::size_t lo = k == 0 ? 0 : k - 1, hi = std::min(k + 1, n - 1);
    return (p[hi] - p[lo]) / (t[hi] - t[lo]);
  };
  const double h = t[i + 1] - t[i];
  const double s = (x - t[i]) / h;
  const double s2 = s * s, s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * p[i] + (s3 - 2 * s2 + s) * h * tangent(i) + (-2 * s3 + 3 * s2) * p[i + 1] +
         (s3 - s2) * h * tangent(i + 1);
}

// One axis of the commanded-move law: velocity ramps toward the target at a constant acceleration.
struct Axis {
  double x = 0.0, v = 0.0;

  // Advances by dt with target velocity `target` and acceleration `accel` (exact integral).
  void Advance(double target, double accel, double dt) {
    if (dt <= 0.0)
      return;
    const double dv = target - v;
    const double ramp_s = std::abs(dv) / accel;
    const double a = dv >= 0.0 ? accel : -accel;
    if (dt <= ramp_s) {
      x += v * dt + 0.5 * a * dt * dt;
      v += a * dt;
    } else {
      x += v * ramp_s + 0.5 * a * ramp_s * ramp_s + target * (dt - ramp_s);
      v = target;
    }
  }
  void Clamp(double lo, double hi) {
    if (x < lo || x > hi) {
      x = std::clamp(x, lo, hi);
      v = 0.0;
    }
  }
};

} // namespace

TrajectoryInterpolator::TrajectoryInterpolator(const std::vector<TrajectoryRow>& rows, double fps,
                                               double focal_scale) {
  Require(rows.size() >= 2, "a trajectory needs at least two rows");
  Require(fps > 0.0 && focal_scale > 0.0, "trajectory fps and focal scale must be positive");
  double unwrapped = rows.front().pan_deg;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const TrajectoryRow& r = rows[i];
    Require(i == 0 || r.frame > rows[i - 1].frame, "trajectory frame numbers must increase");
    Require(std::isfinite(r.pan_deg) && std::isfinite(r.tilt_deg) && std::abs(r.tilt_deg) < 90.0 &&
                std::isfinite(r.focal_px) && r.focal_px > 0.0,
            "trajectory row for frame " + std::to_string(r.frame) + " is out of range");
    if (i > 0)
      unwrapped += WrapDeg(r.pan_deg - rows[i - 1].pan_deg);
    t_s_.push_back(static_cast<double>(r.frame - rows.front().frame) / fps);
    pan_deg_.push_back(unwrapped);
    tilt_deg_.push_back(r.tilt_deg);
    log_focal_.push_back(std::log(r.focal_px * focal_scale));
  }
}

TimedPose TrajectoryInterpolator::At(double t_s) const {
  TimedPose p;
  p.t_s = t_s;
  p.pan_deg = WrapDeg(HermiteAt(t_s_, pan_deg_, t_s));
  p.tilt_deg = HermiteAt(t_s_, tilt_deg_, t_s);
  p.focal_px = std::exp(HermiteAt(t_s_, log_focal_, t_s));
  return p;
}

double TrajectoryInterpolator::duration_s() const {
  return t_s_.back();
}

CommandedMotion::CommandedMotion(const CommandedMoveOptions& options, std::vector<CommandRow> commands)
    : options_(options), commands_(std::move(commands)) {
  options_.Check();
  std::stable_sort(commands_.begin(), commands_.end(),
                   [](const CommandRow& a, const CommandRow& b) { return a.t_s < b.t_s; });
  for (const CommandRow& c : commands_) {
    Require(std::abs(c.pan_speed) <= 1.0 && std::abs(c.tilt_speed) <= 1.0 && std::abs(c.zoom_speed) <= 1.0,
            "command speeds must lie in [-1, 1]");
  }
}

TimedPose CommandedMotion::At(double t_s) const {
  const CommandedMoveOptions& o = options_;
  Axis pan{o.start_pan_deg, 0.0}, tilt{o.start_tilt_deg, 0.0}, zoom{std::log(o.start_focal_px), 0.0};
  const double log_min = std::log(o.focal_min_px), log_max = std::log(o.focal_max_px);
  double now = 0.0;
  CommandRow active; // all zero: stopped
  const auto advance_to = [&](double t) {
    const double dt = t - now;
    if (dt <= 0.0)
      return;
    pan.Advance(active.pan_speed * o.pan_max_speed_deg_s, o.pan_accel_deg_s2, dt);
    tilt.Advance(active.tilt_speed * o.tilt_max_speed_deg_s, o.tilt_accel_deg_s2, dt);
    zoom.Advance(active.zoom_speed * o.zoom_max_speed_log_s, o.zoom_accel_log_s2, dt);
    tilt.Clamp(o.tilt_min_deg, o.tilt_max_deg);
    zoom.Clamp(log_min, log_max);
    now = t;
  };
  for (const CommandRow& c : commands_) {
    const double effect_s = c.t_s + o.latency_s;
    if (effect_s >= t_s)
      break;
    advance_to(effect_s);
    active = c;
  }
  advance_to(t_s);
  return {t_s, WrapDeg(pan.x), tilt.x, std::exp(zoom.x)};
}

std::vector<CommandRow> MakeCommandSchedule(const CommandedMoveOptions& options, double duration_s,
                                            std::uint32_t seed) {
  options.Check();
  Require(duration_s > 0.0, "the commanded sequence must last longer than 0 s");
  std::mt19937 rng(seed * 2654435761U + 17U);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const auto signed_speed = [&](double lo, double hi) {
    const double m = lo + (hi - lo) * uni(rng);
    return uni(rng) < 0.5 ? -m : m;
  };
  const auto inside = [&](const TimedPose& p) {
    const double margin = 1.0;
    return p.pan_deg >= options.pan_min_deg + margin && p.pan_deg <= options.pan_max_deg - margin &&
           p.tilt_deg >= options.tilt_min_deg + margin && p.tilt_deg <= options.tilt_max_deg - margin &&
           p.focal_px >= options.focal_min_px * 1.01 && p.focal_px <= options.focal_max_px / 1.01;
  };
  // Time after a stop until every axis is at rest.
  const double settle_s =
      options.latency_s + std::max({options.pan_max_speed_deg_s / options.pan_accel_deg_s2,
                                    options.tilt_max_speed_deg_s / options.tilt_accel_deg_s2,
                                    options.zoom_max_speed_log_s / options.zoom_accel_log_s2});
  std::vector<CommandRow> commands;
  double t = options.pause_min_s + (options.pause_max_s - options.pause_min_s) * uni(rng);
  while (t + options.move_min_s < duration_s) {
    const double move_s = options.move_min_s + (options.move_max_s - options.move_min_s) * uni(rng);
    CommandRow move{t, 0.0, 0.0, 0.0};
    if (uni(rng) < 0.8)
      move.pan_speed = signed_speed(0.25, 1.0);
    if (uni(rng) < 0.5)
      move.tilt_speed = signed_speed(0.2, 0.8);
    if (uni(rng) < 0.45 || (move.pan_speed == 0.0 && move.tilt_speed == 0.0))
      move.zoom_speed = signed_speed(0.3, 1.0);
    // Keep the pose inside the box at the end of the move and after it has settled: reverse an axis
    // that would leave, or drop it.
    const auto ends_inside = [&](const CommandRow& m) {
      std::vector<CommandRow> trial = commands;
      trial.push_back(m);
      trial.push_back({t + move_s, 0.0, 0.0, 0.0});
      const CommandedMotion motion(options, trial);
      for (double probe = t; probe <= t + move_s + settle_s + 1e-9; probe += 0.05) {
        if (!inside(motion.At(probe)))
          return false;
      }
      return true;
    };
    double* axes[3] = {&move.pan_speed, &move.tilt_speed, &move.zoom_speed};
    for (double* axis : axes) {
      if (*axis == 0.0 || ends_inside(move))
        continue;
      *axis = -*axis;
      if (!ends_inside(move))
        *axis = 0.0;
    }
    if (!ends_inside(move))
      move = {t, 0.0, 0.0, 0.0};
    if (move.pan_speed == 0.0 && move.tilt_speed == 0.0 && move.zoom_speed == 0.0) {
      t += options.pause_min_s;
      continue;
    }
    commands.push_back(move);
    commands.push_back({t + move_s, 0.0, 0.0, 0.0});
    t += move_s + options.pause_min_s + (options.pause_max_s - options.pause_min_s) * uni(rng);
  }
  return commands;
}

} // namespace ptzmr
