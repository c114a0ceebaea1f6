// Frames with timestamps from any input the tracker reads: a video file, a folder of images (sorted
// by name), a V4L2 device ("/dev/video0" or "0") or an RTSP/HTTP stream (OpenCV's FFmpeg or
// GStreamer backend).
//
// Two ways of reading (CONVENTIONS §3, issue 4 "Inputs and outputs"):
//  - file mode (files, folders): every frame in order, none dropped; the consumer sets the pace.
//  - live mode (devices, streams): a grabber thread reads the stream as fast as it arrives and keeps
//    only the newest frame; a consumer that falls behind gets the newest one, and every frame it never
//    saw is counted as dropped (frame numbers keep counting them, so the gaps are visible). A stream
//    that stops delivering (timeout, EOF, error) is reopened with bounded retries and backoff, each
//    attempt reported on stderr.
// Truncated or corrupt inputs end cleanly: Read() returns false and end_reason() says why; no call
// blocks longer than the configured timeouts.
#pragma once

#include <atomic>
#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace ptzmr {

enum class VideoSourceKind { kVideoFile, kImageFolder, kDevice, kStream };
const char* VideoSourceKindName(VideoSourceKind kind);

// What an input string names: a folder → kImageFolder; "/dev/videoN" or a plain integer → kDevice;
// "scheme://..." (rtsp, rtsps, http, https, udp, rtp, tcp) → kStream; anything else → kVideoFile.
VideoSourceKind ClassifyVideoInput(const std::string& input);

struct VideoSourceOptions {
  enum class Mode { kAuto, kFile, kLive };
  enum class Backend { kAuto, kFfmpeg, kGstreamer };

  // kAuto: live for devices and streams, file mode for files and folders.
  Mode mode = Mode::kAuto;
  Backend backend = Backend::kAuto;
  // Capture times (live/frames.csv) by frame number; empty = the stream's own (file position, or
  // the arrival time for live inputs, or frame / fallback_fps for folders).
  std::filesystem::path frames_csv;
  double fallback_fps = 30.0;
  // Opening a stream, and the longest wait for one frame, before it counts as dropped.
  double open_timeout_s = 10.0;
  double read_timeout_s = 5.0;
  // Reconnection of live inputs: at most max_reconnects attempts in a row, waiting
  // reconnect_backoff_s, doubled after each failure up to max_backoff_s.
  int max_reconnects = 5;
  double reconnect_backoff_s = 0.5;
  double max_backoff_s = 8.0;
  // No messages on stderr (reconnects, warnings).
  bool quiet = false;
  // Set (e.g. by a SIGINT handler) to end a live input's waits within 0.1 s: Read() then returns false
  // with end_reason() "interrupted", even during a reconnection's backoff or a stalled open.
  const std::atomic<bool>* cancel = nullptr;

  void Check() const; // throws Error
};

struct VideoFrame {
  long long index = 0;   // frame number (CONVENTIONS §3); counts dropped frames in live mode
  double t_s = 0.0;      // capture time
  cv::Mat image;         // 8-bit BGR; empty for a frame that could not be decoded (a folder's bad file)
  double decode_s = 0.0; // time spent decoding this frame (file mode; 0 in live mode)
};

struct VideoSourceStats {
  long long frames_delivered = 0;
  long long frames_dropped = 0; // live mode: arrived but never delivered
  int reconnects = 0;           // successful reopenings
  int failed_reconnects = 0;
  double decode_s = 0.0; // total decode time of delivered frames (file mode)
};

class VideoSource {
public:
  virtual ~VideoSource() = default;

  // Opens an input. Throws Error (one line naming it) if it cannot be opened at all.
  static std::unique_ptr<VideoSource> Open(const std::string& input, const VideoSourceOptions& options);

  // The next frame (file mode) or the newest unseen one (live mode). Returns false at the end of the
  // input, after a truncation, or when a live input could not be reconnected; end_reason() tells.
  virtual bool Read(VideoFrame* frame) = 0;

  virtual VideoSourceKind kind() const = 0;
  virtual bool live() const = 0;
  // Frame count if known up front (files, folders), else -1.
  virtual long long frame_count() const = 0;
  // Nominal size (0×0 before the first frame of a stream).
  virtual cv::Size frame_size() const = 0;
  virtual VideoSourceStats stats() const = 0;
  // Empty while frames flow; afterwards "end of input", "truncated: ...", "stream lost: ...",
  // "interrupted" (options.cancel).
  virtual std::string end_reason() const = 0;
};

// The images of a folder that OpenCV can read, sorted by file name (jpg, jpeg, png, bmp, tif, tiff,
// webp, ppm, pgm).
std::vector<std::filesystem::path> ListImageFiles(const std::filesystem::path& folder);

} // namespace ptzmr
