// Fitting the motion model (motion_model.h) of one camera by least squares from a calibration run —
// the poses the tracker measured and the commands sent — and its prediction error in the form of the
// seed paper's Table I (mean ± std of the pan, tilt and focal errors).
//
// Residuals: each pose i is predicted from an anchor pose j ≤ i — the last pose at or before the
// latest command preceding it (so every residual integrates one whole acceleration/cruise/decel
// profile, which fixes the gain and the rates), but at most max_horizon_s back. Each axis is an
// independent 4-parameter problem (latency, max speed, accel, decel), solved with Ceres'
// Levenberg–Marquardt (numeric derivatives: the profile is piecewise in the latency) from a few
// starts; zoom is fitted in ln f and in f and the better one (relative focal error) is kept.
#pragma once

#include "ptzmr/io/dataset.h"
#include "ptzmr/tracking/motion_model.h"

#include <string>
#include <vector>

namespace ptzmr {

struct MotionFitOptions {
  double max_horizon_s = 4.0;       // longest anchor-to-pose prediction in the fit
  bool use_predicted_poses = false; // also fit on poses not `tracked`
  int max_iterations = 100;

  void Check() const; // throws Error
};

// Errors of predictions (mean ± std of |error|): pan, tilt in degrees, focal relative in percent.
struct PredictionErrorStats {
  int count = 0;
  double pan_mean_deg = 0, pan_std_deg = 0;
  double tilt_mean_deg = 0, tilt_std_deg = 0;
  double focal_mean_pct = 0, focal_std_pct = 0;
};

struct MotionFitReport {
  bool success = false;
  MotionModelParams params;
  bool pan_fitted = false, tilt_fitted = false, zoom_fitted = false; // axis commanded in the run
  double zoom_rms_log = 0, zoom_rms_linear = 0; // relative focal RMS of the two zoom spaces
  PredictionErrorStats fit_error;               // the fit's own residuals (anchored as above)
  int num_poses = 0, num_commands = 0;
};

MotionFitReport FitMotionModel(const std::vector<FramePoseRow>& poses,
                               const std::vector<CommandRow>& commands, const MotionFitOptions& options,
                               const MotionModelParams& initial = {});

// Prediction error over a run, predicting every pose i from pose i − horizon_frames:
// with the motion model (model != nullptr) or with constant velocity from poses i − horizon − 1 and
// i − horizon (model == nullptr). Only `tracked` poses are used as anchors and targets.
PredictionErrorStats EvaluatePrediction(const std::vector<FramePoseRow>& poses, const MotionModel* model,
                                        int horizon_frames);

// Table I layout: a header and one line per row label, "pan [deg]  tilt [deg]  focal [%]",
// each "mean ± std".
std::string FormatTableI(const std::vector<std::pair<std::string, PredictionErrorStats>>& rows);

} // namespace ptzmr
