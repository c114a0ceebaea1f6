// Moving occluders of the synthetic data sets (internal to the synth layer): people- and car-sized
// flat figures standing on the ground plane, facing the camera, drawn over rendered views.
#pragma once

#include "ptzmr/geometry/camera.h"
#include "ptzmr/synth/dataset_synth.h"

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <optional>
#include <random>

namespace ptzmr::synth_internal {

struct Occluder {
  bool car = false;
  Eigen::Vector3d ground_m = Eigen::Vector3d::Zero(); // foot point at t = 0 (mount frame, y = camera height)
  Eigen::Vector3d velocity_m_s = Eigen::Vector3d::Zero();
  double span_m = 0.0; // walks back and forth over this length centred on ground_m (0 = straight on)
  double height_m = 1.75;
  cv::Scalar colors[3]; // person: shirt, trousers, skin; car: body, windows, tyres
};

// A random person or car standing at ground_m (moving with `speed_m_s` in a random horizontal heading).
Occluder RandomOccluder(bool car, const Eigen::Vector3d& ground_m, double speed_m_s, std::mt19937& rng);

// A random ground point seen in the view, between the options' distances (nullopt if the view sees no
// such ground, e.g. it looks above the horizon).
std::optional<Eigen::Vector3d> RandomGroundPointInView(const PtzPose& pose,
                                                       const CameraIntrinsics& intrinsics,
                                                       const OccluderOptions& options, std::mt19937& rng);

// A random ground point at a pan angle in [pan_min_deg, pan_max_deg] and a distance within the options'.
Eigen::Vector3d RandomGroundPointInPanRange(double pan_min_deg, double pan_max_deg,
                                            const OccluderOptions& options, std::mt19937& rng);

// Draws the occluder at time t_s (anti-aliased, sub-pixel) into an 8-bit BGR image of the view and,
// if given, its coverage (255 = covered) into an 8-bit one-channel mask of the same size.
void DrawOccluder(const Occluder& occluder, double t_s, const PtzPose& pose,
                  const CameraIntrinsics& intrinsics, cv::Mat* image, cv::Mat* coverage = nullptr);

} // namespace ptzmr::synth_internal
