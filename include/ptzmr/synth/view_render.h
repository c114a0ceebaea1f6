// Rendering a PTZ camera view from an equirectangular panorama through the exact camera model
// (CONVENTIONS §1, including lens distortion) and the panorama mapping (§2).
//
// Every output pixel (x, y) is the average of s × s samples at (x − 0.5 + (i + 0.5)/s,
// y − 0.5 + (j + 0.5)/s); each sample takes the pixel's ray in the mount frame, its panorama
// position (col, row) and a bilinear lookup in float arithmetic. Bilinear lookups wrap in pan (column
// −1 is column W − 1) and continue across the poles (row −1 at column c is row 0 at column c + W/2),
// so views across pan ±180° and at the zenith or nadir have no seams.
#pragma once

#include "ptzmr/geometry/camera.h"

#include <opencv2/core.hpp>
#include <vector>

namespace ptzmr {

struct ViewRenderOptions {
  // Samples per axis per output pixel (s above). 0 = automatic: AutomaticSupersample(), enough that a
  // view whose pixels are wider than the panorama's is not aliased.
  int supersample = 0;
  // Upper bound for the automatic choice (s² samples per pixel cost s² times the time).
  int max_supersample = 6;

  void Check() const; // throws Error
};

// The automatic supersampling factor: ceil(panorama pixels per radian × the largest angle a view
// pixel spans, less 10 % slack), clamped to [1, max_supersample]. The largest span is measured on a
// grid of the view's pixels, so lens distortion counts. Angular (not panorama-column) size is used:
// near the poles an equirectangular image repeats one ray over many columns and holds no extra detail.
int AutomaticSupersample(const PtzPose& pose, const CameraIntrinsics& intrinsics,
                         const cv::Size& panorama_size, int max_supersample);

// Where each sample of a view lies in the panorama: map_x = col, map_y = row (CV_32FC1, panorama
// pixel coordinates of §2), (width·s) × (height·s) samples; sample (X, Y) belongs to view pixel
// (X / s, Y / s). Pixels whose ray cannot be computed (outside the invertible region of a strong
// distortion) get NaN. Use SampleEquirect() to apply them, or cv::remap (with BORDER_WRAP for
// columns) to warp other images (masks) in the panorama's frame with the same geometry.
struct ViewMaps {
  cv::Mat map_x;
  cv::Mat map_y;
  int supersample = 1;
};
ViewMaps ComputeViewMaps(const PtzPose& pose, const CameraIntrinsics& intrinsics,
                         const cv::Size& panorama_size, int supersample = 1);

// Samples an equirectangular image at the maps (bilinear, wrapping in pan and across the poles as
// above) and averages each s × s block to one output pixel. Types: CV_8UC1, CV_8UC3, CV_8UC4,
// CV_32FC1, CV_32FC3; the result has the panorama's type. Samples with NaN coordinates are left out
// of the average (a pixel with none is 0).
cv::Mat SampleEquirect(const cv::Mat& panorama, const ViewMaps& maps);

// Renders the view at pose: intrinsics.width × intrinsics.height, the panorama's type (8-bit BGR or
// BGRA, or one of the types of SampleEquirect). Throws Error on an empty panorama, a panorama that is
// not 2:1, bad intrinsics or a non-positive focal length.
cv::Mat RenderView(const cv::Mat& panorama, const PtzPose& pose, const CameraIntrinsics& intrinsics,
                   const ViewRenderOptions& options = {});

// The average of the views at `poses` (sub-frames evenly spread over an exposure, in time order):
// motion blur. Pan enters exactly (it shifts panorama columns: col(pan) = col(0) + pan · W / 2π); the
// sample positions at pan 0 are computed exactly for the first and last sub-frame's (tilt, focal) and
// interpolated linearly in between, which over one exposure (a fraction of a degree) differs from
// rendering each sub-frame by far less than a pixel (measured in tests/synth/view_render_test.cc).
// Two exact map evaluations per frame instead of one per sub-frame: the cost is mostly the lookups.
// The supersampling factor is chosen (when automatic) for the middle pose.
cv::Mat RenderExposure(const cv::Mat& panorama, const std::vector<PtzPose>& poses,
                       const CameraIntrinsics& intrinsics, const ViewRenderOptions& options = {});

// Bilinear lookup of one panorama position (col, row) with the same wrapping, as doubles per
// channel (up to 4). For tests and single-pixel queries; RenderView does the same per sample.
cv::Vec4d SampleEquirectPixel(const cv::Mat& panorama, double col, double row);

} // namespace ptzmr
