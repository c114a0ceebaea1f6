// Stage 3 of the map builder: one seamless equirectangular panorama (CONVENTIONS §2) from the
// background images of the views at their (bundle-adjusted) poses.
//
// Pipeline (as OpenCV's stitching_detailed, but with this project's exact camera model):
//  1. Size: px per radian = the largest focal length of the views (the sharpest view keeps its
//     resolution), width = 2π · that, rounded to an even number and capped by max_width; height =
//     width / 2.
//  2. Warp: for every panorama pixel of a view's footprint, ray → ProjectRayInMount (with the lens
//     distortion) → source pixel, then cv::remap. A view's footprint is its image border projected on
//     the panorama, with pan wrap and poles handled; views crossing the canvas edge are split in two.
//  3. Exposure: one gain per view by least squares on the mean intensities of overlaps with a prior
//     pulling gains to 1 (Brown & Lowe, IJCV 2007, §6, the model of OpenCV's GainCompensator, but
//     with σ_g = 1 instead of 0.1, which would leave ~10 % of an exposure step uncorrected).
//  4. Seams: at a low resolution (seam_megapix per view, at most seam_total_megapix over all views),
//     by graph cut on colour and gradient (cv::detail::GraphCutSeamFinder), Voronoi, or none; a view's
//     doubtful pixels (occluders its frames could not agree on) are left to another view that saw
//     them with confidence.
//  5. Blend: multi-band (cv::detail::MultiBandBlender, Burt & Adelson 1983), or feather.
// The work is done on the covered part of the panorama only (a canvas starting in the largest pan
// gap), each view on its own bounding box (its pieces); the result is the full sphere, alpha 0 where no
// view saw. Warps run in parallel over pieces, and the pairwise seam cuts in rounds of pairs of
// distinct pieces, each piece's pairs in OpenCV's order, so the result does not depend on the threads
// and is that of OpenCV's sequential loop.
#pragma once

#include "ptzmr/geometry/camera.h"

#include <opencv2/core.hpp>
#include <vector>

namespace ptzmr {

struct PanoramaOptions {
  enum class Seams { kNone, kVoronoi, kGraphCut };
  enum class Blend { kFeather, kMultiBand };

  // Cap on the full-sphere width (px); 0 = no cap. The result is width × width/2 BGRA.
  int max_width = 8192;
  // Exact full-sphere width (even, px) instead of the automatic one; 0 = automatic.
  int width = 0;
  bool gain_compensation = true;
  Seams seams = Seams::kGraphCut;
  Blend blend = Blend::kMultiBand;
  // Blend width as a percentage of sqrt(canvas area), from which the number of bands follows
  // (stitching_detailed's --blend_strength); 0 = no blending (hard seams).
  double blend_strength = 5.0;
  // Resolution (megapixels per view) at which gains and seams are found.
  double seam_megapix = 0.1;
  // Cap on that grid summed over all views' footprints (megapixels; 0 = none): the pairwise seam cuts
  // cost about the summed overlaps, so many views are cut on a coarser grid. 2 leaves 10 views of
  // 640x360 at seam_megapix and cuts 99 views of 320x180 at about half their resolution (4.8x less
  // time, the same fidelity to the scene: ptzmr_panorama_bench).
  double seam_total_megapix = 2.0;
  // Interpolation of the warp (cv::INTER_LINEAR, cv::INTER_CUBIC, cv::INTER_LANCZOS4).
  int interpolation = 2; // cv::INTER_CUBIC
  // Threads for the warps and seams (0 = hardware concurrency); the result does not depend on it.
  int num_threads = 0;
  // No progress bar (library and test use).
  bool quiet = true;
  // Print the seconds of each sub-stage (PanoramaTimings) on standard error when done (profiling).
  bool print_timings = false;

  void Check() const; // throws Error
};

// Wall-clock seconds of the sub-stages of ComposePanorama.
struct PanoramaTimings {
  double layout_s = 0.0;   // footprints, canvas, pieces
  double low_warp_s = 0.0; // low-resolution warps of images and doubtful masks
  double gains_s = 0.0;    // exposure compensation
  double seams_s = 0.0;    // seam domains and seam search
  double pieces_s = 0.0;   // full-resolution warps, gains, seam masks, fills outside the seams
  double feed_s = 0.0;     // blender feed
  double blend_s = 0.0;    // final blend and copy into the sphere
  double total_s = 0.0;
};

struct PanoramaReport {
  bool success = false;
  // Full sphere, CV_8UC4 BGRA, width × width/2, alpha 255 where some view saw, 0 elsewhere.
  cv::Mat panorama;
  double px_per_rad = 0.0;
  // Bounding box of the covered pixels (alpha > 0). Where the coverage crosses pan ±180° the box
  // spans the whole width.
  cv::Rect covered;
  // Exposure gain applied to each view (1 without gain compensation).
  std::vector<double> gains;
  // Views that landed on no panorama pixel (behind the canvas: should not happen for valid poses).
  std::vector<int> unused_views;
  PanoramaTimings timings;
};

// images[i] (CV_8UC1, CV_8UC3 or CV_8UC4; alpha ignored) was seen at poses[i] with the common
// intrinsics (the image size must equal intrinsics.width × height). doubtful, if not empty, has one
// CV_8U mask per image (or an empty one), 255 where the image's background is in doubt (consensus.h):
// seams keep away from those pixels where another view saw the ray with confidence. Throws Error on
// bad input (no images, sizes or counts that disagree, a focal length ≤ 0).
PanoramaReport ComposePanorama(const std::vector<cv::Mat>& images, const std::vector<PtzPose>& poses,
                               const CameraIntrinsics& intrinsics, const PanoramaOptions& options = {},
                               const std::vector<cv::Mat>& doubtful = {});

} // namespace ptzmr
