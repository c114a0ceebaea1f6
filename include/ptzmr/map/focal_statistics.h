// Robust statistics of the focal lengths of a mapping sweep, which is taken at one zoom: shared by the
// empirical-Bayes focal priors of the bundle adjustment (bundle.cc) and of the photometric posing
// (photometric_posing.cc). All values are ln f or ln(reading / estimate): relative quantities.
#pragma once

#include <cstddef>
#include <vector>

namespace ptzmr {

// Median (the upper one for an even count); 0 for an empty set.
double MedianOf(std::vector<double> values);

// 1.4826 · median |v − median v|: the standard deviation for Gaussian data, robust to outliers
// (0 for an empty set).
double RobustSpread(const std::vector<double>& values);

// The noise of the focal readings from ln(reading / estimate) of the posed views: their robust spread
// (a common scale error of the readings cancels), at least `floor`; 0 for fewer than three (too few
// to tell: no focal prior).
double FocalReadingNoise(const std::vector<double>& ln_reading_errors, double floor);

// The prior's σ on ln f from the sweep's ln focal lengths: their robust spread, at least `floor`.
double FocalPriorSigma(const std::vector<double>& ln_focals, double floor);

// Whether a view's ln focal reading agrees with the median of `num_readings` readings of the sweep,
// i.e. the view was taken at the sweep's zoom: |ln_reading − median| ≤ agreement · σ_d, where the
// difference of one reading and the median of n has σ_d = noise · √(1 + π/(2n)) (the median of n
// Gaussian values has σ √(π/(2n))). False for num_readings == 0 or a non-positive noise.
bool FocalReadingAgrees(double ln_reading, double median_ln_reading, std::size_t num_readings,
                        double reading_noise, double agreement);

} // namespace ptzmr
