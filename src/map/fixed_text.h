// Internal to the map layer: numbers in the reasons and notes of the photometric alignment
// (photometric_align.cc) and posing (photometric_posing.cc), with a fixed number of decimals.
#pragma once

#include <cstdio>
#include <string>

namespace ptzmr::map_detail {

inline std::string Fixed(double value, int digits) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", digits, value);
  return buffer;
}

} // namespace ptzmr::map_detail
