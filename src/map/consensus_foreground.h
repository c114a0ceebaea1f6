// Private to the map layer: per-frame foreground masks for the consensus backgrounds (consensus.h).
#pragma once

#include <opencv2/core.hpp>

namespace ptzmr::consensus_internal {

struct ForegroundGrowth {
  int step = 12;        // largest channel step (8-bit levels) between 4-neighbours of one region
  int min_part_px = 30; // smallest part of another colour that joins (smaller ones are texture)
  int join_rounds = 2;  // rounds of parts joining (a person's head joins through the shirt)
  int gap_px = 0;       // a part continues across up to gap_px pixels of its colour outside `alone`
  int reach_px = 0;     // then the pixels within reach_px of the mask through `grow` are added
};

// One frame's foreground (CV_8U) by seeded region growing (Adams & Bischof, PAMI 1994) as
// hysteresis. From `seeds` (the frame is outvoted there) it grows through 4-neighbours in `grow` (the
// frame disagrees with another own frame) while the frame's colour continues (≤ step). The parts of
// an occluder of another colour (the black wheels of a coloured car, a person's shirt) often lie on
// another frame's occluder, where nothing outvotes them: each colour-continuous part of `alone` (the
// frame agrees with no other own frame) of at least min_part_px pixels that comes within two pixels
// of the foreground (a blurred edge between two colours is a part of its own) joins it; a part
// continues across short gaps of its colour where the frame agrees with another by chance (a black
// wheel over a dark shadow of the scene). The reach
// (a geodesic dilation) covers, for the rejection of seeds, the places where such a part agrees by
// chance with another frame's occluder. `frame` is CV_8UC3; the masks are CV_8U of its size.
cv::Mat GrowForeground(const cv::Mat& seeds, const cv::Mat& grow, const cv::Mat& alone, const cv::Mat& frame,
                       const ForegroundGrowth& growth);

} // namespace ptzmr::consensus_internal
