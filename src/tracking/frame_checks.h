// Tracker internals: checks of a frame before it is tracked.
#pragma once

#include "ptzmr/geometry/camera.h"

#include <opencv2/core.hpp>
#include <string>

namespace ptzmr::tracking_internal {

// The intrinsics of frames of `size` from the map's camera: the principal point and distortion scaled
// by the width ratio (distortion acts on normalized coordinates, so its coefficients do not change); a
// frame of another aspect ratio uses its own centre when the map's camera is centred and undistorted.
// False (with *note saying why) when the map's camera cannot serve such frames.
bool FrameIntrinsics(const CameraIntrinsics& map_camera, cv::Size size, CameraIntrinsics* intrinsics,
                     std::string* note);

// Grey-level standard deviation on a 4-pixel lattice (a featureless-frame test at 1/16 of the cost).
double LatticeStddev(const cv::Mat& gray);

} // namespace ptzmr::tracking_internal
