#include "ptzmr/eval/error_stats.h"

#include "ptzmr/geometry/angles.h"

#include <algorithm>
#include <cmath>

namespace ptzmr {

double Quantile(std::vector<double> values, double p) {
  if (values.empty())
    return 0.0;
  std::sort(values.begin(), values.end());
  const double rank = std::clamp(p, 0.0, 1.0) * static_cast<double>(values.size() - 1);
  const auto below = static_cast<std::size_t>(std::floor(rank));
  const std::size_t above = std::min(below + 1, values.size() - 1);
  const double t = rank - static_cast<double>(below);
  return values[below] + t * (values[above] - values[below]);
}

ErrorStats ComputeErrorStats(const std::vector<double>& errors) {
  ErrorStats stats;
  stats.count = errors.size();
  if (errors.empty())
    return stats;
  std::vector<double> magnitudes;
  magnitudes.reserve(errors.size());
  double sum = 0.0, signed_sum = 0.0;
  for (const double e : errors) {
    magnitudes.push_back(std::abs(e));
    sum += std::abs(e);
    signed_sum += e;
  }
  const double n = static_cast<double>(errors.size());
  stats.mean = sum / n;
  stats.signed_mean = signed_sum / n;
  stats.median = Quantile(magnitudes, 0.5);
  stats.p90 = Quantile(magnitudes, 0.9);
  stats.p95 = Quantile(magnitudes, 0.95);
  stats.max = *std::max_element(magnitudes.begin(), magnitudes.end());
  return stats;
}

double FractionWithin(const std::vector<double>& errors, double bound) {
  if (errors.empty())
    return 0.0;
  const auto within =
      std::count_if(errors.begin(), errors.end(), [bound](double e) { return std::abs(e) <= bound; });
  return static_cast<double>(within) / static_cast<double>(errors.size());
}

double PanOffsetDeg(const std::vector<double>& pan_differences_deg) {
  if (pan_differences_deg.empty())
    return 0.0;
  // Circular mean as the centre; every difference taken within ±180° of it, then the plain median.
  double s = 0.0, c = 0.0;
  for (const double d : pan_differences_deg) {
    s += std::sin(DegToRad(d));
    c += std::cos(DegToRad(d));
  }
  const double centre = (s == 0.0 && c == 0.0) ? 0.0 : RadToDeg(std::atan2(s, c));
  std::vector<double> unwrapped;
  unwrapped.reserve(pan_differences_deg.size());
  for (const double d : pan_differences_deg)
    unwrapped.push_back(centre + WrapDeg(d - centre));
  return WrapDeg(Quantile(unwrapped, 0.5));
}

} // namespace ptzmr
