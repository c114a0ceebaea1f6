// Angle units, wrapping and the angle between rays. Degrees appear only in files and on the command
// line; code works in radians and says so in its names (pan_rad, pan_deg).
#pragma once

#include <Eigen/Core>
#include <numbers>

namespace ptzmr {

constexpr double kPi = std::numbers::pi;

constexpr double DegToRad(double deg) { return deg * (kPi / 180.0); }
constexpr double RadToDeg(double rad) { return rad * (180.0 / kPi); }

// Wraps to (-pi, pi]; the convention of ray_pan (CONVENTIONS §1).
double WrapRad(double rad);
// Wraps to (-180, 180].
double WrapDeg(double deg);

// Angle in radians between two directions (any length, not zero). Uses atan2(|a x b|, a . b), which
// stays accurate for tiny angles where acos loses half the digits.
double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

}  // namespace ptzmr
