// I/O internals: the capture times of a live stream's frames.
//
// A live stream's frames do not arrive at the pace they were captured: after a connection or a stall a
// backlog comes in a burst (in the RTSP reconnection test, 30 frames, 1.2 s of stream, within 0.2 s).
// Stamped on arrival, the frames of a burst look as if the camera had moved 6x faster, and a
// constant-velocity prediction from them put the pose a facade window period off. So a frame's time is
// its presentation time (PTS) on the connection's clock, mapped at the connection's first frame with a
// PTS: t = pts + (t_0 - pts_0). Where the stream gives no PTS (some HTTP MJPEG streams), where it does not
// increase (a stall or a restart within the connection), or where the mapped time strays from the arrival
// clock by more than kMaxSkewS from where it started (a PTS jump, or a PTS at the wrong rate), the time
// carries on from the last one by the arrival times' step, and the mapping starts anew there. So times
// never go back, and a pause (a reconnection's outage) is kept.
#pragma once

namespace ptzmr::io_internal {

class StreamTime {
public:
  // Far beyond any backlog: a mapped time this much farther from the arrival time than when its
  // mapping started comes from a PTS that jumped or runs at another rate.
  static constexpr double kMaxSkewS = 5.0;

  // A new connection: its PTS start anew.
  void Reconnected() { anchored_ = false; }
  // Time of a frame that arrived at arrival_s (seconds, the source's own origin, never decreasing) with
  // presentation time pts_s (seconds on the stream's clock; negative or not finite: none).
  double Time(double arrival_s, double pts_s);

private:
  bool anchored_ = false;
  double offset_s_ = 0.0; // t - pts of the frame the mapping started at
  double lead_s_ = 0.0;   // ... and its t - arrival
  double last_pts_s_ = 0.0;
  double last_t_s_ = 0.0;
  double last_arrival_s_ = 0.0;
  bool any_ = false;
};

} // namespace ptzmr::io_internal
