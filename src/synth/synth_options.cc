// Validation of the synthesis options (dataset_synth.h) and the background grid.
#include "ptzmr/geometry/angles.h"
#include "ptzmr/synth/dataset_synth.h"
#include "ptzmr/util/error.h"

#include <cmath>
#include <cstdio>
#include <string>

namespace ptzmr {
namespace {

bool Finite(std::initializer_list<double> values) {
  for (double v : values)
    if (!std::isfinite(v))
      return false;
  return true;
}

void CheckSize(int width, int height, const std::string& what) {
  Require(width >= 16 && height >= 16 && width <= 16384 && height <= 16384,
          what + " size must be between 16 and 16384 pixels");
}

} // namespace

void OccluderOptions::Check() const {
  Require(people_per_frame >= 0 && cars_per_frame >= 0 && live_people >= 0 && live_cars >= 0 &&
              people_per_frame + cars_per_frame <= 100 && live_people + live_cars <= 100,
          "occluder counts must be between 0 and 100");
  Require(Finite({ground_height_m, min_distance_m, max_distance_m}) && ground_height_m > 0.0 &&
              min_distance_m > 0.0 && max_distance_m > min_distance_m,
          "occluders need a positive camera height and 0 < min distance < max distance");
}

void BackgroundOptions::Check() const {
  Require(Finite({pan_min_deg, pan_max_deg, tilt_min_deg, tilt_max_deg, focal_px, overlap, pan_noise_deg,
                  tilt_noise_deg, focal_noise_rel, empty_reading_fraction}),
          "background options must be finite numbers");
  Require(pan_max_deg > pan_min_deg && pan_max_deg - pan_min_deg <= 720.0,
          "background pan range is empty or too wide");
  Require(tilt_min_deg >= -90.0 && tilt_max_deg <= 90.0 && tilt_max_deg > tilt_min_deg,
          "background tilt range must lie in [-90, 90] degrees and not be empty");
  Require(focal_px > 0.0, "background focal length must be positive");
  CheckSize(width, height, "background view");
  Require(overlap >= 0.0 && overlap <= 0.9, "background overlap must be between 0 and 0.9");
  Require(frames_per_view >= 1 && frames_per_view <= 100, "frames per view must be between 1 and 100");
  Require(pan_noise_deg >= 0.0 && tilt_noise_deg >= 0.0 && focal_noise_rel >= 0.0 && focal_noise_rel < 0.3,
          "reading noise must be non-negative (focal noise below 0.3)");
  Require(empty_reading_fraction >= 0.0 && empty_reading_fraction <= 1.0,
          "empty reading fraction must be in [0, 1]");
  Require(jpeg_quality >= 1 && jpeg_quality <= 100, "JPEG quality must be 1..100");
}

void CommandedMoveOptions::Check() const {
  Require(Finite({latency_s,         pan_max_speed_deg_s,  pan_accel_deg_s2,  tilt_max_speed_deg_s,
                  tilt_accel_deg_s2, zoom_max_speed_log_s, zoom_accel_log_s2, start_pan_deg,
                  start_tilt_deg,    start_focal_px,       pan_min_deg,       pan_max_deg,
                  tilt_min_deg,      tilt_max_deg,         focal_min_px,      focal_max_px,
                  move_min_s,        move_max_s,           pause_min_s,       pause_max_s}),
          "commanded-move options must be finite numbers");
  Require(latency_s >= 0.0, "command latency must not be negative");
  Require(pan_max_speed_deg_s > 0.0 && tilt_max_speed_deg_s > 0.0 && zoom_max_speed_log_s > 0.0,
          "maximum speeds must be positive");
  Require(pan_accel_deg_s2 > 0.0 && tilt_accel_deg_s2 > 0.0 && zoom_accel_log_s2 > 0.0,
          "accelerations must be positive");
  Require(pan_max_deg > pan_min_deg && tilt_max_deg > tilt_min_deg && tilt_min_deg > -90.0 &&
              tilt_max_deg < 90.0,
          "the commanded pan/tilt box is empty or beyond ±90° tilt");
  Require(focal_min_px > 0.0 && focal_max_px > focal_min_px, "the commanded focal range is empty");
  Require(start_tilt_deg >= tilt_min_deg && start_tilt_deg <= tilt_max_deg &&
              start_focal_px >= focal_min_px && start_focal_px <= focal_max_px &&
              start_pan_deg >= pan_min_deg && start_pan_deg <= pan_max_deg,
          "the commanded start pose must lie inside the box");
  Require(move_min_s > 0.0 && move_max_s >= move_min_s && pause_min_s > 0.0 && pause_max_s >= pause_min_s,
          "move and pause durations must be positive ranges");
}

void LiveOptions::Check() const {
  CheckSize(width, height, "live frame");
  Require(std::isfinite(fps) && fps > 0.0 && fps <= 1000.0, "live fps must be in (0, 1000]");
  Require(frames >= 0 && frames <= 1000000, "live frame count must be between 0 and 1000000");
  Require(!trajectory_csv.empty() || frames >= 1, "commanded moves need at least one frame");
  Require(std::isfinite(trajectory_fps) && trajectory_fps > 0.0, "trajectory fps must be positive");
  Require(trajectory_width > 0, "trajectory width must be positive");
  Require(video_quality >= 1 && video_quality <= 100, "video quality must be 1..100");
  if (trajectory_csv.empty())
    commanded.Check();
}

void RealismOptions::Check() const {
  Require(std::isfinite(exposure_s) && exposure_s >= 0.0 && exposure_s <= 1.0,
          "exposure must be in [0, 1] s");
  Require(max_subframes >= 1 && max_subframes <= 64, "max sub-frames must be 1..64");
  Require(Finite({read_noise, shot_noise, gain_drift}) && read_noise >= 0.0 && shot_noise >= 0.0 &&
              gain_drift >= 0.0 && gain_drift < 0.5,
          "noise must be non-negative and gain drift below 0.5");
  const LensDistortion& d = distortion;
  Require(Finite({d.k1, d.k2, d.p1, d.p2, d.k3}), "distortion coefficients must be finite");
  Require(supersample >= 0 && supersample <= 32, "supersample must be 0 (automatic) or 1..32");
}

void SynthOptions::Check() const {
  Require(make_background || make_live, "nothing to make: both background and live are off");
  if (make_background)
    background.Check();
  if (make_live)
    live.Check();
  occluders.Check();
  realism.Check();
}

std::vector<GridView> BackgroundGrid(const BackgroundOptions& o) {
  o.Check();
  const double hfov = RadToDeg(2.0 * std::atan(0.5 * o.width / o.focal_px));
  const double vfov = RadToDeg(2.0 * std::atan(0.5 * o.height / o.focal_px));
  // Centres evenly spaced so neighbours are at most (1 − overlap) · fov apart and the outer edges
  // reach the range's ends (one view in the middle if the range is narrower than a view).
  const auto centres = [](double lo, double hi, double fov, double step, bool wrap) {
    std::vector<double> out;
    if (wrap) {
      const int n = std::max(1, static_cast<int>(std::ceil(360.0 / step - 1e-9)));
      for (int i = 0; i < n; ++i)
        out.push_back(WrapDeg(lo + (i + 0.5) * 360.0 / n));
      return out;
    }
    const double span = hi - lo - fov;
    if (span <= 0.0)
      return std::vector<double>{0.5 * (lo + hi)};
    const int n = static_cast<int>(std::ceil(span / step - 1e-9)) + 1;
    for (int i = 0; i < n; ++i)
      out.push_back(lo + 0.5 * fov + span * i / (n - 1));
    return out;
  };
  const double step = 1.0 - o.overlap;
  std::vector<double> tilts = centres(o.tilt_min_deg, o.tilt_max_deg, vfov, step * vfov, false);
  std::reverse(tilts.begin(), tilts.end()); // top row first
  const bool wrap = o.pan_max_deg - o.pan_min_deg >= 360.0 - 1e-9;
  std::vector<GridView> views;
  for (double tilt : tilts) {
    // A view's pan extent widens by 1 / cos(tilt) away from the horizon; use the edge nearest it.
    const double nearest_deg = std::max(0.0, std::abs(tilt) - 0.5 * vfov);
    const double widen = 1.0 / std::max(std::cos(DegToRad(nearest_deg)), 0.05);
    const double pan_step = std::min(step * hfov * widen, 360.0);
    for (double pan : centres(o.pan_min_deg, o.pan_max_deg, hfov, pan_step, wrap)) {
      char name[16];
      std::snprintf(name, sizeof(name), "v%03d", static_cast<int>(views.size()));
      views.push_back({name, WrapDeg(pan), tilt, o.focal_px});
    }
  }
  return views;
}

} // namespace ptzmr
