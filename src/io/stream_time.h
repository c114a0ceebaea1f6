// I/O internals: the capture times of a live stream's frames.
//
// A live stream's frames do not arrive at the pace they were captured: after a connection or a stall a
// backlog comes in a burst (in the RTSP reconnection test, 30 frames, 1.2 s of stream, within 0.2 s).
// Stamped on arrival, the frames of a burst look as if the camera had moved 6x faster, and a
// constant-velocity prediction from them lands a facade window period off. So a frame's time is its
// presentation time (PTS) on the connection's clock, mapped to the arrival clock by the offset of the
// connection's first frame with a PTS: t = pts + (arrival_0 - pts_0). Arrival time is used where the
// stream gives no PTS (HTTP MJPEG), where the PTS does not increase (a stall or a restart within the
// connection), and where it strays from the arrival clock by more than kMaxSkewS (a PTS jump); each of
// those starts the mapping anew. Times never go back, across connections too.
#pragma once

namespace ptzmr::io_internal {

class StreamTime {
public:
  // Far beyond any backlog: a pts-based time this far from the arrival time is a jump in the PTS.
  static constexpr double kMaxSkewS = 5.0;

  // A new connection: its PTS start anew (the times carry on from the last one).
  void Reconnected() { anchored_ = false; }
  // Time of a frame that arrived at arrival_s (seconds, the source's own origin) with presentation time
  // pts_s (seconds on the stream's clock; negative or not finite: none).
  double Time(double arrival_s, double pts_s);

private:
  bool anchored_ = false;
  double offset_s_ = 0.0; // arrival - pts of the frame the mapping started at
  double last_pts_s_ = 0.0;
  double last_t_s_ = 0.0;
  bool any_ = false;
};

} // namespace ptzmr::io_internal
