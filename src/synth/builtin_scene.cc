// The built-in scene (see builtin_scene.h): a per-pixel ray caster over the panorama's rays.
#include "ptzmr/synth/builtin_scene.h"

#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/camera.h"
#include "ptzmr/geometry/equirect.h"
#include "ptzmr/util/error.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/core/utility.hpp>
#include <random>
#include <vector>

namespace ptzmr {
namespace {

using Color = cv::Vec3d; // BGR in [0, 1]

constexpr double kCameraHeightM = 6.0;

double Smoothstep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}
Color Mix(const Color& a, const Color& b, double t) {
  return a * (1.0 - t) + b * t;
}

// Integer hash (a variant of the "lowbias32" mixer) -> [0, 1).
std::uint32_t Hash(std::uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352dU;
  x ^= x >> 15;
  x *= 0x846ca68bU;
  x ^= x >> 16;
  return x;
}
double Hash01(std::int64_t a, std::int64_t b, std::uint32_t seed) {
  const std::uint32_t h = Hash(static_cast<std::uint32_t>(a) * 0x85ebca6bU ^
                               Hash(static_cast<std::uint32_t>(b) * 0xc2b2ae35U ^ seed));
  return (h >> 8) * (1.0 / 16777216.0);
}

// Value noise on an integer lattice with quintic interpolation, in [0, 1). `period` > 0 wraps x.
double ValueNoise(double x, double y, std::uint32_t seed, std::int64_t period = 0) {
  const double fx = std::floor(x), fy = std::floor(y);
  auto ix = static_cast<std::int64_t>(fx);
  const auto iy = static_cast<std::int64_t>(fy);
  const auto fade = [](double t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); };
  const double u = fade(x - fx), v = fade(y - fy);
  std::int64_t ix1 = ix + 1;
  if (period > 0) {
    ix = ((ix % period) + period) % period;
    ix1 = (ix + 1) % period;
  }
  const double c00 = Hash01(ix, iy, seed), c10 = Hash01(ix1, iy, seed);
  const double c01 = Hash01(ix, iy + 1, seed), c11 = Hash01(ix1, iy + 1, seed);
  const double a = c00 + (c10 - c00) * u, b = c01 + (c11 - c01) * u;
  return a + (b - a) * v;
}

// Fractal sum of octaves (wavelength halves, amplitude × gain); octaves whose wavelength is below
// ~2 footprints fade out, which band-limits the texture to what a pixel can hold. Result ≈ [0, 1].
double Fbm2(double x, double y, double wavelength, int octaves, double footprint, std::uint32_t seed,
            double gain = 0.5) {
  double sum = 0.0, norm = 0.0, amp = 1.0, lambda = wavelength;
  for (int o = 0; o < octaves; ++o) {
    const double keep = Smoothstep(1.5, 4.0, lambda / std::max(footprint, 1e-12));
    const double n =
        keep > 0.0 ? ValueNoise(x / lambda, y / lambda, seed + 7919U * static_cast<std::uint32_t>(o)) : 0.5;
    sum += amp * (keep * n + (1.0 - keep) * 0.5);
    norm += amp;
    amp *= gain;
    lambda *= 0.5;
  }
  return sum / norm;
}

// Smooth box: ≈ 1 inside [lo, hi], edges blurred over one footprint (anti-aliasing).
double Box(double x, double lo, double hi, double footprint) {
  const double fp = std::max(footprint, 1e-9);
  return std::clamp((x - lo) / fp + 0.5, 0.0, 1.0) * std::clamp((hi - x) / fp + 0.5, 0.0, 1.0);
}

struct Building {
  Eigen::Vector3d centre; // facade centre at camera height (y = 0)
  Eigen::Vector3d normal; // horizontal, pointing away from the camera
  Eigen::Vector3d along;  // horizontal, along the facade
  double plane_offset = 0.0, half_width = 0.0, height = 0.0, gable = 0.0;
  double floor_m = 3.0, window_pitch_m = 3.0;
  Color wall, window, roof;
  std::uint32_t seed = 0;
};

std::vector<Building> MakeBuildings(std::uint32_t seed) {
  std::mt19937 rng(seed * 7919U + 13U);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::vector<Building> out;
  const int count = 28;
  for (int i = 0; i < count; ++i) {
    Building b;
    const double pan = 2.0 * kPi * (i + 0.8 * uni(rng)) / count;
    const double dist = 28.0 + 130.0 * uni(rng) * uni(rng) + 10.0 * uni(rng);
    const double turn = DegToRad(-30.0 + 60.0 * uni(rng));
    b.centre = dist * Eigen::Vector3d(std::sin(pan), 0.0, std::cos(pan));
    b.normal = Eigen::Vector3d(std::sin(pan + turn), 0.0, std::cos(pan + turn));
    b.along = Eigen::Vector3d(std::cos(pan + turn), 0.0, -std::sin(pan + turn));
    b.plane_offset = b.normal.dot(b.centre);
    b.half_width = 0.5 * (10.0 + 30.0 * uni(rng));
    b.height = 7.0 + 26.0 * uni(rng) * uni(rng);
    b.gable = uni(rng) < 0.4 ? 3.0 + 4.0 * uni(rng) : 0.0;
    b.floor_m = 2.8 + 0.8 * uni(rng);
    b.window_pitch_m = 2.2 + 1.8 * uni(rng);
    const double tone = uni(rng);
    b.wall = Mix(Color(0.55, 0.68, 0.78), Color(0.30, 0.38, 0.62), tone) * (0.7 + 0.4 * uni(rng));
    if (uni(rng) < 0.3)
      b.wall = Color(0.75, 0.74, 0.72) * (0.7 + 0.3 * uni(rng));
    b.window = Color(0.35 + 0.2 * uni(rng), 0.25 + 0.1 * uni(rng), 0.18);
    b.roof = Color(0.20, 0.22, 0.45) * (0.6 + 0.6 * uni(rng));
    b.seed = seed * 31U + static_cast<std::uint32_t>(i);
    out.push_back(b);
  }
  return out;
}

class Scene {
public:
  Scene(std::uint32_t seed, double pixel_rad)
      : seed_(seed), pixel_rad_(pixel_rad), buildings_(MakeBuildings(seed)) {}

  // hill_rad: HillTilt(pan_rad), computed once per panorama column by the caller.
  Color Shade(const Eigen::Vector3d& d, double pan_rad, double tilt_rad, double hill) const {
    double t_hit = 1e18;
    Color color;
    // Buildings: nearest facade hit.
    for (const Building& b : buildings_) {
      const double nd = b.normal.dot(d);
      if (nd < 1e-6)
        continue;
      const double t = b.plane_offset / nd;
      if (t >= t_hit)
        continue;
      const Eigen::Vector3d p = t * d;
      const double u = b.along.dot(p - b.centre);
      if (std::abs(u) > b.half_width)
        continue;
      const double v = kCameraHeightM - p.y(); // height above ground
      const double top = b.height + b.gable * (1.0 - std::abs(u) / b.half_width);
      if (v < 0.0 || v > top)
        continue;
      t_hit = t;
      color = ShadeFacade(b, u, v, t * pixel_rad_ / std::max(nd, 0.2));
    }
    if (t_hit < 1e17)
      return Haze(color, t_hit);
    if (tilt_rad < 0.0)
      return ShadeGround(d, tilt_rad);
    if (tilt_rad < hill)
      return ShadeHills(pan_rad, tilt_rad, hill);
    return ShadeSky(d, tilt_rad);
  }

  // Skyline of the hill ring: periodic in pan (noise lattice of 64 cells around the circle).
  double HillTilt(double pan_rad) const;

private:
  Color Haze(const Color& c, double distance_m) const {
    return Mix(c, Color(0.86, 0.80, 0.74), 1.0 - std::exp(-distance_m / 1800.0));
  }

  Color ShadeFacade(const Building& b, double u, double v, double fp) const {
    Color c = b.wall * (0.85 + 0.3 * Fbm2(u, v, 2.0, 5, fp, b.seed));
    if (v > b.height)
      return b.roof * (0.8 + 0.4 * Fbm2(u, v, 1.0, 4, fp, b.seed + 5));
    // Floors and window columns; a door in the middle of the ground floor.
    const double floor_index = std::floor(v / b.floor_m);
    const double fv = v - floor_index * b.floor_m;
    const double col_index = std::floor(u / b.window_pitch_m);
    const double fu = u - col_index * b.window_pitch_m;
    const double cornice = Box(fv, 0.0, 0.25, fp);
    c = Mix(c, b.wall * 0.6, cornice);
    if (floor_index >= 1.0 && v < b.height - 0.8) {
      const double w = Box(fu, 0.35 * b.window_pitch_m, 0.8 * b.window_pitch_m, fp) * Box(fv, 0.8, 2.3, fp);
      const double lit =
          Hash01(static_cast<std::int64_t>(col_index), static_cast<std::int64_t>(floor_index), b.seed + 3U);
      Color glass = b.window * (0.5 + 0.9 * lit);
      if (lit > 0.85)
        glass = Color(0.45, 0.75, 0.9);
      // A frame and a mullion make corners at the finest scale.
      const double mullion = Box(fu, 0.56 * b.window_pitch_m, 0.59 * b.window_pitch_m, fp);
      glass = Mix(glass, Color(0.9, 0.9, 0.9), mullion);
      // Curtains drawn to a random height.
      const double curtain =
          Hash01(static_cast<std::int64_t>(col_index), static_cast<std::int64_t>(floor_index), b.seed + 4U);
      glass = Mix(glass, Color(0.55, 0.70, 0.80) * (0.6 + 0.5 * lit),
                  Box(fv, 2.3 - 1.5 * curtain * curtain, 2.3, fp));
      c = Mix(c, glass, w);
    } else if (floor_index == 0.0) {
      const double door = Box(u, -1.0, 1.0, fp) * Box(v, 0.0, 2.4, fp);
      c = Mix(c, Color(0.12, 0.18, 0.30), door);
      const double shop = Box(fu, 0.2 * b.window_pitch_m, 0.9 * b.window_pitch_m, fp) *
                          Box(fv, 0.7, 2.2, fp) * (1.0 - Box(u, -1.6, 1.6, fp));
      c = Mix(c, Color(0.30, 0.32, 0.28), shop);
    }
    return c;
  }

  Color ShadeHills(double pan_rad, double tilt_rad, double hill_rad) const {
    const double fp = pixel_rad_;
    const double cp = std::cos(pan_rad), sp = std::sin(pan_rad);
    // Texture coordinates on the circle (seamless in pan), in radians of arc.
    const double n1 = Fbm2(cp * 3.0 + sp * 7.0, tilt_rad, 0.06, 6, fp, seed_ + 201U);
    const double n2 = Fbm2(sp * 5.0 - cp * 2.0, tilt_rad * 3.0, 0.02, 5, fp, seed_ + 202U);
    const double strata = 0.5 + 0.5 * std::sin(tilt_rad * 900.0 + 8.0 * n1);
    const double rock = Smoothstep(0.45, 0.65, n1 + 0.3 * (tilt_rad / std::max(hill_rad, 1e-3)));
    Color forest = Mix(Color(0.18, 0.32, 0.22), Color(0.12, 0.22, 0.16), n2);
    Color stone = Mix(Color(0.50, 0.55, 0.58), Color(0.62, 0.66, 0.70), strata) * (0.8 + 0.4 * n2);
    return Mix(Mix(forest, stone, rock), Color(0.80, 0.72, 0.64), 0.35); // distant: hazy
  }

  Color ShadeSky(const Eigen::Vector3d& d, double tilt_rad) const {
    const double up = std::sin(tilt_rad);
    Color sky = Mix(Color(0.92, 0.84, 0.76), Color(0.78, 0.50, 0.22), std::pow(up, 0.6));
    if (up > 0.02) {
      const double t = 1500.0 / up; // cloud layer 1.5 km up
      const double fp = t * pixel_rad_ / up;
      const double n = Fbm2(t * d.x(), t * d.z(), 2500.0, 6, fp, seed_ + 301U);
      const double cover = Smoothstep(0.48, 0.72, n) * Smoothstep(0.02, 0.12, up);
      const double shade = 0.82 + 0.18 * Fbm2(t * d.x(), t * d.z(), 600.0, 4, fp, seed_ + 302U);
      sky = Mix(sky, Color(0.97, 0.97, 0.97) * shade, cover);
    }
    return sky;
  }

  Color ShadeGround(const Eigen::Vector3d& d, double tilt_rad) const {
    const double down = std::sin(-tilt_rad);
    const double t = kCameraHeightM / down;
    const double gx = t * d.x(), gz = t * d.z();
    const double dist = std::hypot(gx, gz);
    const double fp = pixel_rad_ * (dist * dist + kCameraHeightM * kCameraHeightM) / kCameraHeightM;
    // Grass and earth, mixed at large scale.
    const double patch = Fbm2(gx, gz, 30.0, 3, fp, seed_ + 401U);
    const double detail = Fbm2(gx, gz, 3.0, 7, fp, seed_ + 402U, 0.6);
    Color grass = Mix(Color(0.10, 0.34, 0.22), Color(0.24, 0.62, 0.50), Smoothstep(0.3, 0.7, detail));
    Color earth = Mix(Color(0.25, 0.38, 0.50), Color(0.40, 0.52, 0.62), detail);
    Color c = Mix(grass, earth, Smoothstep(0.45, 0.6, patch));
    // Boulders: at most one per 5 m cell, away from the plaza and roads.
    const double wobble = 1.0 + 0.25 * (ValueNoise(gx * 1.5, gz * 1.5, seed_ + 403U) - 0.5);
    const double cell = 5.0;
    const double cx = std::floor(gx / cell), cz = std::floor(gz / cell);
    for (int j = -1; j <= 1; ++j) {
      for (int i = -1; i <= 1; ++i) {
        const auto ix = static_cast<std::int64_t>(cx) + i, iz = static_cast<std::int64_t>(cz) + j;
        if (Hash01(ix, iz, seed_ + 11U) > 0.45)
          continue;
        const double bx = (static_cast<double>(ix) + Hash01(ix, iz, seed_ + 12U)) * cell;
        const double bz = (static_cast<double>(iz) + Hash01(ix, iz, seed_ + 13U)) * cell;
        const double r = 0.3 + 1.2 * Hash01(ix, iz, seed_ + 14U);
        const double q = std::hypot(gx - bx, gz - bz) / (r * wobble);
        const double shadow =
            Box(std::hypot(gx - bx - 0.4 * r, gz - bz - 0.3 * r) / (r * wobble), -1.0, 1.0, fp / r);
        c = Mix(c, c * 0.55, shadow * 0.8);
        if (q < 1.0 + fp / r) {
          const double lum = 0.55 + 0.35 * (1.0 - q) + 0.2 * Fbm2(gx, gz, 0.5, 4, fp, seed_ + 404U);
          c = Mix(c, Color(0.52, 0.56, 0.60) * lum, Box(q, -1.0, 1.0, fp / r));
        }
      }
    }
    // Two roads with dashed centre lines.
    for (int k = 0; k < 2; ++k) {
      const double angle = 0.6 + 1.9 * k + Hash01(k, 0, seed_ + 21U);
      const double offset = (k == 0 ? 30.0 : -45.0);
      const double across = gx * std::cos(angle) + gz * std::sin(angle) - offset;
      const double along = -gx * std::sin(angle) + gz * std::cos(angle);
      const double road = Box(across, -3.5, 3.5, fp);
      if (road <= 0.0)
        continue;
      Color asphalt = Color(0.26, 0.26, 0.27) * (0.85 + 0.3 * Fbm2(gx, gz, 0.8, 5, fp, seed_ + 405U));
      const double dash = Box(across, -0.08, 0.08, fp) * Box(std::fmod(std::abs(along), 9.0), 0.0, 3.0, fp);
      const double edge = Box(std::abs(across), 3.0, 3.15, fp);
      asphalt = Mix(asphalt, Color(0.9, 0.92, 0.92), std::max(dash, edge));
      c = Mix(c, asphalt, road);
    }
    // The paved plaza around the mount: 1.2 m tiles with grout and per-tile tone.
    const double plaza = Box(dist, -1.0, 9.0, fp);
    if (plaza > 0.0) {
      const double tile = 1.2;
      const double tx = std::floor(gx / tile), tz = std::floor(gz / tile);
      const double tone = Hash01(static_cast<std::int64_t>(tx), static_cast<std::int64_t>(tz), seed_ + 31U);
      Color stone = Mix(Color(0.55, 0.62, 0.70), Color(0.40, 0.45, 0.55), tone) *
                    (0.9 + 0.2 * Fbm2(gx, gz, 0.3, 4, fp, seed_ + 406U));
      const double fx = gx - tx * tile, fz = gz - tz * tile;
      const double grout = 1.0 - Box(fx, 0.03, tile - 0.03, fp) * Box(fz, 0.03, tile - 0.03, fp);
      stone = Mix(stone, Color(0.22, 0.24, 0.26), grout);
      c = Mix(c, stone, plaza);
    }
    return Haze(c, dist);
  }

  std::uint32_t seed_;
  double pixel_rad_;
  std::vector<Building> buildings_;
};

double Scene::HillTilt(double pan_rad) const {
  const double x = (pan_rad / (2.0 * kPi) + 0.5) * 64.0;
  double h = 0.0, amp = 1.0, norm = 0.0;
  std::int64_t period = 64;
  double scale = 1.0;
  for (int o = 0; o < 5; ++o) {
    h += amp * ValueNoise(x * scale, 0.5, seed_ + 101U + static_cast<std::uint32_t>(o), period);
    norm += amp;
    amp *= 0.5;
    scale *= 2.0;
    period *= 2;
  }
  return DegToRad(1.0 + 11.0 * std::pow(h / norm, 1.6));
}

} // namespace

cv::Mat MakeBuiltinPanorama(int width, std::uint32_t seed) {
  Require(width >= 256 && width % 2 == 0, "the built-in panorama width must be even and at least 256");
  const int height = width / 2;
  const EquirectMapping mapping(width, height);
  const Scene scene(seed, 1.0 / mapping.PixelsPerRadian());
  std::vector<double> hill_rad(static_cast<std::size_t>(width));
  for (int c = 0; c < width; ++c)
    hill_rad[static_cast<std::size_t>(c)] = scene.HillTilt(mapping.AnglesFromPixel({c, 0}).pan_rad);
  cv::Mat out(height, width, CV_8UC3);
  cv::parallel_for_(cv::Range(0, height), [&](const cv::Range& rows) {
    for (int r = rows.start; r < rows.end; ++r) {
      auto* dst = out.ptr<cv::Vec3b>(r);
      for (int c = 0; c < width; ++c) {
        const RayAngles angles = mapping.AnglesFromPixel({c, r});
        const Color color = scene.Shade(DirectionFromRayAngles(angles), angles.pan_rad, angles.tilt_rad,
                                        hill_rad[static_cast<std::size_t>(c)]);
        for (int k = 0; k < 3; ++k)
          dst[c][k] = cv::saturate_cast<uchar>(255.0 * color[k]);
      }
    }
  });
  return out;
}

} // namespace ptzmr
