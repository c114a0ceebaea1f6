#include "ptzmr/map/focal_statistics.h"

#include <algorithm>
#include <cmath>

namespace ptzmr {

double MedianOf(std::vector<double> values) {
  if (values.empty())
    return 0.0;
  const auto mid = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), mid, values.end());
  return *mid;
}

double RobustSpread(const std::vector<double>& values) {
  const double median = MedianOf(values);
  std::vector<double> deviations;
  deviations.reserve(values.size());
  for (const double x : values)
    deviations.push_back(std::abs(x - median));
  return 1.4826 * MedianOf(deviations);
}

double FocalReadingNoise(const std::vector<double>& ln_reading_errors, double floor) {
  return ln_reading_errors.size() >= 3 ? std::max(RobustSpread(ln_reading_errors), floor) : 0.0;
}

double FocalPriorSigma(const std::vector<double>& ln_focals, double floor) {
  return std::max(RobustSpread(ln_focals), floor);
}

bool FocalReadingAgrees(double ln_reading, double median_ln_reading, std::size_t num_readings,
                        double reading_noise, double agreement) {
  if (num_readings == 0 || !(reading_noise > 0.0))
    return false;
  const double difference_noise =
      reading_noise * std::sqrt(1.0 + 1.5707963267948966 / static_cast<double>(num_readings));
  return std::abs(ln_reading - median_ln_reading) <= agreement * difference_noise;
}

} // namespace ptzmr
