// `ptzmr synth` through the command line: a small run, and bad input that must fail cleanly.
#include "ptzmr/io/dataset.h"
#include "testing/testing.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>

namespace ptzmr {
namespace {

namespace fs = std::filesystem;

// Small sizes so a run takes a second or two.
std::vector<std::string> SmallArgs(const fs::path& out) {
  return {"synth", "--out",         out.string(), "--builtin-width",
          "512",   "--bg-width",    "96",         "--bg-height",
          "64",    "--bg-focal",    "80",         "--pan-min",
          "-40",   "--pan-max",     "40",         "--tilt-min",
          "-20",   "--tilt-max",    "10",         "--frames-per-view",
          "2",     "--frames",      "6",          "--live-width",
          "96",    "--live-height", "64",         "--start-focal",
          "90",    "--focal-min",   "70",         "--focal-max",
          "160",   "--people",      "1",          "--cars",
          "1"};
}

std::vector<std::string> With(std::vector<std::string> args, const std::vector<std::string>& more) {
  args.insert(args.end(), more.begin(), more.end());
  return args;
}

// Exit status ≠ 0, exactly one line on stderr naming the problem, and no data set (nor temporary).
void ExpectCleanFailure(const testing::RunResult& r, const fs::path& out, const std::string& needle) {
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find("ptzmr synth: error:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
  if (fs::exists(out.parent_path())) {
    for (const auto& entry : fs::directory_iterator(out.parent_path()))
      EXPECT_EQ(entry.path().filename().string().find(out.filename().string()), std::string::npos)
          << entry.path();
  }
}

TEST(CmdSynth, HelpDescribesOptions) {
  const testing::RunResult r = testing::RunPtzmr({"synth", "--help"});
  EXPECT_EQ(r.exit_code, 0);
  for (const char* option :
       {"--panorama", "--out", "--trajectory", "--commanded", "--seed", "--frames-per-view", "--pan-noise",
        "--exposure", "--k1", "--supersample", "deg", "px"}) {
    EXPECT_NE(r.out.find(option), std::string::npos) << option;
  }
}

TEST(CmdSynth, SmallRunWritesTheLayout) {
  testing::TempDir tmp;
  // -q is a flag of the program, before the subcommand.
  const testing::RunResult r = testing::RunPtzmr(With({"-q"}, SmallArgs(tmp / "ds")), 120.0);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* file : {"scene.json", "background/views.csv", "background/truth.csv", "live/video.avi",
                           "live/frames.csv", "live/commands.csv", "live/truth.csv"}) {
    EXPECT_TRUE(fs::exists(tmp / "ds" / file)) << file;
  }
  EXPECT_EQ(ReadFramePoses(tmp / "ds/live/truth.csv").size(), 6u);
}

TEST(CmdSynth, UnreadablePanorama) {
  testing::TempDir tmp;
  ExpectCleanFailure(
      testing::RunPtzmr(With(SmallArgs(tmp / "ds"), {"--panorama", (tmp / "none.jpg").string()})), tmp / "ds",
      "none.jpg");
  std::ofstream(tmp / "corrupt.jpg") << "this is not a JPEG";
  ExpectCleanFailure(
      testing::RunPtzmr(With(SmallArgs(tmp / "ds"), {"--panorama", (tmp / "corrupt.jpg").string()})),
      tmp / "ds", "corrupt.jpg");
}

TEST(CmdSynth, BadTrajectory) {
  testing::TempDir tmp;
  std::ofstream(tmp / "missing_column.csv") << "frame,pan_deg,tilt_deg\n0,1,2\n10,2,3\n";
  ExpectCleanFailure(
      testing::RunPtzmr(With(SmallArgs(tmp / "ds"), {"--trajectory", (tmp / "missing_column.csv").string()})),
      tmp / "ds", "focal_px");
  std::ofstream(tmp / "not_a_number.csv") << "frame,pan_deg,tilt_deg,focal_px\n0,1,2,1000\n10,2,abc,1000\n";
  ExpectCleanFailure(
      testing::RunPtzmr(With(SmallArgs(tmp / "ds"), {"--trajectory", (tmp / "not_a_number.csv").string()})),
      tmp / "ds", "not_a_number.csv:3");
}

TEST(CmdSynth, UnwritableOutput) {
  const fs::path out = "/proc/ptzmr_synth_test/ds";
  const testing::RunResult r = testing::RunPtzmr(SmallArgs(out));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST(CmdSynth, ConflictingOptions) {
  testing::TempDir tmp;
  std::ofstream(tmp / "t.csv") << "frame,pan_deg,tilt_deg,focal_px\n0,1,2,1000\n10,2,3,1000\n";
  ExpectCleanFailure(testing::RunPtzmr(With(SmallArgs(tmp / "ds"),
                                            {"--commanded", "--trajectory", (tmp / "t.csv").string()})),
                     tmp / "ds", "exclude");
  ExpectCleanFailure(testing::RunPtzmr(With(SmallArgs(tmp / "ds"), {"--overlap", "2"})), tmp / "ds",
                     "overlap");
}

} // namespace
} // namespace ptzmr
