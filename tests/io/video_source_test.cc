// Video sources: files, folders, truncated/corrupt inputs, and live RTSP/HTTP streams served on
// 127.0.0.1 (Debian's GStreamer RTSP server through python3-gi; python3's http.server), including a
// stream killed midway that the source must reconnect to.
#include "ptzmr/io/dataset.h"
#include "ptzmr/io/video_source.h"
#include "ptzmr/util/error.h"
#include "testing/child_process.h"
#include "testing/rtsp_server.h"
#include "testing/testing.h"

#include <chrono>
#include <fstream>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <thread>

namespace ptzmr {
namespace {

using ptzmr::testing::TempDir;

// A frame whose content encodes its number (a bright bar at x = 10·i), so order can be checked.
cv::Mat NumberedFrame(int i, cv::Size size = {160, 120}) {
  cv::Mat image(size, CV_8UC3, cv::Scalar(30, 30, 30));
  cv::rectangle(image, cv::Rect(10 * i % (size.width - 8), 0, 8, size.height), cv::Scalar(255, 255, 255),
                cv::FILLED);
  return image;
}

int BarColumn(const cv::Mat& image) {
  cv::Mat gray;
  cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  cv::Mat column_sum;
  cv::reduce(gray, column_sum, 0, cv::REDUCE_AVG, CV_64F);
  cv::Point max_loc;
  cv::minMaxLoc(column_sum, nullptr, nullptr, nullptr, &max_loc);
  return max_loc.x;
}

std::filesystem::path WriteVideo(const std::filesystem::path& path, int frames) {
  cv::VideoWriter writer(path.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25.0,
                         cv::Size(160, 120));
  EXPECT_TRUE(writer.isOpened());
  for (int i = 0; i < frames; ++i)
    writer.write(NumberedFrame(i));
  writer.release();
  return path;
}

VideoSourceOptions QuietOptions() {
  VideoSourceOptions options;
  options.quiet = true;
  return options;
}

TEST(VideoSource, ClassifiesInputs) {
  TempDir dir;
  EXPECT_EQ(ClassifyVideoInput("rtsp://127.0.0.1:8554/x"), VideoSourceKind::kStream);
  EXPECT_EQ(ClassifyVideoInput("HTTP://host/a.mjpg"), VideoSourceKind::kStream);
  EXPECT_EQ(ClassifyVideoInput("/dev/video0"), VideoSourceKind::kDevice);
  EXPECT_EQ(ClassifyVideoInput("2"), VideoSourceKind::kDevice);
  EXPECT_EQ(ClassifyVideoInput(dir.path().string()), VideoSourceKind::kImageFolder);
  EXPECT_EQ(ClassifyVideoInput("a/video.avi"), VideoSourceKind::kVideoFile);
}

TEST(VideoSource, FileModeDeliversEveryFrameInOrderWithFramesCsvTimes) {
  TempDir dir;
  const auto video = WriteVideo(dir / "video.avi", 20);
  std::vector<FrameTimeRow> times;
  for (int i = 0; i < 20; ++i)
    times.push_back({i, 100.0 + 0.04 * i});
  WriteFrameTimes(dir / "frames.csv", times);
  VideoSourceOptions options = QuietOptions();
  options.frames_csv = dir / "frames.csv";
  auto source = VideoSource::Open(video.string(), options);
  EXPECT_FALSE(source->live());
  EXPECT_EQ(source->frame_count(), 20);
  VideoFrame frame;
  int n = 0;
  while (source->Read(&frame)) {
    EXPECT_EQ(frame.index, n);
    EXPECT_DOUBLE_EQ(frame.t_s, 100.0 + 0.04 * n);
    EXPECT_EQ(frame.image.size(), cv::Size(160, 120));
    EXPECT_NEAR(BarColumn(frame.image), 10 * n % 152 + 3.5, 4.0);
    ++n;
  }
  EXPECT_EQ(n, 20);
  EXPECT_EQ(source->end_reason(), "end of input");
  EXPECT_EQ(source->stats().frames_dropped, 0);
}

TEST(VideoSource, StreamTimesWithoutFramesCsvIncrease) {
  TempDir dir;
  auto source = VideoSource::Open(WriteVideo(dir / "video.avi", 10).string(), QuietOptions());
  VideoFrame frame;
  std::vector<double> t;
  while (source->Read(&frame))
    t.push_back(frame.t_s);
  ASSERT_EQ(t.size(), 10u);
  EXPECT_NEAR(t.front(), 0.0, 1e-6);
  for (std::size_t i = 1; i < t.size(); ++i)
    EXPECT_NEAR(t[i] - t[i - 1], 0.04, 1e-3);
}

TEST(VideoSource, TruncatedFileEndsCleanly) {
  TempDir dir;
  const auto video = WriteVideo(dir / "video.avi", 40);
  const auto size = std::filesystem::file_size(video);
  std::filesystem::resize_file(video, size / 2);
  const auto start = std::chrono::steady_clock::now();
  std::unique_ptr<VideoSource> source;
  try {
    source = VideoSource::Open(video.string(), QuietOptions());
  } catch (const Error& e) {
    SUCCEED() << "refused at open: " << e.what(); // also a clean end
    return;
  }
  VideoFrame frame;
  int n = 0;
  while (source->Read(&frame))
    ++n;
  EXPECT_LT(n, 40);
  EXPECT_FALSE(source->end_reason().empty());
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 10.0);
}

TEST(VideoSource, CorruptOrMissingFileThrowsOneLine) {
  TempDir dir;
  std::ofstream(dir / "junk.avi") << std::string(5000, 'x');
  for (const auto& input : {(dir / "junk.avi").string(), (dir / "missing.avi").string()}) {
    try {
      VideoSource::Open(input, QuietOptions());
      ADD_FAILURE() << "opened " << input;
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
      EXPECT_NE(std::string(e.what()).find(input), std::string::npos);
    }
  }
  EXPECT_THROW(VideoSource::Open("/dev/video97", QuietOptions()), Error);
}

TEST(VideoSource, FolderIsSortedByNameAndABadImageIsAnEmptyFrame) {
  TempDir dir;
  for (int i : {2, 0, 1, 3})
    cv::imwrite((dir / ("f" + std::to_string(i) + ".png")).string(), NumberedFrame(i));
  std::ofstream(dir / "f1.png", std::ios::trunc) << "not a png";
  std::ofstream(dir / "notes.txt") << "ignored";
  auto source = VideoSource::Open(dir.path().string(), QuietOptions());
  EXPECT_EQ(source->kind(), VideoSourceKind::kImageFolder);
  EXPECT_EQ(source->frame_count(), 4);
  VideoFrame frame;
  std::vector<bool> empty;
  while (source->Read(&frame)) {
    empty.push_back(frame.image.empty());
    if (!frame.image.empty()) {
      EXPECT_NEAR(BarColumn(frame.image), 10.0 * static_cast<double>(frame.index) + 3.5, 4.0);
    }
    EXPECT_NEAR(frame.t_s, static_cast<double>(frame.index) / 30.0, 1e-12);
  }
  EXPECT_EQ(empty, (std::vector<bool>{false, true, false, false}));
}

// ---------------------------------------------------------------------------------------------------
// Helper processes on the loopback interface, killed by their destructors at the end of each test.
using ptzmr::testing::ChildProcess;
using ptzmr::testing::RtspServer;

// A moving ball at 25 frames/s, H.264 at 320 × 240, on rtsp://127.0.0.1:PORT/test.
ptzmr::testing::RtspServerOptions BallStream() {
  ptzmr::testing::RtspServerOptions options;
  options.launch =
      "videotestsrc is-live=true pattern=ball ! video/x-raw,width=320,height=240,framerate=25/1 ! "
      "x264enc tune=zerolatency speed-preset=ultrafast key-int-max=25 ! "
      "rtph264pay name=pay0 pt=96 config-interval=1";
  options.mount = "/test";
  options.lifetime_s = 60.0;
  return options;
}

VideoSourceOptions StreamOptions() {
  VideoSourceOptions options = QuietOptions();
  options.open_timeout_s = 5.0;
  options.read_timeout_s = 2.0;
  options.reconnect_backoff_s = 0.3;
  options.max_reconnects = 6;
  return options;
}

TEST(VideoSourceStream, ReadsRtspFromLoopbackAndDropsWhenBehind) {
  setenv("OPENCV_FFMPEG_CAPTURE_OPTIONS", "rtsp_transport;tcp", 1);
  RtspServer server(BallStream());
  ASSERT_TRUE(server.Start()) << server.error();
  auto source = VideoSource::Open(server.url(), StreamOptions());
  EXPECT_TRUE(source->live());
  EXPECT_EQ(source->kind(), VideoSourceKind::kStream);
  VideoFrame frame;
  long long last_index = -1;
  double last_t = -1.0;
  for (int i = 0; i < 30; ++i) {
    ASSERT_TRUE(source->Read(&frame)) << source->end_reason();
    EXPECT_EQ(frame.image.size(), cv::Size(320, 240));
    EXPECT_GT(frame.index, last_index);
    EXPECT_GE(frame.t_s, last_t);
    last_index = frame.index;
    last_t = frame.t_s;
    // A slow consumer (half the stream's rate) for the second half: frames are dropped and counted.
    if (i >= 15)
      std::this_thread::sleep_for(std::chrono::milliseconds(80));
  }
  const VideoSourceStats stats = source->stats();
  EXPECT_EQ(stats.frames_delivered, 30);
  EXPECT_GE(stats.frames_dropped, 5);
  EXPECT_EQ(stats.frames_delivered + stats.frames_dropped, last_index + 1 - (frame.index - last_index));
}

TEST(VideoSourceStream, ReconnectsAfterTheServerIsKilledMidway) {
  setenv("OPENCV_FFMPEG_CAPTURE_OPTIONS", "rtsp_transport;tcp", 1);
  RtspServer server(BallStream());
  ASSERT_TRUE(server.Start()) << server.error();
  const int port = server.port();
  auto source = VideoSource::Open(server.url(), StreamOptions());
  VideoFrame frame;
  for (int i = 0; i < 10; ++i)
    ASSERT_TRUE(source->Read(&frame)) << source->end_reason();
  const long long index_before = frame.index;
  server.Kill();
  // The server comes back on the same port after a second; the source must find it again.
  std::thread restart([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(1000));
    server.Start({}, port);
  });
  // Frames buffered before the kill may still come; read until the source has reconnected and
  // delivered frames from the new server (bounded in time).
  const auto start = std::chrono::steady_clock::now();
  bool got = true;
  int after_reconnect = 0;
  while (got && after_reconnect < 10 && std::chrono::steady_clock::now() - start < std::chrono::seconds(25)) {
    got = source->Read(&frame);
    if (source->stats().reconnects >= 1)
      ++after_reconnect;
  }
  restart.join();
  EXPECT_TRUE(got) << source->end_reason();
  EXPECT_EQ(after_reconnect, 10) << server.error(); // empty unless the restart failed
  EXPECT_GT(frame.index, index_before);
  EXPECT_GE(source->stats().reconnects, 1);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 30.0);
}

TEST(VideoSourceStream, GivesUpWithAReasonWhenTheStreamNeverComesBack) {
  setenv("OPENCV_FFMPEG_CAPTURE_OPTIONS", "rtsp_transport;tcp", 1);
  RtspServer server(BallStream());
  ASSERT_TRUE(server.Start()) << server.error();
  VideoSourceOptions options = StreamOptions();
  options.max_reconnects = 2;
  auto source = VideoSource::Open(server.url(), options);
  VideoFrame frame;
  ASSERT_TRUE(source->Read(&frame));
  server.Kill();
  const auto start = std::chrono::steady_clock::now();
  int n = 0;
  while (source->Read(&frame) && n < 1000)
    ++n;
  EXPECT_LT(n, 1000);
  EXPECT_NE(source->end_reason().find("stream lost"), std::string::npos) << source->end_reason();
  EXPECT_EQ(source->stats().failed_reconnects, 2);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 30.0);
}

TEST(VideoSourceStream, ReadsEveryFrameOfAVideoOverHttp) {
  TempDir dir;
  WriteVideo(dir / "video.avi", 30);
  const auto script = dir / "http_server.py";
  std::ofstream(script) << R"(
import sys, http.server, functools, threading
handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=sys.argv[1])
server = http.server.ThreadingHTTPServer(('127.0.0.1', 0), handler)
print(server.server_address[1], flush=True)
threading.Timer(60, server.shutdown).start()
server.serve_forever()
)";
  ChildProcess server({"/usr/bin/python3", script.string(), dir.path().string()});
  const std::string port = server.FirstLine(10.0);
  ASSERT_FALSE(port.empty());
  VideoSourceOptions options = StreamOptions();
  options.mode = VideoSourceOptions::Mode::kFile; // every frame, none dropped
  auto source = VideoSource::Open("http://127.0.0.1:" + port + "/video.avi", options);
  EXPECT_FALSE(source->live());
  VideoFrame frame;
  int n = 0;
  while (source->Read(&frame)) {
    EXPECT_EQ(frame.index, n);
    EXPECT_NEAR(BarColumn(frame.image), 10 * n % 152 + 3.5, 4.0);
    ++n;
  }
  EXPECT_EQ(n, 30);
  EXPECT_EQ(source->end_reason(), "end of input");
  EXPECT_EQ(source->stats().frames_dropped, 0);
}

} // namespace
} // namespace ptzmr
