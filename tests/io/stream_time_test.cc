// Frame times of a live stream from its presentation times (src/io/stream_time.h): a burst keeps its
// capture spacing, streams without usable PTS fall back to arrival times, times never go back.
#include "../../src/io/stream_time.h" // io internals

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
  // The PTS jumps 60 s ahead: beyond kMaxSkewS of the arrival clock, so the arrival time is taken.
  EXPECT_DOUBLE_EQ(clock.Time(10.08, 160.08), 10.08);
  EXPECT_DOUBLE_EQ(clock.Time(10.12, 160.12), 10.12);
  // A PTS 4 s ahead of the arrivals is still taken (a backlog is never that long: the skew is bounded).
  StreamTime other;
  EXPECT_DOUBLE_EQ(other.Time(0.0, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(other.Time(0.1, 4.0), 4.0);
}

TEST(StreamTime, TimesNeverGoBackAcrossConnections) {
  StreamTime clock;
  // The first frame arrived late (in a backlog), so the PTS-based times run ahead of the arrivals.
  EXPECT_DOUBLE_EQ(clock.Time(0.0, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(clock.Time(0.2, 1.2), 1.2);
  // A new connection whose first frame arrives at 0.5 s, before the last time given: 1 ms on.
  clock.Reconnected();
  EXPECT_DOUBLE_EQ(clock.Time(0.5, 0.0), 1.201);
  EXPECT_DOUBLE_EQ(clock.Time(1.5, 1.0), 1.5); // then its own mapping (arrival 0.5 at PTS 0)
}

} // namespace
} // namespace ptzmr::io_internal
