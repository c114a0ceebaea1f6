#include "occluders.h"

#include "ptzmr/geometry/angles.h"

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

namespace ptzmr::synth_internal {
namespace {

constexpr int kShift = 4; // fillPoly sub-pixel bits
constexpr double kScale = 1 << kShift;

// A polygon in billboard coordinates (s to the right, h up from the foot point), metres.
using Outline = std::vector<Eigen::Vector2d>;

Outline Rect(double s0, double s1, double h0, double h1) {
  return {{s0, h0}, {s1, h0}, {s1, h1}, {s0, h1}};
}
Outline Disc(double s, double h, double r) {
  Outline out;
  for (int i = 0; i < 16; ++i) {
    const double a = 2.0 * kPi * i / 16.0;
    out.emplace_back(s + r * std::cos(a), h + r * std::sin(a));
  }
  return out;
}

} // namespace

Occluder RandomOccluder(bool car, const Eigen::Vector3d& ground_m, double speed_m_s, std::mt19937& rng) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  Occluder o;
  o.car = car;
  o.ground_m = ground_m;
  const double heading = 2.0 * kPi * uni(rng);
  o.velocity_m_s = speed_m_s * Eigen::Vector3d(std::cos(heading), 0.0, std::sin(heading));
  const auto random_color = [&](double lo, double hi) {
    return cv::Scalar(lo + (hi - lo) * uni(rng), lo + (hi - lo) * uni(rng), lo + (hi - lo) * uni(rng));
  };
  if (car) {
    o.height_m = 1.4 + 0.3 * uni(rng);
    o.colors[0] = random_color(20.0, 235.0);
    o.colors[1] = cv::Scalar(70, 50, 40) + random_color(0.0, 30.0);
    o.colors[2] = cv::Scalar(25, 25, 25);
  } else {
    o.height_m = 1.55 + 0.35 * uni(rng);
    o.colors[0] = random_color(30.0, 230.0);
    o.colors[1] = random_color(20.0, 110.0);
    const double skin = 90.0 + 120.0 * uni(rng);
    o.colors[2] = cv::Scalar(0.62 * skin, 0.78 * skin, skin);
  }
  return o;
}

std::optional<Eigen::Vector3d> RandomGroundPointInView(const PtzPose& pose, const CameraIntrinsics& intr,
                                                       const OccluderOptions& options, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int attempt = 0; attempt < 40; ++attempt) {
    const Eigen::Vector2d pixel(u(rng) * (intr.width - 1), (0.25 + 0.75 * u(rng)) * (intr.height - 1));
    const Eigen::Vector3d ray = PixelToRayInMount(pixel, pose, intr);
    if (!(ray.y() > 1e-3))
      continue; // the ray must point down (mount y is down)
    const Eigen::Vector3d ground = ray * (options.ground_height_m / ray.y());
    const double dist = std::hypot(ground.x(), ground.z());
    if (dist >= options.min_distance_m && dist <= options.max_distance_m)
      return ground;
  }
  return std::nullopt;
}

Eigen::Vector3d RandomGroundPointInPanRange(double pan_min_deg, double pan_max_deg,
                                            const OccluderOptions& options, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double pan = DegToRad(pan_min_deg + (pan_max_deg - pan_min_deg) * u(rng));
  const double dist = options.min_distance_m + (options.max_distance_m - options.min_distance_m) * u(rng);
  return {dist * std::sin(pan), options.ground_height_m, dist * std::cos(pan)};
}

void DrawOccluder(const Occluder& o, double t_s, const PtzPose& pose, const CameraIntrinsics& intr,
                  cv::Mat* image, cv::Mat* coverage) {
  // Back and forth (a triangle wave in time) so a moving figure stays where it was placed.
  double travel_s = t_s;
  const double speed = o.velocity_m_s.norm();
  if (o.span_m > 0.0 && speed > 0.0) {
    const double half_period = o.span_m / speed;
    const double phase = std::fmod(std::abs(t_s), 2.0 * half_period);
    travel_s = (phase < half_period ? phase : 2.0 * half_period - phase) - 0.5 * half_period;
  }
  const Eigen::Vector3d foot = o.ground_m + travel_s * o.velocity_m_s;
  const Eigen::Vector3d horizontal(foot.x(), 0.0, foot.z());
  if (horizontal.norm() < 1e-6)
    return;
  // Billboard axes: right = horizontal, perpendicular to the line of sight; up = −y of the mount.
  const Eigen::Vector3d right = Eigen::Vector3d(foot.z(), 0.0, -foot.x()).normalized();
  const Eigen::Vector3d up(0.0, -1.0, 0.0);

  std::vector<std::pair<Outline, cv::Scalar>> parts;
  const double h = o.height_m;
  if (o.car) {
    const double len = 2.9 * h;
    parts.push_back({Rect(-0.5 * len, 0.5 * len, 0.25 * h, 0.6 * h), o.colors[0]});
    parts.push_back(
        {{{-0.3 * len, 0.6 * h}, {0.25 * len, 0.6 * h}, {0.13 * len, h}, {-0.2 * len, h}}, o.colors[0]});
    parts.push_back(
        {{{-0.26 * len, 0.63 * h}, {0.2 * len, 0.63 * h}, {0.11 * len, 0.95 * h}, {-0.18 * len, 0.95 * h}},
         o.colors[1]});
    parts.push_back({Disc(-0.3 * len, 0.23 * h, 0.22 * h), o.colors[2]});
    parts.push_back({Disc(0.3 * len, 0.23 * h, 0.22 * h), o.colors[2]});
  } else {
    const double k = h / 1.75;
    parts.push_back({Rect(-0.17 * k, -0.02 * k, 0.0, 0.47 * h), o.colors[1]});
    parts.push_back({Rect(0.02 * k, 0.17 * k, 0.0, 0.47 * h), o.colors[1]});
    parts.push_back({{{-0.2 * k, 0.46 * h}, {0.2 * k, 0.46 * h}, {0.24 * k, 0.82 * h}, {-0.24 * k, 0.82 * h}},
                     o.colors[0]});
    parts.push_back({Disc(0.0, 0.9 * h, 0.1 * h), o.colors[2]});
  }

  for (const auto& [outline, color] : parts) {
    std::vector<cv::Point> pts;
    for (const Eigen::Vector2d& p : outline) {
      const Eigen::Vector3d world = foot + p.x() * right + p.y() * up;
      const Projection proj = ProjectRayInMount(world, pose, intr);
      if (!proj.in_front || std::abs(proj.pixel.x()) > 1e5 || std::abs(proj.pixel.y()) > 1e5)
        return;
      pts.emplace_back(static_cast<int>(std::lround(proj.pixel.x() * kScale)),
                       static_cast<int>(std::lround(proj.pixel.y() * kScale)));
    }
    const cv::Point* data = pts.data();
    const int n = static_cast<int>(pts.size());
    cv::fillPoly(*image, &data, &n, 1, color, cv::LINE_AA, kShift);
    if (coverage)
      cv::fillPoly(*coverage, &data, &n, 1, cv::Scalar(255), cv::LINE_AA, kShift);
  }
}

} // namespace ptzmr::synth_internal
