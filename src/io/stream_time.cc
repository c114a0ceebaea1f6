#include "stream_time.h"

#include <algorithm>
#include <cmath>

namespace ptzmr::io_internal {

double StreamTime::Time(double arrival_s, double pts_s) {
  const bool has_pts = std::isfinite(pts_s) && pts_s >= 0.0 && (!anchored_ || pts_s > last_pts_s_);
  double t = arrival_s;
  if (has_pts && anchored_ && std::abs(pts_s + offset_s_ - arrival_s) <= kMaxSkewS) {
    t = pts_s + offset_s_;
  } else if (has_pts) { // the mapping starts (anew) at this frame
    anchored_ = true;
    offset_s_ = arrival_s - pts_s;
  } else {
    anchored_ = false;
  }
  if (has_pts)
    last_pts_s_ = pts_s;
  // Never back (a mapping started anew after one that ran ahead of the arrivals): 1 ms on.
  if (any_)
    t = std::max(t, last_t_s_ + 1e-3);
  any_ = true;
  last_t_s_ = t;
  return t;
}

} // namespace ptzmr::io_internal
