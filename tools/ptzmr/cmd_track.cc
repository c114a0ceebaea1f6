// ptzmr track --map MAP --video V [--frames frames.csv] [--commands commands.csv] [--motion MOTION.json]
//             --out poses.csv [--jsonl] [--show [--show-view V] [--show-budget F] [--show-exit-at-end]]
// Poses every frame of a video file, image folder, V4L2 device or RTSP/HTTP stream against a key-ray
// map (CONVENTIONS §4): one row per input frame, in order, written atomically at the end.
#include "command.h"
#include "ptzmr/geometry/angles.h"
#include "ptzmr/io/atomic_file.h"
#include "ptzmr/io/dataset.h"
#include "ptzmr/io/video_source.h"
#include "ptzmr/map/map_file.h"
#include "ptzmr/render/live_viewer.h"
#include "ptzmr/tracking/tracker.h"
#include "ptzmr/util/error.h"
#include "ptzmr/util/progress.h"

#include <atomic>
#include <csignal>
#include <cstdio>
#include <memory>
#include <optional>
#include <set>
#include <string>

namespace {

std::atomic<bool> g_interrupted{false};
extern "C" void OnInterrupt(int) {
  g_interrupted = true;
}

struct TrackCliOptions {
  std::string map, video, frames, commands, motion, out;
  bool jsonl = false;
  std::string mode = "auto";
  std::string backend = "auto";
  bool no_klt = false;
  bool one_thread = false;
  int sift_every = 0; // 0: the tracker's defaults
  int max_features = 2000;
  double read_timeout_s = 5.0;
  int max_reconnects = 5;
  // --show: the live window (render layer).
  bool show = false;
  std::string show_view = "camera";
  double show_widen = 1.5;
  bool show_exit_at_end = false;
  double show_budget = 0.5;
};

void PrintJsonLine(long long frame, double t_s, const ptzmr::TrackerFrameResult& r) {
  std::printf(
      "{\"frame\":%lld,\"t_s\":%.6f,\"pan_deg\":%.9g,\"tilt_deg\":%.9g,\"focal_px\":%.9g,\"inliers\":%d,"
      "\"status\":\"%s\"}\n",
      frame, t_s, r.pose.pan_deg(), r.pose.tilt_deg(), r.pose.focal_px, r.inliers,
      ptzmr::PoseStatusName(r.status));
  std::fflush(stdout);
}

void RunTrack(const TrackCliOptions& o) {
  using namespace ptzmr;
  const PtzMap map = LoadMap(o.map, MapLoadOptions{o.show, true}); // the panorama only for --show
  Require(!map.keyrays.empty(), o.map + ": the map has no key-rays");

  std::optional<MotionModel> motion;
  if (!o.motion.empty()) {
    Require(!o.commands.empty(), "--motion needs --commands (the commands sent during this video)");
    motion.emplace(LoadMotionModel(o.motion), ReadCommands(o.commands));
  } else if (!o.commands.empty()) {
    std::fprintf(stderr, "ptzmr track: note: --commands without --motion: predicting from recent motion "
                         "(fit a model with `ptzmr motion fit`)\n");
  }

  VideoSourceOptions video_options;
  video_options.frames_csv = o.frames;
  video_options.mode = o.mode == "live"   ? VideoSourceOptions::Mode::kLive
                       : o.mode == "file" ? VideoSourceOptions::Mode::kFile
                                          : VideoSourceOptions::Mode::kAuto;
  video_options.backend = o.backend == "ffmpeg"      ? VideoSourceOptions::Backend::kFfmpeg
                          : o.backend == "gstreamer" ? VideoSourceOptions::Backend::kGstreamer
                                                     : VideoSourceOptions::Backend::kAuto;
  video_options.read_timeout_s = o.read_timeout_s;
  video_options.max_reconnects = o.max_reconnects;
  video_options.cancel = &g_interrupted; // Ctrl-C during a reconnection ends the run at once
  std::unique_ptr<VideoSource> source = VideoSource::Open(o.video, video_options);

  TrackerOptions options;
  options.use_klt = !o.no_klt;
  options.detection_thread = !o.one_thread;
  if (o.sift_every > 0)
    options.sift_every_frames = options.thread_sift_every_frames = o.sift_every;
  options.sift.max_features = o.max_features;
  Tracker tracker(map.keyrays, map.camera, options, std::move(motion));

  // --show: the window opens before tracking starts, so a missing display fails at once.
  std::unique_ptr<render::LiveViewer> viewer;
  if (o.show) {
    render::LiveViewerOptions show_options;
    show_options.view.kind = render::ParseViewKind(o.show_view);
    show_options.view.widen = o.show_widen;
    show_options.renderer.sphere.full_sphere = true;
    viewer = std::make_unique<render::LiveViewer>(
        map.panorama, map.camera, cv::Size(map.camera.width, map.camera.height), show_options);
  }
  bool window_closed = false;

  std::signal(SIGINT, OnInterrupt);
  std::signal(SIGTERM, OnInterrupt);
  const long long total = source->frame_count();
  Progress progress("track", total > 0 ? static_cast<std::size_t>(total) : 0);
  std::vector<FramePoseRow> rows;
  long long next_index = 0;
  double last_t = 0.0, track_s = 0.0;
  int tracked = 0, sift_frames = 0, reconnects_seen = 0;
  std::set<std::string> lost_reasons;
  VideoFrame frame;
  const auto emit = [&](long long index, double t_s, const TrackerFrameResult& r) {
    rows.push_back({index, t_s, r.pose.pan_deg(), r.pose.tilt_deg(), r.pose.focal_px, r.inliers, r.status});
    if (r.status == PoseStatus::kTracked)
      ++tracked;
    sift_frames += r.sift_frame ? 1 : 0;
    if (o.jsonl)
      PrintJsonLine(index, t_s, r);
    // Why frames are lost, once per reason (a frame size the map cannot serve, featureless frames...).
    if (r.status == PoseStatus::kLost && !r.note.empty() && r.note != "dropped" && lost_reasons.size() < 8 &&
        lost_reasons.insert(r.note).second)
      std::fprintf(stderr, "ptzmr track: frame %lld lost: %s\n", index, r.note.c_str());
  };
  while (!g_interrupted && source->Read(&frame)) {
    // A reconnected stream shows a view unknown from before the cut (a restarted stream starts over, the
    // camera may have moved): Reset() forgets the pose, so the first frame is relocalised against the
    // whole map (matches gated around the old pose locked one facade window period off: issue 4's
    // flake) and keeps the relocalisation index (a new tracker rebuilt it: 30-45 ms on a 1411-key-ray
    // map). Frames dropped on the new connection before its first one are `lost`, not predicted from
    // the old view.
    bool reconnected = false;
    if (const int reconnects = source->stats().reconnects; reconnects != reconnects_seen) {
      reconnects_seen = reconnects;
      reconnected = true;
      tracker.Reset();
    }
    // Frames dropped in live mode still get their row: the predicted pose at an interpolated time (at
    // the start and after a reconnection they arrived just before this one, not across the outage).
    const long long gap_from = next_index - 1; // the last frame delivered (-1 at the start)
    for (; next_index < frame.index; ++next_index) {
      const double w =
          static_cast<double>(next_index - gap_from) / static_cast<double>(frame.index - gap_from);
      const double t = gap_from < 0 || reconnected ? frame.t_s : last_t + (frame.t_s - last_t) * w;
      emit(next_index, t, tracker.Skip(t));
    }
    const TrackerFrameResult r = tracker.Track(frame.image, frame.t_s);
    track_s += r.seconds;
    emit(frame.index, frame.t_s, r);
    next_index = frame.index + 1;
    last_t = frame.t_s;
    progress.Advance();
    if (viewer) {
      // The window gets at most show_budget × the tracking time: frames beyond it are tracked but not
      // drawn (software rendering can cost more than tracking), so the display never halts tracking.
      const bool draw = o.show_budget <= 0.0 || viewer->seconds() <= o.show_budget * track_s;
      const bool open = draw ? viewer->Show(frame.index, frame.image, r.pose, r.status != PoseStatus::kLost)
                             : viewer->Poll();
      if (!open) {
        window_closed = true; // closing the window ends the run like Ctrl-C
        break;
      }
    }
  }
  progress.Finish();
  Require(!rows.empty(), "no frame could be read from " + o.video + " (" + source->end_reason() + ")");
  WritePoses(o.out, rows);

  const VideoSourceStats stats = source->stats();
  const double n = static_cast<double>(stats.frames_delivered);
  std::fprintf(stderr,
               "ptzmr track: %zu frames, %d tracked (%.1f %%), %d SIFT frames, %lld dropped, %d reconnects; "
               "tracking %.1f ms/frame "
               "(%.0f frames/s), decode %.1f ms/frame; wrote %s\n",
               rows.size(), tracked, 100.0 * tracked / static_cast<double>(rows.size()), sift_frames,
               stats.frames_dropped, stats.reconnects, n > 0 ? 1e3 * track_s / n : 0.0,
               track_s > 0 ? n / track_s : 0.0, n > 0 ? 1e3 * stats.decode_s / n : 0.0, o.out.c_str());
  if (viewer) {
    const double shown = static_cast<double>(viewer->frames_shown());
    std::fprintf(
        stderr,
        "ptzmr track: --show: %lld of %zu frames shown, %.1f ms/frame (%.0f frames/s: upload, draw, present) "
        "beside tracking %.1f ms/frame\n",
        viewer->frames_shown(), rows.size(), shown > 0 ? 1e3 * viewer->seconds() / shown : 0.0,
        viewer->seconds() > 0 ? shown / viewer->seconds() : 0.0, n > 0 ? 1e3 * track_s / n : 0.0);
    if (!window_closed && !g_interrupted && !o.show_exit_at_end) {
      std::fprintf(stderr, "ptzmr track: end of the video; close the window (q or Esc) to finish\n");
      viewer->HoldUntilClosed();
    }
  }
  const std::string reason = source->end_reason();
  if (window_closed) {
    std::fprintf(stderr, "ptzmr track: window closed; poses of the frames read were written\n");
  } else if (g_interrupted) {
    std::fprintf(stderr, "ptzmr track: interrupted; poses of the frames read were written\n");
  } else if (reason.rfind("truncated", 0) == 0 || reason.rfind("stream lost", 0) == 0) {
    std::fprintf(stderr, "ptzmr track: error: %s (poses of the %zu frames read were written)\n",
                 reason.c_str(), rows.size());
    throw ptzmr::cli::ExitStatus{2};
  }
}

void AddTrackCommand(CLI::App& app) {
  auto opts = std::make_shared<TrackCliOptions>();
  CLI::App* sub =
      app.add_subcommand("track", "Pose every frame of a video or stream (pan, tilt, focal) against a map");
  sub->footer("Pose every frame of a video or stream (pan, tilt, focal) against a key-ray map: motion-model\n"
              "prediction, KLT-followed and SIFT-matched key-rays, two-point RANSAC, LM refinement");
  sub->add_option("--map", opts->map, "Map file written by `ptzmr map`")->required();
  sub->add_option(
         "--video", opts->video,
         "Video file, folder of frames (sorted by name), /dev/videoN or index, rtsp:// or http:// URL")
      ->required();
  sub->add_option("--frames", opts->frames, "frames.csv (frame,t_s): capture times; default: the stream's");
  sub->add_option("--commands", opts->commands, "commands.csv (t_s,pan_speed,tilt_speed,zoom_speed) sent");
  sub->add_option("--motion", opts->motion, "MOTION.json from `ptzmr motion fit` (needs --commands)");
  sub->add_option("--out", opts->out,
                  "poses.csv to write: frame,t_s,pan_deg,tilt_deg,focal_px,inliers,status")
      ->required();
  sub->add_flag("--jsonl", opts->jsonl, "Also print one JSON object per frame on standard output");
  sub->add_option("--mode", opts->mode,
                  "auto | file (every frame) | live (newest frame; drops and counts the rest)")
      ->check(CLI::IsMember({"auto", "file", "live"}))
      ->capture_default_str();
  sub->add_option("--backend", opts->backend, "auto | ffmpeg | gstreamer")
      ->check(CLI::IsMember({"auto", "ffmpeg", "gstreamer"}))
      ->capture_default_str();
  sub->add_flag("--no-klt", opts->no_klt, "SIFT on every frame (the seed paper's method; slow)");
  sub->add_flag("--one-thread", opts->one_thread,
                "Detections on the tracking thread (one core); by default they run on a second thread, "
                "so a frame never waits for a full-frame SIFT");
  sub->add_option("--sift-every", opts->sift_every,
                  "Full-frame detection at least every N frames (safety; also when needed); default 25 "
                  "with the detection thread, 35 with --one-thread (which also detects once the view has "
                  "turned by 0.4 of its width)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--max-features", opts->max_features, "SIFT features per frame")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_option("--read-timeout", opts->read_timeout_s,
                  "Seconds without a frame before a stream is reconnected")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_option("--max-reconnects", opts->max_reconnects, "Reconnection attempts in a row before giving up")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_flag("--show", opts->show,
                "Show each frame at its tracked pose in the panorama scene in a window as tracking proceeds\n"
                "(needs a display; headless: `ptzmr render` on the poses). Keys: 1-4 views, space pause,\n"
                "n step, +/- widen, drag look, wheel zoom, q close (ends tracking, poses written)");
  sub->add_option("--show-view", opts->show_view, "--show: first view, camera | above | orbit")
      ->check(CLI::IsMember({"camera", "above", "orbit"}))
      ->capture_default_str();
  sub->add_option("--show-widen", opts->show_widen,
                  "--show: the camera view's focal length divided by this (> 1 shows the panorama around)")
      ->check(CLI::Range(1.0, 20.0))
      ->capture_default_str();
  sub->add_option("--show-budget", opts->show_budget,
                  "--show: the window's drawing may take at most this fraction of the tracking time; frames\n"
                  "beyond it are tracked but not drawn (0: draw every frame, however long it takes)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_flag("--show-exit-at-end", opts->show_exit_at_end,
                "--show: close the window at the end of the video (default: keep it open until closed)");
  sub->callback([opts] { RunTrack(*opts); });
}

} // namespace

PTZMR_REGISTER_COMMAND(AddTrackCommand, 30);
