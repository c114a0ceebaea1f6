#include "ptzmr/io/video_source.h"

#include "ptzmr/io/dataset.h"
#include "ptzmr/util/error.h"
#include "stream_time.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <mutex>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <thread>
#include <unordered_map>

namespace ptzmr {
namespace {

using Clock = std::chrono::steady_clock;

constexpr std::size_t kFileModeQueue = 512;

// Silences OpenCV's log while it probes backends (restored on scope exit).
class QuietOpenCvLog {
public:
  QuietOpenCvLog() : previous_(cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT)) {}
  ~QuietOpenCvLog() { cv::utils::logging::setLogLevel(previous_); }
  QuietOpenCvLog(const QuietOpenCvLog&) = delete;
  QuietOpenCvLog& operator=(const QuietOpenCvLog&) = delete;

private:
  cv::utils::logging::LogLevel previous_;
};

std::string FormatSeconds(double s) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.1f s", s);
  return text;
}

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Waits on `changed` until `done()` or timeout_s, waking every 0.1 s to look at `cancel` (a signal
// handler cannot notify a condition variable). True if done() holds at the end.
template <typename Done>
bool WaitCancellable(std::condition_variable& changed, std::unique_lock<std::mutex>& lock, double timeout_s,
                     const std::atomic<bool>* cancel, Done done) {
  const Clock::time_point end =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s));
  while (!done()) {
    if (cancel != nullptr && *cancel)
      return false;
    const Clock::time_point now = Clock::now();
    if (now >= end)
      return false;
    changed.wait_until(lock, std::min(end, now + std::chrono::milliseconds(100)));
  }
  return true;
}

bool IsInteger(const std::string& s) {
  return !s.empty() &&
         std::all_of(s.begin(), s.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); });
}

std::string Lower(std::string s) {
  for (char& c : s)
    c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Capture times from frames.csv, by frame number; frames past its end continue at its last spacing.
class FrameClock {
public:
  FrameClock(const VideoSourceOptions& options) : fps_(options.fallback_fps), quiet_(options.quiet) {
    if (options.frames_csv.empty())
      return;
    for (const FrameTimeRow& row : ReadFrameTimes(options.frames_csv)) {
      Require(row.frame >= 0, options.frames_csv.string() + ": negative frame number");
      times_[row.frame] = row.t_s;
      last_frame_ = std::max(last_frame_, row.frame);
    }
    has_table_ = !times_.empty();
  }
  bool has_table() const { return has_table_; }

  // Time of frame `index`, or `fallback_t_s` without a table.
  double Time(long long index, double fallback_t_s) {
    if (!has_table_)
      return fallback_t_s;
    const auto it = times_.find(index);
    if (it != times_.end())
      return it->second;
    if (!warned_ && !quiet_) {
      std::fprintf(stderr, "ptzmr: warning: frames.csv has no time for frame %lld; extrapolating\n", index);
      warned_ = true;
    }
    const auto last = times_.find(last_frame_);
    const double last_t = last != times_.end() ? last->second : 0.0;
    return last_t + static_cast<double>(index - last_frame_) / fps_;
  }

private:
  std::unordered_map<long long, double> times_;
  long long last_frame_ = -1;
  bool has_table_ = false;
  double fps_;
  bool quiet_;
  bool warned_ = false;
};

cv::Mat ToBgr8(const cv::Mat& image) {
  if (image.empty())
    return image;
  cv::Mat out = image;
  if (out.depth() != CV_8U) {
    const double scale = out.depth() == CV_16U ? 1.0 / 257.0 : 1.0;
    out.convertTo(out, CV_8U, scale);
  }
  if (out.channels() == 1)
    cv::cvtColor(out, out, cv::COLOR_GRAY2BGR);
  if (out.channels() == 4)
    cv::cvtColor(out, out, cv::COLOR_BGRA2BGR);
  return out;
}

// ---------------------------------------------------------------------------------------------------
class FileVideoSource : public VideoSource {
public:
  FileVideoSource(const std::string& input, const VideoSourceOptions& options)
      : input_(input), clock_(options) {
    Require(std::filesystem::exists(input), "video file not found: " + input);
    const int api = options.backend == VideoSourceOptions::Backend::kGstreamer ? cv::CAP_GSTREAMER
                    : options.backend == VideoSourceOptions::Backend::kFfmpeg  ? cv::CAP_FFMPEG
                                                                               : cv::CAP_ANY;
    {
      // OpenCV logs every backend it tries on a file none can read: one clear error line is ours.
      const QuietOpenCvLog quiet;
      // Auto = FFmpeg: probing further backends on a bad file prints their own errors (GStreamer
      // writes to stderr directly) and can leave pipelines half torn down.
      cap_.open(input, api == cv::CAP_ANY ? cv::CAP_FFMPEG : api);
    }
    Require(cap_.isOpened(), "cannot open video (unreadable or not a video): " + input);
    const double count = cap_.get(cv::CAP_PROP_FRAME_COUNT);
    frame_count_ = count > 0 ? static_cast<long long>(count) : -1;
    size_ = cv::Size(static_cast<int>(cap_.get(cv::CAP_PROP_FRAME_WIDTH)),
                     static_cast<int>(cap_.get(cv::CAP_PROP_FRAME_HEIGHT)));
    const double fps = cap_.get(cv::CAP_PROP_FPS);
    fps_ = fps > 0 && fps < 1000 ? fps : options.fallback_fps;
  }

  bool Read(VideoFrame* frame) override {
    if (!end_reason_.empty())
      return false;
    const Clock::time_point start = Clock::now();
    cv::Mat image;
    bool ok = false;
    try {
      ok = cap_.read(image) && !image.empty();
    } catch (const cv::Exception&) {
      ok = false;
    }
    if (!ok) {
      if (frame_count_ > 0 && next_ < frame_count_) {
        end_reason_ = "truncated: " + input_ + " ended after " + std::to_string(next_) + " of " +
                      std::to_string(frame_count_) + " frames";
      } else {
        end_reason_ = "end of input";
      }
      return false;
    }
    frame->index = next_++;
    // The backend's presentation time of this frame; index / fps where it reports none or stalls.
    const double pos_s = cap_.get(cv::CAP_PROP_POS_MSEC) / 1000.0;
    double stream_t = static_cast<double>(frame->index) / fps_;
    if (std::isfinite(pos_s) && pos_s >= 0 && (frame->index == 0 || pos_s > last_stream_t_))
      stream_t = pos_s;
    last_stream_t_ = stream_t;
    frame->t_s = clock_.Time(frame->index, stream_t);
    frame->image = ToBgr8(image);
    if (size_.area() == 0)
      size_ = frame->image.size();
    frame->decode_s = SecondsSince(start);
    stats_.frames_delivered++;
    stats_.decode_s += frame->decode_s;
    return true;
  }

  VideoSourceKind kind() const override { return VideoSourceKind::kVideoFile; }
  bool live() const override { return false; }
  long long frame_count() const override { return frame_count_; }
  cv::Size frame_size() const override { return size_; }
  VideoSourceStats stats() const override { return stats_; }
  std::string end_reason() const override { return end_reason_; }

private:
  std::string input_;
  cv::VideoCapture cap_;
  FrameClock clock_;
  long long frame_count_ = -1;
  long long next_ = 0;
  double fps_ = 30.0;
  double last_stream_t_ = -1.0;
  cv::Size size_;
  VideoSourceStats stats_;
  std::string end_reason_;
};

// ---------------------------------------------------------------------------------------------------
class FolderVideoSource : public VideoSource {
public:
  FolderVideoSource(const std::string& input, const VideoSourceOptions& options)
      : files_(ListImageFiles(input)), clock_(options), fps_(options.fallback_fps), quiet_(options.quiet) {
    Require(!files_.empty(), "no images in folder: " + input);
    const cv::Mat first = cv::imread(files_.front().string(), cv::IMREAD_COLOR);
    size_ = first.size();
  }

  bool Read(VideoFrame* frame) override {
    if (next_ >= static_cast<long long>(files_.size())) {
      end_reason_ = "end of input";
      return false;
    }
    const Clock::time_point start = Clock::now();
    const std::filesystem::path& file = files_[static_cast<std::size_t>(next_)];
    cv::Mat image;
    try {
      image = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
    } catch (const cv::Exception&) {
      image.release();
    }
    // A file that does not decode is a bad frame (the tracker predicts it), not the end.
    if (image.empty() && !quiet_) {
      std::fprintf(stderr, "ptzmr: warning: cannot decode %s (frame %lld)\n", file.c_str(), next_);
    }
    frame->index = next_++;
    frame->t_s = clock_.Time(frame->index, static_cast<double>(frame->index) / fps_);
    frame->image = ToBgr8(image);
    frame->decode_s = SecondsSince(start);
    stats_.frames_delivered++;
    stats_.decode_s += frame->decode_s;
    return true;
  }

  VideoSourceKind kind() const override { return VideoSourceKind::kImageFolder; }
  bool live() const override { return false; }
  long long frame_count() const override { return static_cast<long long>(files_.size()); }
  cv::Size frame_size() const override { return size_; }
  VideoSourceStats stats() const override { return stats_; }
  std::string end_reason() const override { return end_reason_; }

private:
  std::vector<std::filesystem::path> files_;
  FrameClock clock_;
  double fps_;
  bool quiet_;
  long long next_ = 0;
  cv::Size size_;
  VideoSourceStats stats_;
  std::string end_reason_;
};

// ---------------------------------------------------------------------------------------------------
// One connection to a live input: a thread that opens it and then reads it as fast as frames come,
// keeping the newest `capacity` frames (1 in live mode: the newest only). The consumer never waits on the
// capture itself, so a stalled backend cannot block it; an abandoned worker is joined later (the backend's
// own timeouts end its read).
struct LiveWorker {
  std::mutex mutex;
  std::condition_variable changed;
  bool opened = false;
  bool failed = false; // could not open, or the stream ended
  bool done = false;   // the thread has left Run()
  std::string failure;
  struct Arrival {
    long long seq = 0; // 1-based number on this connection
    cv::Mat image;
    Clock::time_point time;
    double pts_s = -1.0; // the backend's presentation time (stream_time.h), -1: none
  };
  std::deque<Arrival> queue;
  std::size_t capacity = 1;
  long long arrived = 0;      // frames read on this connection
  long long frame_count = -1; // a finite input (an HTTP video file), else -1
  cv::Size size;
  std::atomic<bool> stop{false};
  std::thread thread;

  // Joins: the backend's timeouts bound how long its current read can take.
  // The thread holds a reference to its worker, so this runs once the thread is finished or
  // detached; on the worker thread itself (it dropped the last reference) it detaches.
  ~LiveWorker() {
    stop = true;
    if (!thread.joinable())
      return;
    if (thread.get_id() == std::this_thread::get_id()) {
      thread.detach();
    } else {
      thread.join();
    }
  }

  // Joins if the thread ends within timeout_s, else detaches it (a backend stuck beyond its own
  // timeouts must not hang the program); true if joined.
  bool JoinFor(double timeout_s) {
    stop = true;
    if (!thread.joinable())
      return true;
    const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (Clock::now() < end) {
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (done)
          break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    bool finished;
    {
      std::lock_guard<std::mutex> lock(mutex);
      finished = done;
    }
    if (finished) {
      thread.join();
    } else {
      thread.detach();
    }
    return finished;
  }

  void Run(std::string input, VideoSourceKind kind, VideoSourceOptions options) {
    cv::VideoCapture cap;
    const int open_ms = static_cast<int>(options.open_timeout_s * 1000.0);
    const int read_ms = static_cast<int>(options.read_timeout_s * 1000.0);
    try {
      if (kind == VideoSourceKind::kDevice) {
        if (IsInteger(input)) {
          cap.open(std::stoi(input), cv::CAP_V4L2);
        } else {
          cap.open(input, cv::CAP_V4L2);
        }
      } else if (options.backend == VideoSourceOptions::Backend::kGstreamer) {
        cap.open(input, cv::CAP_GSTREAMER);
      } else {
        cap.open(input, cv::CAP_FFMPEG,
                 {cv::CAP_PROP_OPEN_TIMEOUT_MSEC, open_ms, cv::CAP_PROP_READ_TIMEOUT_MSEC, read_ms});
        // No fallback to other backends here: only FFmpeg's honours the open/read timeouts, and a
        // backend blocked in open() could never be joined.
      }
    } catch (const cv::Exception& e) {
      Fail(std::string("OpenCV: ") + e.err);
      return;
    }
    if (!cap.isOpened()) {
      Fail("cannot open " + input);
      return;
    }
    {
      std::lock_guard<std::mutex> lock(mutex);
      opened = true;
      const double count = cap.get(cv::CAP_PROP_FRAME_COUNT);
      frame_count = count > 0 && count < 1e12 ? static_cast<long long>(count) : -1;
    }
    changed.notify_all();
    while (!stop) {
      cv::Mat image;
      bool ok = false;
      try {
        ok = cap.read(image) && !image.empty();
      } catch (const cv::Exception&) {
        ok = false;
      }
      if (!ok) {
        Fail("no frame (stream ended or timed out)");
        return;
      }
      {
        std::lock_guard<std::mutex> lock(mutex);
        ++arrived;
        queue.push_back({arrived, ToBgr8(image), Clock::now(), cap.get(cv::CAP_PROP_POS_MSEC) / 1000.0});
        size = queue.back().image.size();
        while (queue.size() > capacity)
          queue.pop_front();
      }
      changed.notify_all();
    }
  }

  void Fail(const std::string& why) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      failed = true;
      failure = why;
    }
    changed.notify_all();
  }
};

class LiveVideoSource : public VideoSource {
public:
  // capacity: frames kept while the consumer is busy (1 = live: newest only).
  LiveVideoSource(const std::string& input, VideoSourceKind kind, const VideoSourceOptions& options,
                  std::size_t capacity)
      : input_(input), kind_(kind), options_(options), clock_(options), capacity_(capacity) {
    std::string why;
    if (!Connect(&why))
      throw Error("cannot open " + std::string(VideoSourceKindName(kind)) + " " + input + ": " + why);
  }

  ~LiveVideoSource() override {
    Abandon();
    // After an interruption the user waits: a backend stuck in open() or read() is detached sooner.
    const double join_s = Cancelled() ? 1.0 : options_.read_timeout_s + options_.open_timeout_s + 1.0;
    for (auto& worker : graveyard_)
      worker->JoinFor(join_s);
  }

  bool Read(VideoFrame* frame) override {
    if (!end_reason_.empty())
      return false;
    while (true) {
      std::string why;
      if (TakeNewest(frame, &why))
        return true;
      if (Cancelled())
        end_reason_ = "interrupted";
      if (!end_reason_.empty() || !Reconnect(why))
        return false;
    }
  }

  VideoSourceKind kind() const override { return kind_; }
  bool live() const override { return capacity_ == 1; }
  long long frame_count() const override { return -1; }
  cv::Size frame_size() const override {
    std::lock_guard<std::mutex> lock(worker_->mutex);
    return worker_->size;
  }
  VideoSourceStats stats() const override { return stats_; }
  std::string end_reason() const override { return end_reason_; }

private:
  // Waits (at most read_timeout_s) for a frame newer than the last delivered one.
  bool TakeNewest(VideoFrame* frame, std::string* why) {
    LiveWorker& w = *worker_;
    std::unique_lock<std::mutex> lock(w.mutex);
    const bool ready = WaitCancellable(w.changed, lock, options_.read_timeout_s, options_.cancel,
                                       [&] { return !w.queue.empty() || w.failed; });
    if (w.queue.empty()) {
      // A finite input read to its end (file mode over HTTP) is finished, not lost.
      if (!live() && w.failed && w.frame_count > 0 && w.arrived >= w.frame_count) {
        end_reason_ = "end of input";
        return false;
      }
      *why = ready ? w.failure : "no frame for " + FormatSeconds(options_.read_timeout_s);
      return false;
    }
    LiveWorker::Arrival next = std::move(w.queue.front());
    w.queue.pop_front();
    lock.unlock();
    // Frames that arrived while the consumer was busy are dropped, but keep their numbers.
    stats_.frames_dropped += next.seq - delivered_on_worker_ - 1;
    frame->index = base_index_ + next.seq - 1;
    delivered_on_worker_ = next.seq;
    frame->image = std::move(next.image);
    const Clock::time_point arrival = next.time;
    if (!started_) {
      start_ = arrival;
      started_ = true;
    }
    frame->t_s = clock_.Time(
        frame->index, stream_time_.Time(std::chrono::duration<double>(arrival - start_).count(), next.pts_s));
    frame->decode_s = 0.0;
    stats_.frames_delivered++;
    return true;
  }

  bool Cancelled() const { return options_.cancel != nullptr && *options_.cancel; }

  bool Connect(std::string* why) {
    auto worker = std::make_shared<LiveWorker>();
    worker->capacity = capacity_;
    worker->thread = std::thread([w = worker, input = input_, kind = kind_, options = options_] {
      w->Run(input, kind, options);
      std::lock_guard<std::mutex> lock(w->mutex);
      w->done = true;
    });
    worker_ = worker;
    delivered_on_worker_ = 0;
    stream_time_.Reconnected();
    std::unique_lock<std::mutex> lock(worker->mutex);
    const bool done = WaitCancellable(worker->changed, lock, options_.open_timeout_s + 1.0, options_.cancel,
                                      [&] { return worker->opened || worker->failed; });
    if (done && worker->opened) // (it may have read a short input to its end already)
      return true;
    *why = done ? worker->failure : Cancelled() ? "interrupted" : "timed out opening";
    lock.unlock();
    Abandon();
    return false;
  }

  // Stops the current worker; joined at destruction, since a backend read may still be running.
  void Abandon() {
    if (!worker_)
      return;
    {
      std::lock_guard<std::mutex> lock(worker_->mutex);
      base_index_ += worker_->arrived;
    }
    worker_->stop = true;
    graveyard_.push_back(worker_);
    worker_.reset();
    // Join the ones that have finished, so a long-running stream does not pile them up.
    for (auto it = graveyard_.begin(); it != graveyard_.end();) {
      bool finished;
      {
        std::lock_guard<std::mutex> lock((*it)->mutex);
        finished = (*it)->done;
      }
      if (finished && (*it)->thread.joinable()) {
        (*it)->thread.join();
        it = graveyard_.erase(it);
      } else {
        ++it;
      }
    }
  }

  bool Reconnect(const std::string& why) {
    Abandon();
    double backoff = options_.reconnect_backoff_s;
    for (int attempt = 1; attempt <= options_.max_reconnects; ++attempt) {
      if (!options_.quiet) {
        std::fprintf(stderr, "ptzmr: %s lost (%s); reconnecting in %.1f s (attempt %d/%d)\n", input_.c_str(),
                     why.c_str(), backoff, attempt, options_.max_reconnects);
      }
      // The backoff in 0.1 s steps, so that an interruption is seen at once.
      const Clock::time_point wake =
          Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(backoff));
      while (!Cancelled() && Clock::now() < wake)
        std::this_thread::sleep_for(
            std::min<Clock::duration>(wake - Clock::now(), std::chrono::milliseconds(100)));
      backoff = std::min(backoff * 2.0, options_.max_backoff_s);
      std::string failure;
      if (Cancelled())
        break;
      if (Connect(&failure)) {
        stats_.reconnects++;
        if (!options_.quiet)
          std::fprintf(stderr, "ptzmr: %s reconnected\n", input_.c_str());
        return true;
      }
      if (!Cancelled())
        stats_.failed_reconnects++;
    }
    end_reason_ = Cancelled() ? "interrupted"
                              : "stream lost: " + why + " (gave up after " +
                                    std::to_string(options_.max_reconnects) + " reconnection attempts)";
    if (!options_.quiet && !Cancelled())
      std::fprintf(stderr, "ptzmr: %s: %s\n", input_.c_str(), end_reason_.c_str());
    // Keep a worker to answer frame_size().
    worker_ = std::make_shared<LiveWorker>();
    return false;
  }

  std::string input_;
  VideoSourceKind kind_;
  VideoSourceOptions options_;
  FrameClock clock_;
  std::size_t capacity_;
  std::shared_ptr<LiveWorker> worker_;
  std::vector<std::shared_ptr<LiveWorker>> graveyard_;
  long long delivered_on_worker_ = 0;
  long long base_index_ = 0; // frames that arrived on earlier connections
  bool started_ = false;
  Clock::time_point start_;
  io_internal::StreamTime stream_time_; // frame times from the stream's PTS (stream_time.h)
  VideoSourceStats stats_;
  std::string end_reason_;
};

} // namespace

const char* VideoSourceKindName(VideoSourceKind kind) {
  switch (kind) {
  case VideoSourceKind::kVideoFile:
    return "video file";
  case VideoSourceKind::kImageFolder:
    return "image folder";
  case VideoSourceKind::kDevice:
    return "video device";
  case VideoSourceKind::kStream:
    return "stream";
  }
  return "?";
}

VideoSourceKind ClassifyVideoInput(const std::string& input) {
  const std::size_t scheme_end = input.find("://");
  if (scheme_end != std::string::npos && scheme_end > 0) {
    const std::string scheme = Lower(input.substr(0, scheme_end));
    if (scheme != "file")
      return VideoSourceKind::kStream;
  }
  if (IsInteger(input) || input.rfind("/dev/video", 0) == 0)
    return VideoSourceKind::kDevice;
  std::error_code ec;
  if (std::filesystem::is_directory(input, ec))
    return VideoSourceKind::kImageFolder;
  return VideoSourceKind::kVideoFile;
}

void VideoSourceOptions::Check() const {
  Require(fallback_fps > 0 && fallback_fps < 10000, "video: fallback fps must be positive");
  Require(open_timeout_s > 0 && read_timeout_s > 0, "video: timeouts must be positive");
  Require(max_reconnects >= 0, "video: max reconnects must not be negative");
  Require(reconnect_backoff_s >= 0 && max_backoff_s >= reconnect_backoff_s,
          "video: reconnect backoff must be 0 <= backoff <= max backoff");
}

std::unique_ptr<VideoSource> VideoSource::Open(const std::string& input, const VideoSourceOptions& options) {
  options.Check();
  Require(!input.empty(), "no video input given");
  const VideoSourceKind kind = ClassifyVideoInput(input);
  bool live = kind == VideoSourceKind::kDevice || kind == VideoSourceKind::kStream;
  if (options.mode == VideoSourceOptions::Mode::kFile)
    live = false;
  if (options.mode == VideoSourceOptions::Mode::kLive)
    live = true;
  if (kind == VideoSourceKind::kImageFolder) {
    Require(!live, "an image folder cannot be read in live mode: " + input);
    return std::make_unique<FolderVideoSource>(input, options);
  }
  if (live)
    return std::make_unique<LiveVideoSource>(input, kind, options, 1);
  if (kind == VideoSourceKind::kVideoFile)
    return std::make_unique<FileVideoSource>(input, options);
  // A stream or device in file mode: the same reader (timeouts, reconnection) with a deep queue, so
  // a consumer that keeps up on average loses nothing.
  return std::make_unique<LiveVideoSource>(input, kind, options, kFileModeQueue);
}

std::vector<std::filesystem::path> ListImageFiles(const std::filesystem::path& folder) {
  static const std::vector<std::string> kExtensions = {".jpg",  ".jpeg", ".png", ".bmp", ".tif",
                                                       ".tiff", ".webp", ".ppm", ".pgm"};
  std::vector<std::filesystem::path> files;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(folder, ec)) {
    if (!entry.is_regular_file())
      continue;
    const std::string ext = Lower(entry.path().extension().string());
    if (std::find(kExtensions.begin(), kExtensions.end(), ext) != kExtensions.end()) {
      files.push_back(entry.path());
    }
  }
  Require(!ec, "cannot list folder " + folder.string() + ": " + ec.message());
  std::sort(files.begin(), files.end());
  return files;
}

} // namespace ptzmr
