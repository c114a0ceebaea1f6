// Private to the map layer: the colour distance of the consensus backgrounds (consensus.cc,
// consensus_foreground.cc, seam_labels.cc): the largest difference over the three channels.
#pragma once

#include <algorithm>
#include <cstdlib>

namespace ptzmr::consensus_internal {

// a, b: three channels each (cv::Vec3b, cv::Vec3f, std::array<float, 3>); 8-bit channels give an int.
template <typename Pixel> auto MaxChannelDifference(const Pixel& a, const Pixel& b) {
  using std::abs;
  return std::max({abs(a[0] - b[0]), abs(a[1] - b[1]), abs(a[2] - b[2])});
}

} // namespace ptzmr::consensus_internal
