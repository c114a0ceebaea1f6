#include "ptzmr/io/dataset.h"

#include <gtest/gtest.h>

#include <fstream>

#include "ptzmr/util/error.h"
#include "testing/testing.h"

namespace ptzmr {
namespace {

TEST(Dataset, ViewsRoundTripWithEmptyReadings) {
  testing::TempDir dir;
  std::vector<ViewRow> views = {{"v0", "v0_0.jpg", 1.5, -2.0, 800.0}, {"v0", "v0_1.jpg", {}, {}, {}}};
  WriteViews(dir / "views.csv", views);
  const auto back = ReadViews(dir / "views.csv");
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[0].file, "v0_0.jpg");
  EXPECT_EQ(*back[0].pan_deg, 1.5);
  EXPECT_FALSE(back[1].pan_deg.has_value());
  EXPECT_FALSE(back[1].focal_px.has_value());
}

TEST(Dataset, PosesRoundTripWithStatus) {
  testing::TempDir dir;
  std::vector<FramePoseRow> rows = {{0, 0.0, 1, 2, 900, 50, PoseStatus::kTracked},
                                    {1, 0.04, 1.1, 2, 901, 0, PoseStatus::kPredicted},
                                    {2, 0.08, 1.2, 2, 902, 0, PoseStatus::kLost}};
  WritePoses(dir / "poses.csv", rows);
  const auto back = ReadFramePoses(dir / "poses.csv");
  ASSERT_EQ(back.size(), 3u);
  EXPECT_EQ(back[1].status, PoseStatus::kPredicted);
  EXPECT_EQ(back[2].status, PoseStatus::kLost);
  EXPECT_EQ(back[0].inliers, 50);
  EXPECT_DOUBLE_EQ(back[2].focal_px, 902);
}

TEST(Dataset, TrajectoryErrors) {
  testing::TempDir dir;
  std::ofstream(dir / "missing.csv") << "frame,pan_deg,tilt_deg\n0,1,2\n";
  EXPECT_THROW(ReadTrajectory(dir / "missing.csv"), Error);
  std::ofstream(dir / "nan.csv") << "frame,pan_deg,tilt_deg,focal_px\n0,1,x,900\n";
  EXPECT_THROW(ReadTrajectory(dir / "nan.csv"), Error);
  std::ofstream(dir / "order.csv") << "frame,pan_deg,tilt_deg,focal_px\n10,1,2,900\n5,1,2,900\n";
  EXPECT_THROW(ReadTrajectory(dir / "order.csv"), Error);
}

TEST(Dataset, ReadsTheRealTrajectories) {
  const auto rows = ReadTrajectory(testing::SharedData("trajectories/basketball-seq1.csv"));
  ASSERT_GT(rows.size(), 10u);
  EXPECT_EQ(rows[1].frame - rows[0].frame, 10);
  EXPECT_GT(rows[0].focal_px, 500.0);
}

}  // namespace
}  // namespace ptzmr
