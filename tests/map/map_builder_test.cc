// The map builder end to end: `ptzmr synth` renders data sets from the real panoramas (occluders,
// sensor noise, JPEG, approximate readings); `ptzmr map` builds the map; the view poses are compared
// with the truth (aligned errors, CONVENTIONS §6). And bad input: missing, corrupt and featureless
// views, views with no overlap.
#include "ptzmr/geometry/angles.h"
#include "ptzmr/io/dataset.h"
#include "ptzmr/map/consensus.h"
#include "ptzmr/map/map_builder.h"
#include "ptzmr/map/map_file.h"
#include "ptzmr/synth/view_render.h"
#include "ptzmr/util/error.h"
#include "testing/testing.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <functional>
#include <gtest/gtest.h>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <regex>

namespace ptzmr {
namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct PoseErrors {
  std::size_t compared = 0;
  double pan_median = 0, pan_max = 0, tilt_median = 0, tilt_max = 0, focal_median = 0, focal_max = 0;
  double pan_offset = 0;
};

PoseErrors AlignedErrors(const std::vector<ViewPoseRow>& estimate, const std::vector<ViewPoseRow>& truth) {
  std::map<std::string, ViewPoseRow> by_name;
  for (const auto& t : truth)
    by_name[t.view] = t;
  std::vector<double> pan_diff;
  for (const auto& e : estimate)
    pan_diff.push_back(WrapDeg(e.pan_deg - by_name.at(e.view).pan_deg));
  PoseErrors out;
  out.pan_offset = Median(pan_diff);
  std::vector<double> pan, tilt, focal;
  for (const auto& e : estimate) {
    const ViewPoseRow& t = by_name.at(e.view);
    pan.push_back(std::abs(WrapDeg(e.pan_deg - t.pan_deg - out.pan_offset)));
    tilt.push_back(std::abs(e.tilt_deg - t.tilt_deg));
    focal.push_back(std::abs(e.focal_px / t.focal_px - 1.0));
  }
  out.compared = pan.size();
  out.pan_median = Median(pan), out.pan_max = *std::max_element(pan.begin(), pan.end());
  out.tilt_median = Median(tilt), out.tilt_max = *std::max_element(tilt.begin(), tilt.end());
  out.focal_median = Median(focal), out.focal_max = *std::max_element(focal.begin(), focal.end());
  return out;
}

// A small data set by `ptzmr synth`: 640 × 360 views at f ≈ 600 px, three frames each with people and
// cars, readings with 0.5° / 3 % noise.
void Synthesize(const std::string& panorama, const std::filesystem::path& out, std::uint32_t seed) {
  const testing::RunResult r = testing::RunPtzmr({"-q",
                                                  "synth",
                                                  "--panorama",
                                                  testing::SharedData("panoramas/" + panorama).string(),
                                                  "--out",
                                                  out.string(),
                                                  "--no-live",
                                                  "--bg-width",
                                                  "640",
                                                  "--bg-height",
                                                  "360",
                                                  "--bg-focal",
                                                  "600",
                                                  "--pan-min",
                                                  "-60",
                                                  "--pan-max",
                                                  "60",
                                                  "--tilt-min",
                                                  "-30",
                                                  "--tilt-max",
                                                  "12",
                                                  "--frames-per-view",
                                                  "3",
                                                  "--seed",
                                                  std::to_string(seed)});
  ASSERT_EQ(r.exit_code, 0) << r.err;
}

// Occluder blobs: pixels where `image` differs from the clean render by more than 40 grey levels,
// inside `mask`, grouped into 8-connected blobs of at least min_area pixels (people and cars at this
// size cover 50–400 px; noise, JPEG and blending differ by a few levels).
int OccluderBlobs(const cv::Mat& image, const cv::Mat& clean, const cv::Mat& mask, int min_area) {
  cv::Mat grey_image, grey_clean, diff, bad;
  cv::cvtColor(image, grey_image, cv::COLOR_BGR2GRAY);
  cv::cvtColor(clean, grey_clean, cv::COLOR_BGR2GRAY);
  cv::absdiff(grey_image, grey_clean, diff);
  cv::threshold(diff, bad, 40, 255, cv::THRESH_BINARY);
  bad.setTo(0, mask == 0);
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(bad, labels, stats, centroids, 8);
  int blobs = 0;
  for (int i = 1; i < n; ++i)
    blobs += stats.at<int>(i, cv::CC_STAT_AREA) >= min_area ? 1 : 0;
  return blobs;
}

// Pixels of view `view` whose ray some frame of some view saw clean (within the blob threshold of its
// own clean render in every channel, away from an occluder's edge), through the exact warp at the truth
// poses. Where every frame that saw a ray had an occluder on it (cars crowd the ground strip of low corner
// views) no method can know the scene, so the check leaves those pixels out (and bounds how many there are).
cv::Mat SeenClean(const ViewPoseRow& view, const std::vector<ViewPoseRow>& truth,
                  const std::map<std::string, std::vector<std::string>>& files, const cv::Mat& source,
                  const std::filesystem::path& views_dir, const CameraIntrinsics& intrinsics) {
  const PtzPose to = PtzPose::FromDegrees(view.pan_deg, view.tilt_deg, view.focal_px);
  cv::Mat seen = cv::Mat::zeros(intrinsics.height, intrinsics.width, CV_8U);
  for (const ViewPoseRow& w : truth) {
    const PtzPose from = PtzPose::FromDegrees(w.pan_deg, w.tilt_deg, w.focal_px);
    const cv::Mat clean = RenderView(source, from, intrinsics);
    for (const std::string& file : files.at(w.view)) {
      // Clean in every channel: a grey car on beige grass is no view of the grass.
      cv::Mat diff, largest, ok;
      cv::absdiff(cv::imread((views_dir / file).string(), cv::IMREAD_COLOR), clean, diff);
      std::vector<cv::Mat> channels;
      cv::split(diff, channels);
      largest = cv::max(channels[0], cv::max(channels[1], channels[2]));
      cv::erode(largest <= 40, ok, cv::Mat(), cv::Point(-1, -1), 2);
      cv::Mat ok3, warped, valid;
      cv::cvtColor(ok, ok3, cv::COLOR_GRAY2BGR);
      WarpBetweenViews(ok3, from, to, intrinsics, &warped, &valid);
      cv::Mat warped_ok;
      cv::extractChannel(warped, warped_ok, 0);
      seen |= (warped_ok > 127) & valid;
    }
  }
  return seen;
}

// The map's panorama holds no occluder where the view had ≥ 3 frames: each view is rendered from the
// map's panorama at the map's pose and compared with the clean render of the source panorama at the
// truth pose (the frames themselves, with their people and cars, must fail the same check), where
// some frame saw the ray clean (SeenClean).
void CheckNoOccluderLeft(const std::string& panorama, const std::filesystem::path& views_dir,
                         const std::filesystem::path& map_panorama_png, const std::vector<ViewPoseRow>& poses,
                         const std::vector<ViewPoseRow>& truth) {
  const cv::Mat source = cv::imread(testing::SharedData("panoramas/" + panorama).string(), cv::IMREAD_COLOR);
  const cv::Mat built = cv::imread(map_panorama_png.string(), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(source.empty());
  ASSERT_EQ(built.channels(), 4);
  const CameraIntrinsics intrinsics = CameraIntrinsics::Centered(640, 360);
  std::map<std::string, ViewPoseRow> estimate;
  for (const auto& p : poses)
    estimate[p.view] = p;
  std::map<std::string, std::string> first_frame;
  std::map<std::string, std::vector<std::string>> files;
  for (const ViewRow& row : ReadViews(views_dir / "views.csv")) {
    first_frame.emplace(row.view, row.file);
    files[row.view].push_back(row.file);
  }
  int frame_blobs = 0, panorama_blobs = 0, unseen_blobs = 0;
  double unseen_px = 0.0, covered_px = 0.0;
  for (const ViewPoseRow& t : truth) {
    const ViewPoseRow& e = estimate.at(t.view);
    const cv::Mat clean =
        RenderView(source, PtzPose::FromDegrees(t.pan_deg, t.tilt_deg, t.focal_px), intrinsics);
    const cv::Mat rendered =
        RenderView(built, PtzPose::FromDegrees(e.pan_deg, e.tilt_deg, e.focal_px), intrinsics);
    std::vector<cv::Mat> channels;
    cv::split(rendered, channels);
    cv::Mat covered;
    cv::erode(channels[3] == 255, covered, cv::Mat(), cv::Point(-1, -1), 2);
    cv::Mat bgr;
    cv::cvtColor(rendered, bgr, cv::COLOR_BGRA2BGR);
    const cv::Mat seen = SeenClean(t, truth, files, source, views_dir, intrinsics);
    panorama_blobs += OccluderBlobs(bgr, clean, covered & seen, 20);
    unseen_blobs += OccluderBlobs(bgr, clean, covered & ~seen, 20);
    unseen_px += cv::countNonZero(covered & ~seen);
    covered_px += cv::countNonZero(covered);

    const cv::Mat frame = cv::imread((views_dir / first_frame.at(t.view)).string(), cv::IMREAD_COLOR);
    frame_blobs += OccluderBlobs(frame, clean, cv::Mat(frame.size(), CV_8U, cv::Scalar(255)), 20);
  }
  std::printf("occluder blobs against the clean render: %d in the first frames, %d in the panorama (and "
              "%d where no frame saw the scene clean: %.2f %% of the pixels)\n",
              frame_blobs, panorama_blobs, unseen_blobs, 100.0 * unseen_px / covered_px);
  EXPECT_GE(frame_blobs, static_cast<int>(truth.size())) << "the check must see the occluders of the frames";
  EXPECT_LT(unseen_px, 0.01 * covered_px) << "rays no frame saw clean must stay rare";
  EXPECT_EQ(panorama_blobs, 0);
}

// The issue's targets (aligned): median ≤ 0.005° pan and tilt, max ≤ 0.02°, focal median ≤ 0.03 %,
// every view kept, and no occluder left in the panorama (CheckNoOccluderLeft). Measured with the match
// refinement (match_refine.h) over seeds 1–8 of this set-up: see the README's map status.
void CheckEndToEnd(const std::string& panorama, std::uint32_t seed) {
  testing::TempDir tmp;
  ASSERT_NO_FATAL_FAILURE(Synthesize(panorama, tmp / "data", seed));
  const auto views = tmp / "data" / "background";
  const testing::RunResult r = testing::RunPtzmr(
      {"-q", "map", "--views", views.string(), "--out", (tmp / "scene.map").string(), "--panorama",
       (tmp / "pano.png").string(), "--poses-out", (tmp / "poses.csv").string(), "--timings"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // --timings: the panorama's sub-stages on standard error (quiet or not).
  EXPECT_TRUE(std::regex_search(r.err, std::regex(R"(panorama \d+x\d+, \d+ pieces: [0-9.]+ s \(layout )")))
      << r.err;
  std::printf("%s", r.out.c_str());
  const std::vector<ViewPoseRow> truth = ReadViewPoses(views / "truth.csv");
  const std::vector<ViewPoseRow> poses = ReadViewPoses(tmp / "poses.csv");
  ASSERT_GE(truth.size(), 8u);
  ASSERT_EQ(poses.size(), truth.size()) << "every view kept";
  const PoseErrors e = AlignedErrors(poses, truth);
  std::printf("%s: %zu views, aligned pan median %.5f max %.5f deg, tilt median %.5f max %.5f deg, focal "
              "median %.4f %% max %.4f %%, offset %.3f deg\n",
              panorama.c_str(), e.compared, e.pan_median, e.pan_max, e.tilt_median, e.tilt_max,
              100.0 * e.focal_median, 100.0 * e.focal_max, e.pan_offset);
  EXPECT_LE(e.pan_median, 0.005);
  EXPECT_LE(e.tilt_median, 0.005);
  EXPECT_LE(e.focal_median, 0.0003);
  EXPECT_LE(e.pan_max, 0.02);
  EXPECT_LE(e.tilt_max, 0.02);
  EXPECT_LT(std::abs(e.pan_offset), 0.5); // the gauge follows readings of 0.5° noise

  // The map file holds what track and render need.
  const PtzMap map = LoadMap(tmp / "scene.map");
  EXPECT_EQ(map.views.size(), truth.size());
  EXPECT_GT(map.keyrays.size(), 1000u);
  EXPECT_EQ(map.camera.width, 640);
  EXPECT_EQ(map.panorama.cols, 2 * map.panorama.rows);
  const cv::Mat png = cv::imread((tmp / "pano.png").string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(png.channels(), 4);
  CheckNoOccluderLeft(panorama, views, tmp / "pano.png", poses, truth);
}

// Pannellum's cars are large against the low views, and two of them often overlap in two of a view's
// three frames: there the black wheels of both (or bodies of one colour) agree and outvote the one
// clean frame, or no two frames agree. The per-frame foreground masks and the seam labelling of the
// consensus (consensus.h) take the clean frame there (12 blobs of 20–700 px with the per-pixel mode
// and region scores before them; the 10-view set of it, seed 3, stays at 0).
TEST(MapBuilder, NoOccluderLeftInThePannellumPanorama) {
  CheckEndToEnd("pannellum-examplepano.jpg", 5);
}

// The consensus backgrounds (consensus.h) remove what the per-view median keeps where two of a
// view's three frames have people or cars at one place (28 blobs over the 8 views with the median
// alone, 4 with the plain consensus of neighbouring backgrounds, 0 now), and seams avoid what stays
// doubtful. The pose targets are checked on the same run.
TEST(MapBuilder, NoOccluderLeftInThePanorama) {
  CheckEndToEnd("aframe-puydesancy.jpg", 6);
}

// Hand-made data sets for bad input: views rendered from the real panorama.
class MapBuilderInput : public ::testing::Test {
protected:
  static const cv::Mat& Panorama() { return testing::SharedPanorama("pannellum-examplepano.jpg"); }
  void AddView(const std::string& name, const cv::Mat& image, std::optional<double> pan_deg = {},
               std::optional<double> tilt_deg = {}) {
    const std::string file = name + ".png";
    cv::imwrite((dir() / file).string(), image);
    rows_.push_back({name, file, pan_deg, tilt_deg, std::optional<double>(600.0)});
  }
  cv::Mat Render(double pan_deg, double tilt_deg) const {
    return RenderView(Panorama(), PtzPose::FromDegrees(pan_deg, tilt_deg, 600.0),
                      CameraIntrinsics::Centered(640, 360));
  }
  std::filesystem::path dir() const { return tmp_.path(); }
  void WriteCsv() { WriteViews(dir() / "views.csv", rows_); }
  MapBuildOptions Options() const {
    MapBuildOptions o;
    o.make_panorama = false;
    return o;
  }
  testing::TempDir tmp_;
  std::vector<ViewRow> rows_;
};

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST_F(MapBuilderInput, MissingFileIsNamed) {
  AddView("a", Render(0, -5), 0.0, -5.0);
  rows_.push_back({"b", "nowhere.jpg", 20.0, -5.0, 600.0});
  WriteCsv();
  const std::string message = ErrorOf([&] { BuildMap(dir(), Options()); });
  EXPECT_NE(message.find("nowhere.jpg"), std::string::npos) << message;
}

TEST_F(MapBuilderInput, CorruptFileIsNamed) {
  AddView("a", Render(0, -5), 0.0, -5.0);
  std::ofstream(dir() / "broken.jpg") << "this is not a JPEG";
  rows_.push_back({"b", "broken.jpg", 20.0, -5.0, 600.0});
  WriteCsv();
  const std::string message = ErrorOf([&] { BuildMap(dir(), Options()); });
  EXPECT_NE(message.find("broken.jpg"), std::string::npos) << message;
}

TEST_F(MapBuilderInput, FeaturelessViewIsLeftOutByName) {
  AddView("left", Render(-15, -5), -15.0, -5.0);
  AddView("mid", Render(0, -5), 0.0, -5.0);
  AddView("right", Render(15, -5), 15.0, -5.0);
  AddView("wall", cv::Mat(360, 640, CV_8UC3, cv::Scalar(240, 240, 240)), 30.0, -5.0);
  WriteCsv();
  const MapBuildReport report = BuildMap(dir(), Options());
  ASSERT_EQ(report.dropped_views.size(), 1u);
  EXPECT_EQ(report.dropped_views[0].rfind("wall: featureless", 0), 0u) << report.dropped_views[0];
  ASSERT_EQ(report.map.views.size(), 3u);
  EXPECT_NEAR(report.map.views[2].pose.pan_deg() - report.map.views[0].pose.pan_deg(), 30.0, 0.02);
}

TEST_F(MapBuilderInput, ViewWithoutOverlapIsLeftOutByName) {
  AddView("a", Render(0, -5)); // no readings: every pair is tried
  AddView("b", Render(15, -5));
  AddView("far", Render(170, -5));
  WriteCsv();
  const MapBuildReport report = BuildMap(dir(), Options());
  ASSERT_EQ(report.dropped_views.size(), 1u);
  EXPECT_EQ(report.dropped_views[0].rfind("far: no verified overlap", 0), 0u) << report.dropped_views[0];
  EXPECT_EQ(report.map.views.size(), 2u);
}

TEST_F(MapBuilderInput, NoOverlapAtAllIsAClearError) {
  AddView("a", Render(0, -5), 0.0, -5.0);
  AddView("b", Render(120, -5), 120.0, -5.0);
  WriteCsv();
  const std::string message = ErrorOf([&] { BuildMap(dir(), Options()); });
  EXPECT_NE(message.find("no two views"), std::string::npos) << message;
}

TEST_F(MapBuilderInput, CommandLineReportsBadInputInOneLine) {
  AddView("a", Render(0, -5), 0.0, -5.0);
  rows_.push_back({"b", "nowhere.jpg", 20.0, -5.0, 600.0});
  WriteCsv();
  const testing::RunResult r =
      testing::RunPtzmr({"-q", "map", "--views", dir().string(), "--out", (dir() / "x.map").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.err.rfind("ptzmr map: error: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find("nowhere.jpg"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir() / "x.map"));
}

} // namespace
} // namespace ptzmr
