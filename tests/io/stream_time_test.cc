// Frame times of a live stream from its presentation times (src/io/stream_time.h): a burst keeps its
// capture spacing, a stream without usable PTS goes at its arrivals' pace, times never go back.
#include "../../src/io/stream_time.h" // io internals

#include <cmath>
#include <gtest/gtest.h>
#include <limits>
#include <vector>

namespace ptzmr::io_internal {
namespace {

constexpr double kFrameS = 0.04; // 25 frames/s

TEST(StreamTime, ABurstKeepsTheSpacingOfItsCapture) {
  // Frames 0-29 of a connection arrive within 0.1 s (a backlog), the rest at the frame rate. Stamped on
  // arrival, frames 0 and 31 would be 0.2 s apart instead of 1.24 s.
  StreamTime clock;
  std::vector<double> t;
  for (int i = 0; i < 60; ++i) {
    const double arrival = 3.0 + (i < 30 ? 0.1 * i / 30.0 : 0.1 + kFrameS * (i - 29));
    t.push_back(clock.Time(arrival, 7.0 + kFrameS * i)); // the PTS: any origin
  }
  EXPECT_DOUBLE_EQ(t[0], 3.0); // mapped to the arrival clock at the first frame
  for (int i = 1; i < 60; ++i)
    EXPECT_NEAR(t[static_cast<std::size_t>(i)] - t[static_cast<std::size_t>(i) - 1], kFrameS, 1e-9) << i;
}

TEST(StreamTime, WithoutPtsTheArrivalTimesAreUsed) {
  StreamTime clock;
  EXPECT_DOUBLE_EQ(clock.Time(1.0, -1.0), 1.0);
  EXPECT_DOUBLE_EQ(clock.Time(1.5, std::numeric_limits<double>::quiet_NaN()), 1.5);
  EXPECT_DOUBLE_EQ(clock.Time(2.0, 0.0), 2.0); // a first PTS starts the mapping
  EXPECT_DOUBLE_EQ(clock.Time(2.3, 0.0), 2.3); // ... and one that does not increase is none
  EXPECT_DOUBLE_EQ(clock.Time(2.5, 1.0), 2.5); // the mapping starts anew
  EXPECT_DOUBLE_EQ(clock.Time(2.6, 1.2), 2.7);
}

TEST(StreamTime, APtsJumpStartsTheMappingAnew) {
  StreamTime clock;
  EXPECT_DOUBLE_EQ(clock.Time(10.0, 100.0), 10.0);
  EXPECT_DOUBLE_EQ(clock.Time(10.04, 100.04), 10.04);
  // The PTS jumps 60 s ahead, beyond kMaxSkewS: the time goes on by the arrivals' step.
  EXPECT_DOUBLE_EQ(clock.Time(10.08, 160.08), 10.08);
  EXPECT_DOUBLE_EQ(clock.Time(10.12, 160.12), 10.12);
  // A PTS 4 s ahead of the arrivals is still taken (a backlog is never that long: the skew is bounded).
  StreamTime other;
  EXPECT_DOUBLE_EQ(other.Time(0.0, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(other.Time(0.1, 4.0), 4.0);
}

TEST(StreamTime, APtsAtTheWrongRateNeitherStallsNorGoesBack) {
  // A PTS running 2.5x too fast (a nominal rate that is not the stream's): each step is the PTS's, or
  // the arrivals' where the mapping starts anew (every kMaxSkewS of drift): the times neither stall nor
  // jump, and between restarts they keep the PTS's one scale (a constant-velocity prediction's need).
  StreamTime clock;
  double last = clock.Time(0.0, 0.0);
  int restarts = 0;
  for (int i = 1; i < 1000; ++i) {
    const double t = clock.Time(0.1 * i, 0.25 * i);
    const double step = t - last;
    EXPECT_TRUE(std::abs(step - 0.25) < 1e-9 || std::abs(step - 0.1) < 1e-9) << i << ": " << step;
    restarts += std::abs(step - 0.1) < 1e-9 ? 1 : 0;
    last = t;
  }
  EXPECT_EQ(restarts, 999 / 34); // a drift of 0.15 s per frame passes 5 s every 34 frames
}

TEST(StreamTime, TimesCarryOnAcrossConnections) {
  StreamTime clock;
  // The first frame arrived late (in a backlog), so the PTS-based times run 1 s ahead of the arrivals.
  EXPECT_DOUBLE_EQ(clock.Time(0.0, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(clock.Time(0.2, 1.2), 1.2);
  // A new connection 0.3 s later, its PTS from 0 again: the time goes on by the 0.3 s between arrivals
  // (the outage is kept; its arrival time, 0.5, would go back), then on the new connection's PTS.
  clock.Reconnected();
  EXPECT_DOUBLE_EQ(clock.Time(0.5, 0.0), 1.5);
  EXPECT_DOUBLE_EQ(clock.Time(0.54, 0.04), 1.54);
}

} // namespace
} // namespace ptzmr::io_internal
