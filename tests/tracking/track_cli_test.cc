// `ptzmr track` on a live RTSP stream served on 127.0.0.1 by Debian's GStreamer RTSP server
// (testing/rtsp_server.h, as in tests/io/video_source_test.cc, here fed with rendered frames of the
// built-in scene): poses come out `tracked` and accurate; a stream killed midway and restarted is
// reconnected to and tracked again; Ctrl-C during a reconnection ends the run at once.
//
// The stream loops a palindrome of a slow move (forward then backward, so the loop is seamless) at
// 25 frames/s, H.264 at 640 × 360. Live mode drops frames when behind, so stream frames do not map to
// rendered frames by number: each tracked pose is compared with the nearest pose of the rendered move
// in pan, tilt and focal length together (the move advances ≈ 0.2° pan per frame, so the nearest one
// is the true one for any error below 0.1°; nearest by pan alone would report a pan error as tilt and
// focal errors: the issue-4 flake's "1.2° tilt, 6 % focal" was a pose 4.5° off in pan).
#include "ptzmr/features/sift.h"
#include "ptzmr/geometry/angles.h"
#include "ptzmr/io/dataset.h"
#include "ptzmr/map/map_file.h"
#include "ptzmr/synth/builtin_scene.h"
#include "ptzmr/synth/view_render.h"
#include "testing/child_process.h"
#include "testing/exact_view_map.h"
#include "testing/rtsp_server.h"
#include "testing/testing.h"

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fcntl.h>
#include <fstream>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <poll.h>
#include <regex>
#include <signal.h>
#include <sstream>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

namespace ptzmr {
namespace {

using ptzmr::testing::TempDir;
namespace fs = std::filesystem;

constexpr int kWidth = 640, kHeight = 360, kMoveFrames = 60;
// The still view streamed before the cut in the reconnection test: the move's frame 28 (−0.3° pan).
// The restarted stream begins at the move's frame 0 (−6° pan): the facade's windows repeat every
// ≈ 4.5° of pan, so around the old pose the new view's windows meet their neighbours' key-rays.
constexpr int kStillFrame = 28;

// A child process (argv[0] a full path), killed by its pid when the object goes. stdout goes to a pipe
// (FirstLine) or a file, stderr to a file or /dev/null.
using ptzmr::testing::ChildProcess;

// Serves FOLDER/f%05d.jpg in a loop at 25 frames/s as H.264 on rtsp://127.0.0.1:PORT/live for 40 s.
ptzmr::testing::RtspServerOptions FramesStream() {
  ptzmr::testing::RtspServerOptions options;
  options.launch = "multifilesrc location=\"{media}/f%05d.jpg\" loop=true caps=image/jpeg,framerate=25/1 ! "
                   "jpegdec ! videoconvert ! video/x-raw,format=I420 ! "
                   "x264enc tune=zerolatency speed-preset=ultrafast key-int-max=25 bitrate=4000 ! "
                   "rtph264pay name=pay0 pt=96 config-interval=1";
  options.mount = "/live";
  options.lifetime_s = 40.0;
  return options;
}

struct StreamScene {
  TempDir dir;
  fs::path map, frames, still;
  std::vector<PtzPose> move; // the rendered poses
};

// Map from exact view poses around the move, frames of the move forward then backward.
void MakeStreamScene(StreamScene* s) {
  const cv::Mat panorama = MakeBuiltinPanorama(2048, 7);
  const CameraIntrinsics camera = CameraIntrinsics::Centered(kWidth, kHeight);
  PtzMap map;
  map.camera = camera;
  map.keyrays =
      ptzmr::testing::KeyRaysOfExactViews(panorama, camera, {-24.0, -8.0, 8.0, 24.0}, {-14.0, 2.0}, 520.0);
  s->map = s->dir / "map.db";
  SaveMap(s->map, map);
  s->frames = s->dir / "frames";
  fs::create_directories(s->frames);
  for (int i = 0; i < kMoveFrames; ++i) {
    const double u = static_cast<double>(i) / (kMoveFrames - 1);
    s->move.push_back(PtzPose::FromDegrees(-6.0 + 12.0 * u, -7.0 + 3.0 * u, 600.0 + 80.0 * u));
  }
  s->still = s->dir / "still";
  fs::create_directories(s->still);
  for (int k = 0; k < 2 * kMoveFrames; ++k) {
    const int i = k < kMoveFrames ? k : 2 * kMoveFrames - 1 - k;
    char name[32];
    std::snprintf(name, sizeof name, "f%05d.jpg", k);
    cv::imwrite((s->frames / name).string(),
                RenderView(panorama, s->move[static_cast<std::size_t>(i)], camera),
                {cv::IMWRITE_JPEG_QUALITY, 95});
  }
  for (int k = 0; k < 10; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "f%05d.jpg", k);
    fs::copy_file(s->frames / "f00028.jpg", s->still / name);
  }
  static_assert(kStillFrame == 28);
}

std::unique_ptr<ChildProcess> StartTrack(const StreamScene& s, const std::string& url, const fs::path& poses,
                                         const fs::path& err) {
  return std::make_unique<ChildProcess>(
      std::vector<std::string>{ptzmr::testing::PtzmrBinary().string(), "-q", "track", "--map", s.map.string(),
                               "--video", url, "--out", poses.string(), "--read-timeout", "1.5",
                               "--max-reconnects", "8", "--jsonl"},
      s.dir / "stdout.txt", err);
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// Waits (at most timeout_s) until ptzmr track has printed `count` tracked rows on stdout (--jsonl), so
// that a test cuts the stream once the tracker holds a pose, however slow its start on a loaded machine.
bool WaitForTrackedRows(const fs::path& jsonl, int count, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    const std::string text = Slurp(jsonl);
    int n = 0;
    for (std::size_t at = text.find("\"tracked\""); at != std::string::npos;
         at = text.find("\"tracked\"", at + 1))
      ++n;
    if (n >= count)
      return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return false;
}

struct StreamErrors {
  std::vector<double> pan, tilt, focal; // |error| of each tracked row against the nearest move pose
  int tracked = 0;
  std::vector<FramePoseRow> rows; // every row compared, tracked or not, for the failure's trace
};

// |pan|, |tilt| (degrees) and |focal ratio − 1| of a row against a pose.
Eigen::Vector3d RowError(const FramePoseRow& r, const PtzPose& p) {
  return {std::abs(WrapDeg(r.pan_deg - p.pan_deg())), std::abs(r.tilt_deg - p.tilt_deg()),
          std::abs(r.focal_px / p.focal_px - 1.0)};
}

// The move pose nearest to a row in pan, tilt and focal length together (1 % of focal length counted
// as 1°), so that an error in one of them is not hidden by picking another pose for it.
const PtzPose& NearestMovePose(const FramePoseRow& r, const std::vector<PtzPose>& move) {
  const auto distance = [&](const PtzPose& p) {
    const Eigen::Vector3d e = RowError(r, p);
    return e.x() + e.y() + 100.0 * e.z();
  };
  return *std::min_element(move.begin(), move.end(),
                           [&](const PtzPose& a, const PtzPose& b) { return distance(a) < distance(b); });
}

StreamErrors CompareWithMove(const std::vector<FramePoseRow>& rows, const std::vector<PtzPose>& move) {
  StreamErrors e;
  e.rows = rows;
  for (const FramePoseRow& r : rows) {
    if (r.status != PoseStatus::kTracked)
      continue;
    ++e.tracked;
    const Eigen::Vector3d error = RowError(r, NearestMovePose(r, move));
    e.pan.push_back(error.x());
    e.tilt.push_back(error.y());
    e.focal.push_back(error.z());
  }
  return e;
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty())
    return 1e9;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

// Every row with its error against the nearest move pose: the trace a wrong lock needs to be understood,
// printed only when the errors fail.
void PrintRows(const StreamErrors& e, const std::vector<PtzPose>& move) {
  std::printf("frame t_s status inliers pan_deg tilt_deg focal_px | error pan tilt (deg) focal (%%)\n");
  for (const FramePoseRow& r : e.rows) {
    const Eigen::Vector3d error = RowError(r, NearestMovePose(r, move));
    std::printf("%lld %.3f %s %d %.4f %.4f %.2f | %.4f %.4f %.3f\n", r.frame, r.t_s, PoseStatusName(r.status),
                r.inliers, r.pan_deg, r.tilt_deg, r.focal_px, error.x(), error.y(), 100 * error.z());
  }
}

void ExpectAccurate(const StreamErrors& e, const std::vector<PtzPose>& move, const std::string& what) {
  std::printf("%s: %d tracked rows, pan median %.5f p95 %.5f deg, tilt median %.5f p95 %.5f deg, focal "
              "median %.4f %%\n",
              what.c_str(), e.tracked, Quantile(e.pan, 0.5), Quantile(e.pan, 0.95), Quantile(e.tilt, 0.5),
              Quantile(e.tilt, 0.95), 100 * Quantile(e.focal, 0.5));
  EXPECT_LE(Quantile(e.pan, 0.5), 0.01) << what;
  EXPECT_LE(Quantile(e.tilt, 0.5), 0.01) << what;
  EXPECT_LE(Quantile(e.pan, 0.95), 0.03) << what;
  EXPECT_LE(Quantile(e.tilt, 0.95), 0.03) << what;
  EXPECT_LE(Quantile(e.focal, 0.5), 0.001) << what;
  if (::testing::Test::HasFailure())
    PrintRows(e, move);
}

// Rows carry the stream's capture times (src/io/stream_time.h), not their arrival times: from the
// first tracked row to the last, 1/25 s per stream frame. On arrival times a connection's first frames
// come in a burst (30 frames within 0.1 s in a run of the reconnection test), and a constant-velocity
// prediction from them once put the pose one facade window period off (pan 2 deg, 20 inliers).
void ExpectCaptureTimes(const std::vector<FramePoseRow>& rows, const std::string& what) {
  const auto first = std::find_if(rows.begin(), rows.end(),
                                  [](const FramePoseRow& r) { return r.status == PoseStatus::kTracked; });
  ASSERT_NE(first, rows.end()) << what;
  const FramePoseRow& last = rows.back();
  ASSERT_GE(last.frame - first->frame, 25) << what;
  const double per_frame_s = (last.t_s - first->t_s) / static_cast<double>(last.frame - first->frame);
  EXPECT_NEAR(per_frame_s, 0.04, 0.0004) << what << ": frames " << first->frame << "-" << last.frame;
}

// A count from ptzmr track's summary line ("..., 3 dropped, 1 reconnects; ..."), or -1.
int Reported(const std::string& err, const std::string& what) {
  std::smatch m;
  const std::regex pattern("([0-9]+) " + what);
  return std::regex_search(err, m, pattern) ? std::stoi(m[1].str()) : -1;
}

// Each test serves rendered frames on a free port, runs `ptzmr track` on that stream and ends it with
// Ctrl-C; the server and ptzmr track are killed when the test ends, whatever happened.
class TrackRtsp : public ::testing::Test {
protected:
  void SetUp() override {
    setenv("OPENCV_FFMPEG_CAPTURE_OPTIONS", "rtsp_transport;tcp", 1);
    MakeStreamScene(&scene_);
    poses_ = scene_.dir / "poses.csv";
    err_ = scene_.dir / "stderr.txt";
  }

  // Serves `frames` on a free port and starts ptzmr track on it; with tracked_rows > 0, waits (at most
  // 30 s) until it has tracked that many frames. Call through ASSERT_NO_FATAL_FAILURE.
  void StartStreamAndTrack(const fs::path& frames, int tracked_rows = 0) {
    ASSERT_TRUE(server_.Start(frames)) << server_.error();
    track_ = StartTrack(scene_, server_.url(), poses_, err_);
    if (tracked_rows > 0) {
      ASSERT_TRUE(WaitForTrackedRows(scene_.dir / "stdout.txt", tracked_rows, 30.0)) << Slurp(err_);
    }
  }

  struct TrackEnd {
    int status = -1;     // ptzmr track's exit status; -1: killed after the timeout
    double took_s = 0.0; // from Ctrl-C to its exit
    std::string log;     // its stderr
  };
  // Ctrl-C to ptzmr track, then up to timeout_s for its exit.
  TrackEnd InterruptTrack(double timeout_s) {
    TrackEnd end;
    const auto start = std::chrono::steady_clock::now();
    end.status = track_->Stop(SIGINT, timeout_s);
    end.took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    end.log = Slurp(err_);
    return end;
  }

  StreamScene scene_;
  fs::path poses_, err_;
  ptzmr::testing::RtspServer server_{FramesStream()};
  std::unique_ptr<ChildProcess> track_; // declared last: killed first, before the server
};

TEST_F(TrackRtsp, PosesALiveStreamAsTracked) {
  ASSERT_NO_FATAL_FAILURE(StartStreamAndTrack(scene_.frames));
  std::this_thread::sleep_for(std::chrono::seconds(6));
  const TrackEnd end = InterruptTrack(15.0);
  EXPECT_EQ(end.status, 0) << end.log; // interrupted: the poses read are written
  const std::string& log = end.log;
  EXPECT_NE(log.find("interrupted"), std::string::npos) << log;
  ASSERT_TRUE(fs::exists(poses_)) << log;
  const std::vector<FramePoseRow> rows = ReadFramePoses(poses_);
  ASSERT_GE(rows.size(), 50u) << log; // ≈ 25 frames/s for the seconds after the connection
  for (std::size_t i = 1; i < rows.size(); ++i)
    EXPECT_EQ(rows[i].frame, rows[i - 1].frame + 1);
  // Frames dropped because the tracker was behind (a loaded machine) get `predicted` rows; every
  // delivered frame after the first few must be tracked.
  const int dropped = Reported(log, "dropped");
  ASSERT_GE(dropped, 0) << log;
  const StreamErrors e = CompareWithMove(rows, scene_.move);
  EXPECT_GE(e.tracked, 40) << log;
  EXPECT_GE(e.tracked, static_cast<int>(rows.size()) - dropped - 3) << log;
  ExpectAccurate(e, scene_.move, "live stream");
  ExpectCaptureTimes(rows, "live stream");
}

// The rows after the reconnection: those after the longest pause in time (the server is down for a
// second, and the restarted stream's frames continue the numbering without a gap).
std::vector<FramePoseRow> RowsAfterTheCut(const std::vector<FramePoseRow>& rows, double* pause_s) {
  std::size_t cut = 1;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    if (rows[i].t_s - rows[i - 1].t_s > rows[cut].t_s - rows[cut - 1].t_s)
      cut = i;
  }
  *pause_s = rows.size() > 1 ? rows[cut].t_s - rows[cut - 1].t_s : 0.0;
  return {rows.begin() + static_cast<std::ptrdiff_t>(std::min(cut, rows.size())), rows.end()};
}

// Before the cut the stream shows one still view; the restarted stream begins one window period of the
// facade away from it (kStillFrame). The first tracked row after the reconnection must be that new
// view, not the old pose's neighbourhood matched to the neighbouring windows (issue 4's flake: before
// the fix every run of this test gave that row 4.46° off in pan with 20 inliers).
TEST_F(TrackRtsp, ReconnectsAfterTheStreamIsKilledAndTracksAgain) {
  ASSERT_NO_FATAL_FAILURE(StartStreamAndTrack(scene_.still, 5));
  server_.Kill(); // midway: the tracker sees the stream stop
  std::this_thread::sleep_for(std::chrono::seconds(1));
  ASSERT_TRUE(server_.Start(scene_.frames, server_.port())) << server_.error(); // the same port
  std::this_thread::sleep_for(std::chrono::seconds(5));
  const TrackEnd end = InterruptTrack(15.0);
  EXPECT_EQ(end.status, 0) << end.log;
  const std::string& log = end.log;
  EXPECT_GE(Reported(log, "reconnects"), 1) << log;
  ASSERT_TRUE(fs::exists(poses_)) << log;
  const std::vector<FramePoseRow> rows = ReadFramePoses(poses_);
  ASSERT_GE(rows.size(), 60u) << log;
  for (std::size_t i = 1; i < rows.size(); ++i)
    EXPECT_EQ(rows[i].frame, rows[i - 1].frame + 1);

  double pause_s = 0.0;
  const std::vector<FramePoseRow> after = RowsAfterTheCut(rows, &pause_s);
  EXPECT_GE(pause_s, 0.9) << "no pause in time where the server was down\n" << log;
  const std::vector<FramePoseRow> before(rows.begin(),
                                         rows.end() - static_cast<std::ptrdiff_t>(after.size()));
  const PtzPose& still = scene_.move[kStillFrame];
  int still_tracked = 0;
  for (const FramePoseRow& r : before) {
    if (r.status != PoseStatus::kTracked)
      continue;
    ++still_tracked;
    const Eigen::Vector3d e = RowError(r, still);
    EXPECT_LT(std::max(e.x(), e.y()), 0.03) << "frame " << r.frame;
  }
  EXPECT_GE(still_tracked, 5) << log;

  // The restarted stream's first frames are the move's first ones: the first tracked row is near its start.
  const auto first = std::find_if(after.begin(), after.end(),
                                  [](const FramePoseRow& r) { return r.status == PoseStatus::kTracked; });
  ASSERT_NE(first, after.end()) << log;
  const Eigen::Vector3d first_error = RowError(*first, NearestMovePose(*first, scene_.move));
  std::printf("first tracked row after the reconnection (frame %lld, %d inliers): pan %.2f°, error pan %.4f° "
              "tilt %.4f° focal %.3f %%\n",
              first->frame, first->inliers, first->pan_deg, first_error.x(), first_error.y(),
              100 * first_error.z());
  EXPECT_LT(first_error.x(), 0.05) << "tracked at a wrong pose after the reconnection";
  EXPECT_LT(first_error.y(), 0.05);
  EXPECT_LT(first_error.z(), 0.005);
  EXPECT_LT(first->pan_deg, -1.5) << "the restarted stream begins at -6° pan, the still view is at -0.3°";

  // Afterwards the move is tracked (rows of dropped frames are `predicted`, so count, not a ratio: ≈ 80
  // of ≈ 125 rows on a quiet machine, 9 at 6 tracked frames/s under a load average of 9), up to the end
  // of the run.
  const StreamErrors e = CompareWithMove(after, scene_.move);
  EXPECT_GE(e.tracked, 8) << log;
  // Under any load: every frame after the cut that was not dropped is tracked, but the first few
  // (relocalisation). `dropped` counts the whole run, so this bound is never too strict.
  const int dropped = Reported(log, "dropped");
  ASSERT_GE(dropped, 0) << log;
  EXPECT_GE(e.tracked, static_cast<int>(after.size()) - dropped - 5) << log;
  const auto last_tracked = std::find_if(
      after.rbegin(), after.rend(), [](const FramePoseRow& r) { return r.status == PoseStatus::kTracked; });
  ASSERT_NE(last_tracked, after.rend());
  EXPECT_LT(after.back().t_s - last_tracked->t_s, 1.0) << log;
  ExpectAccurate(e, scene_.move, "after the reconnection");
  ExpectCaptureTimes(after, "after the reconnection");
}

// Ctrl-C while the stream is gone and ptzmr track waits to reconnect (backoffs of up to 8 s, opens of
// up to 10 s): it stops at once (0.1 s polls, the threads joined) and writes the poses read.
TEST_F(TrackRtsp, InterruptedWhileReconnectingEndsAtOnce) {
  ASSERT_NO_FATAL_FAILURE(StartStreamAndTrack(scene_.still, 5));
  server_.Kill();                                               // for good
  std::this_thread::sleep_for(std::chrono::milliseconds(3500)); // read timeout 1.5 s, then backoffs
  const TrackEnd end = InterruptTrack(5.0);
  const std::string& log = end.log;
  EXPECT_EQ(end.status, 0) << log;
  EXPECT_LT(end.took_s, 2.5) << log; // without the cancellation: all 8 attempts, 40 s of backoff
  EXPECT_NE(log.find("reconnecting"), std::string::npos) << log;
  EXPECT_NE(log.find("interrupted"), std::string::npos) << log;
  ASSERT_TRUE(fs::exists(poses_)) << log;
  EXPECT_GE(ReadFramePoses(poses_).size(), 5u) << log;
}

} // namespace
} // namespace ptzmr
