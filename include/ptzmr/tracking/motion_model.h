// The PTZ motion model of the seed paper (Sec. III, eqs. 2–5): where the camera is at time t, given
// the continuous-move commands sent to it (CONVENTIONS §3 commands.csv) and one observed pose.
//
// The printed equations are not dimensionally consistent (time seems normalised to the paper's 1 s
// test moves, and the deceleration branch of eq. 3 is garbled). What they describe, and what is
// implemented here, per axis (pan and tilt in degrees; zoom in ln focal or in focal pixels):
//   - a command of speed u ∈ [−1, 1] sent at t_k takes effect at t_k + latency_s;
//   - from then the axis velocity v moves linearly toward the target u · max_speed: at the rate
//     accel while |v| grows (eq. 2, the acceleration phase), at the rate decel while |v| shrinks or
//     changes sign (eq. 3's deceleration, also after a stop u = 0);
//   - once v reaches the target it cruises (eq. 4); the position is the exact integral of v, a
//     piecewise quadratic (eq. 5).
// So an axis has four parameters (latency, max speed, accel, decel); fit them with FitMotionModel
// (motion_fit.h). Zoom in ln f makes a constant zoom command a constant relative change of focal
// length, which optical zoom lenses driven at constant motor speed come close to; both spaces can be
// fitted and the better one kept.
#pragma once

#include "ptzmr/geometry/camera.h"
#include "ptzmr/io/dataset.h"

#include <filesystem>
#include <string>
#include <vector>

namespace ptzmr {

struct AxisMotionParams {
  double latency_s = 0.1;  // command to start of motion
  double max_speed = 30.0; // axis units per second at |u| = 1 (deg/s, or ln f/s, or px/s)
  double accel = 60.0;     // units/s² while |v| grows
  double decel = 60.0;     // units/s² while |v| shrinks

  void Check(const std::string& axis) const; // throws Error
};

enum class ZoomSpace { kLogFocal, kFocal };
const char* ZoomSpaceName(ZoomSpace space);

struct MotionModelParams {
  AxisMotionParams pan{0.1, 40.0, 80.0, 80.0};
  AxisMotionParams tilt{0.1, 20.0, 40.0, 40.0};
  AxisMotionParams zoom{0.1, 0.6, 1.5, 1.5};
  ZoomSpace zoom_space = ZoomSpace::kLogFocal;

  void Check() const; // throws Error
};

// MOTION.json: {"format": "ptzmr-motion", "version": 1, "zoom_space": "log_focal"|"focal",
// "pan": {"latency_s", "max_speed", "accel", "decel"}, "tilt": {...}, "zoom": {...}, ...}; extra
// members (fit statistics) are allowed and ignored on reading.
std::string MotionModelToJson(const MotionModelParams& params, const std::string& extra_json_members = "");
void SaveMotionModel(const std::filesystem::path& path, const MotionModelParams& params,
                     const std::string& extra_json_members = "");
MotionModelParams LoadMotionModel(const std::filesystem::path& path); // throws Error naming the file

// One axis' position over time from rest at −∞, for a command list: piecewise quadratic segments.
class AxisProfile {
public:
  AxisProfile() = default;
  // speeds[k] is the axis' command value of commands sent at times[k] (sorted ascending).
  AxisProfile(const AxisMotionParams& params, const std::vector<double>& times,
              const std::vector<double>& speeds);
  // Position (relative to the rest position before the first command) and velocity at t.
  double Position(double t_s) const;
  double Velocity(double t_s) const;
  std::size_t num_segments() const { return segments_.size(); }

private:
  struct Segment {
    double t0, x0, v0, a;
  };
  const Segment* Find(double t_s) const;
  std::vector<Segment> segments_;
};

// The model for one run: parameters and the commands sent.
class MotionModel {
public:
  MotionModel(const MotionModelParams& params, std::vector<CommandRow> commands);

  // Pose at t_s of a camera observed at `anchor` at anchor_t_s (t_s may be before anchor_t_s).
  PtzPose Predict(const PtzPose& anchor, double anchor_t_s, double t_s) const;
  // Whether any axis is commanded to move (or still moving) at t_s.
  bool Moving(double t_s) const;

  const MotionModelParams& params() const { return params_; }
  const std::vector<CommandRow>& commands() const { return commands_; }

private:
  MotionModelParams params_;
  std::vector<CommandRow> commands_;
  AxisProfile pan_, tilt_, zoom_;
};

// Constant-velocity prediction from two earlier poses (a at t_a, b at t_b, t_a < t_b): the fallback
// without commands (pan wraps; focal extrapolated in ln f; pose b if t_a == t_b).
PtzPose PredictConstantVelocity(const PtzPose& a, double t_a, const PtzPose& b, double t_b, double t_s);

} // namespace ptzmr
