// Minimal solvers for the pose (pan, tilt, focal) of a PTZ camera (CONVENTIONS §1) from pixel ↔
// key-ray correspondences, principal point known, no distortion (the caller undistorts).
//
// Two-point solver, (pan, tilt, focal) unknown. A pixel p = (u, v) relative to the principal point
// has the camera-frame direction c = (u, v, f). A rotation keeps angles, so for two correspondences
// the angle between c1 and c2 must be the angle ω between the known mount rays m1, m2:
//
//   cos ω = m1·m2 = (u1u2 + v1v2 + f²) / sqrt((u1² + v1² + f²)(u2² + v2² + f²)).
//
// With a = u1u2 + v1v2, A = u1² + v1², B = u2² + v2², F = f², κ = cos ω, squaring gives
//
//   (a + F)² = κ² (A + F)(B + F)
//   ⇔ (1 − κ²) F² + (2a − κ²(A + B)) F + (a² − κ² A B) = 0,                              (1)
//
// a quadratic in F. A root is valid if F > 0 and sign(a + F) = sign(κ) (squaring lost the sign).
// For each valid f = sqrt(F), the camera rays b_i = c_i / |c_i| and the mount rays make the same
// angle, so one rotation R = mount_from_cam with R b_i = m_i exists; it is found by aligning the
// orthonormal triads built on the bisector (b1 + b2), the difference (b1 − b2) and their cross
// product — symmetric in the two points, exact when the angles agree (Horn 1987 "triad").
// R is decomposed as R_y(pan) R_x(tilt) R_z(roll) (DecomposePanTiltRoll). The PTZ model has no roll,
// so |roll| is the consistency check: the fourth constraint (4 equations, 3 unknowns). It rejects
// the spurious root of (1) (which in general needs a roll) and samples that contain an outlier.
// With noise-free data the true pose has roll 0 exactly, so it is always among the solutions.
//
// Degenerate samples (0 solutions): rays closer than min_ray_angle_rad or nearly antipodal (1 − κ²
// vanishes and F is undetermined), pixels closer than min_pixel_distance_px, no valid F, |roll| too
// large, focal outside [min_focal_px, max_focal_px].
//
// One-point solver, focal known: with b = (u, v, f)/|·| and m the mount ray, R_y(pan) R_x(tilt) b = m.
// R_y keeps the y component, so (R_x(tilt) b)_y = cos t·b_y − sin t·b_z = m_y, i.e.
// ρ cos(t + α) = m_y with ρ = hypot(b_y, b_z), α = atan2(b_z, b_y): up to two tilts in [−π/2, π/2];
// then pan = atan2(m_x, m_z) − atan2(b_x, w) with w = (R_x(tilt) b)_z.
//
// No allocations, no exceptions: these run thousands of times per frame inside RANSAC.
#pragma once

#include "ptzmr/geometry/camera.h"

#include <Eigen/Core>
#include <array>

namespace ptzmr {

struct TwoPointOptions {
  // Largest |roll| (rad) of the aligning rotation that is still taken as a pan-tilt pose. Noise σ px
  // on pixels d px apart gives a roll of about σ/d rad, so this must allow for the noise of close
  // samples; RANSAC scores whatever passes.
  double max_roll_rad = 0.05;
  // Pairs of mount rays closer than this (rad), or closer than this to antipodal, are degenerate.
  double min_ray_angle_rad = 1e-4;
  // Pixel pairs closer than this (px) are degenerate (their angle does not fix the focal length).
  double min_pixel_distance_px = 2.0;
  // Valid focal lengths (px); roots outside are rejected.
  double min_focal_px = 1.0;
  double max_focal_px = 1e6;

  void Check() const; // throws Error
};

// Every (pan, tilt, focal) consistent with the two correspondences (derivation above). pixels_centered
// are undistorted pixels minus the principal point; rays_in_mount are unit directions. Writes the
// solutions to poses[0 .. n) (pan in (−π, π], tilt in [−π/2, π/2]) and returns n ∈ {0, 1, 2}.
int SolveTwoPoint(const std::array<Eigen::Vector2d, 2>& pixels_centered,
                  const std::array<Eigen::Vector3d, 2>& rays_in_mount, const TwoPointOptions& options,
                  std::array<PtzPose, 2>* poses);

// Every (pan, tilt) with focal focal_px that maps the pixel onto the ray (derivation above); up to two
// (tilt in [−π/2, π/2]; a solution with the ray behind the camera is not returned). Returns n.
int SolveOnePointKnownFocal(const Eigen::Vector2d& pixel_centered, const Eigen::Vector3d& ray_in_mount,
                            double focal_px, std::array<PtzPose, 2>* poses);

// The rotation mount_from_cam that maps the two unit camera rays onto the two unit mount rays when
// their angles agree (symmetric triad); the least-squares-like compromise otherwise. Exposed for the
// pairwise rotation solvers and tests. Returns false if either pair is (nearly) parallel.
bool AlignTwoDirections(const Eigen::Vector3d& cam1, const Eigen::Vector3d& cam2,
                        const Eigen::Vector3d& mount1, const Eigen::Vector3d& mount2,
                        Eigen::Matrix3d* mount_from_cam);

} // namespace ptzmr
