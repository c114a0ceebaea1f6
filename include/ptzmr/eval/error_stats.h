// Summary statistics of error samples, and the pan offset of CONVENTIONS §6.
#pragma once

#include <cstddef>
#include <vector>

namespace ptzmr {

// Statistics of the absolute values |e| of a set of errors e (count = 0: all fields 0).
struct ErrorStats {
  std::size_t count = 0;
  double median = 0.0;
  double mean = 0.0;
  double p90 = 0.0;
  double p95 = 0.0;
  double max = 0.0;
  double signed_mean = 0.0; // mean of e itself: the bias
};
ErrorStats ComputeErrorStats(const std::vector<double>& errors);

// The p-quantile (p in [0, 1]) of values, linearly interpolated between order statistics at rank
// p·(n − 1) (NumPy's default, Hyndman & Fan type 7); the median is p = 0.5. Empty → 0.
double Quantile(std::vector<double> values, double p);

// Fraction of errors e with |e| <= bound (empty → 0).
double FractionWithin(const std::vector<double>& errors, double bound);

// The single pan offset of CONVENTIONS §6: the median of the pan differences (estimate − truth),
// degrees. Differences are unwrapped around their circular mean first, so a set clustered at ±180° has
// a proper median; the result is wrapped to (−180, 180]. Empty → 0.
double PanOffsetDeg(const std::vector<double>& pan_differences_deg);

} // namespace ptzmr
