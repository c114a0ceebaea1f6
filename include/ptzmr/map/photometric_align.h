// Direct photometric registration of a view that SIFT could not pose (sky over a thin ridge, a few
// tree tops): the view's (pan, tilt, focal) against views already posed, by Gauss–Newton on the
// pixel intensities (Lucas & Kanade 1981; forward-additive form of Baker & Matthews 2004, §3.1),
// coarse to fine, as Szeliski's "Image alignment and stitching" §3 does for rotational panoramas.
//
// Model: a target pixel x at pose p = (pan, tilt, ln f) looks along ray(x; p) = R(p) K_f⁻¹ x; posed
// view j (rotation R_j, focal f_j) sees that ray at w_j(x; p) = π(K_j R_jᵀ ray). The residual of x in
// view j is
//     e_j(x) = g_j · I_j(w_j(x; p)) + o_j − T(x)
// with a gain g_j and offset o_j per reference (exposure), minimised over p and all (g_j, o_j) with
// Huber weights (scale from the residuals' MAD). Jacobian of e_j: (g_j ∇I_j · ∂w_j/∂p, I_j, 1).
//
// Acceptance (a wrong pose is worse than a view left out):
//   - every level converged (step below convergence_px) and the target overlaps the posed views;
//   - the aligned images correlate (normalised cross-correlation over the overlap);
//   - the target's own texture fixes all three parameters: the information matrix
//     Λ = Σ (∇T · ∂x/∂p)(∇T · ∂x/∂p)ᵀ in pixel units (∂x/∂p: how a fixed ray's pixel moves with
//     the target pose), less the share the target's own sensor noise gives (noise from Immerkær's
//     estimator through the same filters), is well conditioned (isotropy λmin/λmax) and its
//     predicted standard deviations σ²Λ⁻¹ are small — a white wall or a pure gradient sky fails here;
//   - starts a few pixels apart converge to the same pose (noise gradients look like information to
//     Λ but do not attract the solution).
//
// Focal prior (FocalPrior): a mapping sweep is taken at one zoom, so the posed views around the target
// tell its focal length far better than its own reading (3 % noise). A view whose texture is a band
// along one edge fixes ln f only weakly, and that error leaks into tilt and pan through the
// off-diagonal of Λ. The Gaussian term (ln f − μ)²/(2σ²) is added to the Gauss–Newton cost (scaled
// by the residual variance like the data term, i.e. noise²/σ² on the ln f diagonal of the normal
// equations) and, in pixel units, noise²/(σ·W/2)² to the ln f diagonal of Λ before its isotropy and
// predicted σ are judged: the prior fixes focal, never pan or tilt, so a gradient sky still fails.
#pragma once

#include "ptzmr/geometry/camera.h"
#include "ptzmr/map/view_graph.h"

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace ptzmr {

struct PhotometricAlignOptions {
  int min_level_width = 40;   // coarsest pyramid level at least this wide
  int max_iterations = 30;    // Gauss–Newton steps per level
  double blur_sigma_px = 1.0; // Gaussian smoothing of the finest level (noise in the gradients)
  // Pixels this close to an image edge (of every level, target and references) are not used: there
  // the blur and pyrDown see a mirrored border, not the scene the other view shows.
  int border_px = 3;
  double convergence_px = 0.002;     // step (pixels of the level) below which a level has converged
  double max_step_px = 2.0;          // steps are clamped to this (pixels of the level)
  double huber_k = 1.345;            // Huber threshold in robust standard deviations
  double min_noise_level = 1.0;      // floor of the robust residual scale, grey levels
  int max_references = 4;            // nearest posed views by optical axis
  double min_overlap = 0.2;          // fraction of the target's pixels seen by a posed view
  double min_correlation = 0.8;      // NCC of target and aligned references over the overlap
  double min_isotropy = 0.002;       // λmin/λmax of the 3×3 information (pixel units; cond ≤ 500)
  double max_std_px = 0.05;          // predicted σ of every parameter (pixels at the image edge)
  double start_offset_px = 2.0;      // the extra starts: prior ± this in pan and tilt
  double max_start_spread_px = 0.05; // the starts' final poses agree within this
  int num_threads = 0;               // PoseLeftOutViews: views aligned in parallel; 0 = hardware concurrency
  // PoseLeftOutViews: a focal prior from the reference views (see FocalPrior) when the target's focal
  // reading agrees with theirs within focal_agreement × the readings' noise (the robust spread of
  // ln(reading / estimate) over the feature-posed views, floored at min_reading_noise); σ of the
  // prior: the references' spread of ln focal (MAD), floored at min_focal_prior_sigma.
  bool focal_prior = true;
  double focal_agreement = 3.0;
  double min_reading_noise = 0.002;    // relative
  double min_focal_prior_sigma = 5e-4; // relative (0.05 %)

  void Check() const; // throws Error
};

// A Gaussian prior on the target's ln focal (inactive by default).
struct FocalPrior {
  bool active = false;
  double focal_px = 0.0; // centre (exp of μ)
  double sigma = 0.0;    // σ of ln focal (relative)
};

// A posed view: the grey image (CV_8U, CV_32F, or CV_32FC3 of RefinementImage whose channel 0 is
// the grey value) and its pose, in the intrinsics' pixels.
struct PhotometricReference {
  cv::Mat image;
  PtzPose pose;
};

struct PhotometricAlignResult {
  bool success = false;
  PtzPose pose;       // the aligned pose (also when not accepted: the last estimate)
  std::string reason; // why it was not accepted (empty on success)
  int iterations = 0; // Gauss–Newton steps over all levels of the first start
  double overlap = 0.0;
  double correlation = 0.0;
  double noise_level = 0.0;                              // robust residual scale, grey levels
  double image_noise = 0.0;                              // the target's sensor noise estimate, grey levels
  Eigen::Matrix3d information = Eigen::Matrix3d::Zero(); // Λ in pixel units (pan, tilt, focal), noise removed
  double isotropy = 0.0;
  Eigen::Vector3d std_px = Eigen::Vector3d::Zero(); // predicted σ of pan, tilt, focal in pixels
  double start_spread_px = 0.0;
  bool focal_prior_used = false; // the FocalPrior was active (its share is in `information`)
};

// Aligns `target` (same image types as references) starting from `prior`. The intrinsics must have
// no lens distortion (the homographies are then the model; otherwise returns success = false).
// Never throws on image content; throws Error on bad options or empty images.
PhotometricAlignResult AlignPhotometric(const cv::Mat& target, const PtzPose& prior,
                                        const std::vector<PhotometricReference>& references,
                                        const CameraIntrinsics& intrinsics,
                                        const PhotometricAlignOptions& options,
                                        const FocalPrior& focal_prior = {});

// --- The warp and its analytic Jacobians (public for the tests) ---
// Parameters are (pan_rad, tilt_rad, ln focal_px) of the target.

// Pixel of `reference` that sees the ray of target pixel `target_pixel`, and d(pixel)/d(target
// params) (2×3). False when the ray is behind the reference camera.
bool WarpToReference(const Eigen::Vector2d& target_pixel, const PtzPose& target, const PtzPose& reference,
                     const CameraIntrinsics& intrinsics, Eigen::Vector2d* reference_pixel,
                     Eigen::Matrix<double, 2, 3>* d_target);

// Pixel of the target that sees `ray_in_mount`, and d(pixel)/d(target params) (2×3): how the image
// of a fixed scene direction moves with the target's pose. False behind the camera.
bool PixelOfRay(const Eigen::Vector3d& ray_in_mount, const PtzPose& target,
                const CameraIntrinsics& intrinsics, Eigen::Vector2d* pixel,
                Eigen::Matrix<double, 2, 3>* d_target);

// --- In the map builder ---

struct PhotometricPosingReport {
  int attempted = 0;                    // left-out views with pan and tilt readings
  int posed = 0;                        // of which posed photometrically
  int with_focal_prior = 0;             // of the posed, aligned with a focal prior
  std::vector<std::string> posed_views; // their names
  std::vector<std::string> notes;       // per posed view: references, predicted sigma, correlation, ...
  double seconds = 0.0;
};

// Every view that EstimateViewPoses left out and that has pan and tilt readings (focal: its reading,
// else the median of the posed views) is aligned against the posed views (their images: views[i].image,
// RefinementImage()s) near its reading — the feature-posed ones only, photometrically posed ones only
// where no feature-posed view overlaps (chained alignments add their errors up) — with a focal prior
// from those references where its focal reading agrees with theirs (options.focal_prior), in passes until no
// more views are posed (the views of a pass in parallel; a view posed in one pass is a reference in the
// next). Posed views become kept in `poses` (pose, initial pose = the reading) and leave poses->dropped; the
// others keep their reason with the alignment's appended. Does nothing with lens distortion.
PhotometricPosingReport PoseLeftOutViews(const std::vector<ViewFeatures>& views,
                                         const CameraIntrinsics& intrinsics,
                                         const PhotometricAlignOptions& options, ViewPosesReport* poses);

} // namespace ptzmr
