#include "stream_time.h"

#include <algorithm>
#include <cmath>

namespace ptzmr::io_internal {

double StreamTime::Time(double arrival_s, double pts_s) {
  const bool has_pts = std::isfinite(pts_s) && pts_s >= 0.0 && (!anchored_ || pts_s > last_pts_s_);
  double t = 0.0;
  if (has_pts && anchored_ && std::abs(pts_s + offset_s_ - arrival_s - lead_s_) <= kMaxSkewS) {
    t = pts_s + offset_s_;
  } else {
    // On from the last time by the arrivals' step (the first frame: its arrival time).
    t = any_ ? last_t_s_ + std::max(arrival_s - last_arrival_s_, 0.0) : arrival_s;
    anchored_ = has_pts; // the mapping starts (anew) at this frame
    if (has_pts) {
      offset_s_ = t - pts_s;
      lead_s_ = t - arrival_s;
    }
  }
  if (has_pts)
    last_pts_s_ = pts_s;
  if (any_) // (two frames arriving at one instant without PTS)
    t = std::max(t, last_t_s_ + 1e-3);
  any_ = true;
  last_t_s_ = t;
  last_arrival_s_ = arrival_s;
  return t;
}

} // namespace ptzmr::io_internal
