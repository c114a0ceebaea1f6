// Tracker benchmark (issue 4): per-frame time and accuracy of ptzmr's tracker (KLT between SIFT
// frames) against (a) per-frame SIFT, the seed paper's method, (b) the paper's small-angle ray
// formula for the pose, (c) global matching with no prior; decode timed separately; memory per
// key-ray. One run over several synthetic commanded moves (one per seed) of the built-in scene (or
// --panorama), map from the exact view poses; accuracy pooled over every frame of every seed, and over
// the moving frames alone (static frames, two frozen views, dilute the p95). Release build; one core.
#include "ptzmr/features/sift.h"
#include "ptzmr/map/keyray_map.h"
#include "ptzmr/synth/builtin_scene.h"
#include "ptzmr/synth/dataset_synth.h"
#include "ptzmr/synth/view_render.h"
#include "ptzmr/tracking/tracker.h"
#include "ptzmr/util/error.h"
#include "tracker_bench_baselines.h"
#include "tracker_bench_options.h"
#include "tracker_bench_report.h"
#include "tracker_bench_sequence.h"
#include "tracker_bench_variants.h"

#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

namespace ptzmr::tracker_bench {
namespace {

// Resident set size (VmRSS of /proc/self/status), bytes.
double RssBytes() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0)
      return 1024.0 * std::stod(line.substr(6));
  }
  return 0.0;
}

// Memory over a long run: the sequence forth and back, repeated (continuous motion), RSS before/after.
std::string LongRun(const KeyRayMap& map, const CameraIntrinsics& cam, const Sequence& s, int long_frames) {
  Tracker t(map, cam, TrackerOptions{});
  const int half = static_cast<int>(s.images.size());
  double rss_start = 0.0, ms = 0.0;
  int tracked = 0;
  std::size_t tracker_start = 0;
  for (int i = 0; i < long_frames; ++i) {
    const int phase = i % (2 * half);
    const int k = phase < half ? phase : 2 * half - 1 - phase;
    const TrackerFrameResult r =
        t.Track(s.images[static_cast<std::size_t>(k)], static_cast<double>(i) / 25.0);
    ms += 1e3 * r.seconds;
    tracked += r.status == PoseStatus::kTracked ? 1 : 0;
    if (i == 2 * half - 1) { // after the first cycle: every buffer and the index exist
      rss_start = RssBytes();
      tracker_start = t.MemoryBytes();
    }
  }
  char text[512];
  std::snprintf(text, sizeof(text),
                "\nlong run (seed %u): %d frames (%.1f min at 25 frames/s), %.1f %% tracked, %.2f ms/frame; "
                "RSS %.1f MB after frame %d, %.1f MB at the end (%+.2f MB); tracker %.2f MB -> %.2f MB\n",
                s.seed, long_frames, long_frames / 25.0 / 60.0, 100.0 * tracked / long_frames,
                ms / long_frames, rss_start / 1e6, 2 * half, RssBytes() / 1e6, (RssBytes() - rss_start) / 1e6,
                static_cast<double>(tracker_start) / 1e6, static_cast<double>(t.MemoryBytes()) / 1e6);
  return text;
}

int Run(int argc, char** argv) {
  const Clock::time_point start = Clock::now();
  CLI::App app{"ptzmr tracker benchmark: time and accuracy of ptzmr's tracker against (a) per-frame SIFT, "
               "(b) the small-angle ray formula, (c) global matching, over one synthetic sequence per seed"};
  BenchOptions b;
  TrackerOptions& t = b.tracker;
  app.add_option(
         "--width", b.width,
         "Frame width, px, of the map's views and the sequences (focal lengths scale with width/1280)")
      ->capture_default_str();
  app.add_option("--height", b.height, "Frame height, px")->capture_default_str();
  app.add_option("--frames", b.frames, "Frames of each seed's sequence (25 frames/s)")->capture_default_str();
  app.add_option("--panorama", b.panorama_path,
                 "Equirectangular panorama the map and sequences are rendered from (default: built-in "
                 "scene)");
  CLI::Option* seeds_option =
      app.add_option("--seeds", b.seeds,
                     "Seeds of the random command schedules, comma-separated: one sequence each, every "
                     "method on each, accuracy and CPU pooled over all their frames")
          ->delimiter(',')
          ->capture_default_str();
  unsigned one_seed = 0;
  app.add_option("--seed", one_seed, "One sequence only: shorthand for --seeds N")->excludes(seeds_option);
  app.add_option("--patch-window", t.klt_patch_window_px,
                 "ptzmr's patch aligner window at full resolution (0: cv LK on the warped anchor frame; "
                 "tracker.h)")
      ->capture_default_str();
  app.add_option("--followable-anchors", t.klt_followable_anchors,
                 "ptzmr chooses anchors among the inliers its aligner can follow (tracker.h)")
      ->capture_default_str();
  app.add_option("--reanchor", t.klt_reanchor_on_zoom,
                 "ptzmr re-anchors on its followed points after a zoom instead of detecting (tracker.h)")
      ->capture_default_str();
  app.add_option(
         "--detection-weight", t.klt_detection_weight,
         "ptzmr: how far a new detection's anchors are held from the old ones' pose to its own (1 = all "
         "the way; tracker.h klt_detection_weight)")
      ->capture_default_str();
  app.add_option("--sift-after-travel", t.sift_after_travel_fov,
                 "ptzmr on one thread detects once the view has turned by this fraction of its width since "
                 "the last SIFT frame (0 = never; tracker.h sift_after_travel_fov)")
      ->capture_default_str();
  app.add_option(
         "--rematch", t.relocalize_rematch,
         "ptzmr matches a relocalised frame again, gated around its pose (tracker.h relocalize_rematch)")
      ->capture_default_str();
  app.add_option("--klt-loss-scale", t.klt_loss_scale_px,
                 "Scale (px) of ptzmr's Cauchy loss on followed frames, 0 = a SIFT frame's (tracker.h "
                 "klt_loss_scale_px)")
      ->capture_default_str();
  app.add_option("--fix-rays", t.klt_fix_anchor_rays,
                 "ptzmr poses an anchor set on rays fixed when it is made, not on its key-rays (tracker.h "
                 "klt_fix_anchor_rays)")
      ->capture_default_str();
  app.add_option("--reanchor-min-points", t.klt_reanchor_min_points,
                 "ptzmr re-anchors after a zoom only with at least this many followed inliers")
      ->capture_default_str();
  app.add_option("--min-points", t.min_klt_points, "ptzmr detects again below this many followed points")
      ->capture_default_str();
  app.add_option("--template-drift", t.klt_template_drift_px,
                 "Drift (px) of the homography at which ptzmr samples its anchors' templates again")
      ->capture_default_str();
  app.add_option("--warp-tolerance", t.klt_warp_tolerance,
                 "ptzmr's anchor frame warp tolerance, with --patch-window 0 (tracker.h)")
      ->capture_default_str();
  app.add_option("--zoom-change", t.klt_max_scale_change,
                 "|ln f| change since a detection that asks for a new one")
      ->capture_default_str();
  app.add_option("--iterations", t.klt_iterations, "ptzmr's LK iterations per level")->capture_default_str();
  app.add_option("--max-points", t.max_klt_points, "ptzmr's followed points at most")->capture_default_str();
  app.add_option("--strip-trigger", t.strip_trigger,
                 "Margin growth (fraction of the frame) that asks for a strip detection")
      ->capture_default_str();
  app.add_option("--max-strip-area", t.max_strip_area,
                 "Strips covering more of the frame than this are a full-frame detection")
      ->capture_default_str();
  app.add_option("--forward-backward", t.klt_forward_backward, "ptzmr's KLT forward-backward check")
      ->capture_default_str();
  app.add_option("--dump", b.dump_path,
                 "Per-frame CSVs <path>.seed<N>.<row>.csv of the tracker rows (frame, SIFT frame, CPU ms, "
                 "errors)");
  app.add_flag("--sweep", b.sweep,
               "Also run ptzmr with other KLT settings (window, points, iterations, forward-backward)");
  app.add_option("--baselines", b.baselines, "Also run (a), (b), (c) (slow: ~0.2 s/frame each)")
      ->capture_default_str();
  app.add_flag("--only-a", b.only_a, "Of the baselines, run (a) only (the ratios' reference)");
  app.add_flag("--fixed-start", b.fixed_start,
               "Start every seed's sequence at the same pose (pan -10, tilt -8, f 1300 px at 1280 wide), as "
               "before per-seed start poses");
  app.add_option("--detection-scale", t.sift.detection_scale,
                 "SIFT scale of ptzmr's detections (1 = full resolution; sift.h detection_scale)")
      ->capture_default_str();
  app.add_option("--sift-features", t.sift.max_features,
                 "SIFT keypoints kept per detection by ptzmr (the strongest; sift.h max_features)")
      ->capture_default_str();
  app.add_option("--sift-every", t.sift_every_frames, "Detection at least every N frames on one thread")
      ->capture_default_str();
  app.add_option("--thread-sift-every", t.thread_sift_every_frames,
                 "Detection at least every N frames with the detection thread")
      ->capture_default_str();
  app.add_option("--detection-lag", t.detection_lag_frames, "Frames between a detection job and its use")
      ->capture_default_str();
  app.add_option("--long-frames", b.long_frames,
                 "Frames of the memory run (the first seed's sequence there and back, repeated; 0 = skip)")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  if (app.count("--seed") > 0)
    b.seeds = {one_seed};
  b.Check();
  cv::setNumThreads(1);
  std::string load_average = "?";
  {
    std::ifstream in("/proc/loadavg");
    std::getline(in, load_average);
  }

  const cv::Mat pano = b.panorama_path.empty() ? MakeBuiltinPanorama(4096, 3) : cv::imread(b.panorama_path);
  Require(!pano.empty(), "cannot read panorama " + b.panorama_path);
  const double scale = b.width / 1280.0;
  const CameraIntrinsics cam = CameraIntrinsics::Centered(b.width, b.height);
  std::vector<ViewObservations> views;
  for (double tilt = -30; tilt <= 15; tilt += 15) {
    for (double pan = -60; pan <= 60; pan += 20) {
      ViewObservations v;
      v.pose = PtzPose::FromDegrees(pan, tilt, 1000 * scale);
      v.intrinsics = cam;
      v.features = DetectSift(RenderView(pano, v.pose, cam), SiftOptions{});
      views.push_back(std::move(v));
    }
  }
  const KeyRayMap map = KeyRayMap::Build(views, KeyRayBuildOptions{});

  CommandedMoveOptions law;
  law.start_pan_deg = -10;
  law.start_focal_px = 1300 * scale;
  law.pan_min_deg = -35;
  law.pan_max_deg = 35;
  law.tilt_min_deg = -18;
  law.tilt_max_deg = 2;
  law.focal_min_px = 1100 * scale;
  law.focal_max_px = 2000 * scale;

  const std::vector<Variant> variants = MakeVariants(b);
  std::vector<Row> rows;
  int a_index = -1;
  for (const Variant& v : variants) {
    if (!v.klt)
      a_index = static_cast<int>(rows.size());
    rows.push_back(Row{});
    rows.back().name = v.name;
  }
  if (b.baselines && !b.only_a) {
    rows.push_back(Row{});
    rows.back().name = "(b) small-angle ray formula";
    rows.push_back(Row{});
    rows.back().name = "(c) global matching, no prior";
  }
  PooledTruth truth;
  double decode_s = 0.0;
  std::string long_run;
  // One sequence at a time (a 1280 x 720 sequence of 100 frames holds 280 MB of frames).
  for (std::size_t si = 0; si < b.seeds.size(); ++si) {
    const Sequence s =
        MakeSequence(pano, cam, b.fixed_start ? law : SeedStart(law, b.seeds[si]), b.frames, b.seeds[si]);
    truth.Append(s, static_cast<int>(si));
    decode_s += s.decode_s;
    if (si == 0)
      PrintStageCosts(s, cam);
    for (std::size_t k = 0; k < variants.size(); ++k) {
      const std::string dump = b.dump_path.empty() ? std::string()
                                                   : b.dump_path + ".seed" + std::to_string(s.seed) + "." +
                                                         std::to_string(k) + ".csv";
      RunVariant(variants[k], k == 0, b, map, cam, s, dump, &rows[k]);
    }
    if (b.baselines && !b.only_a)
      RunSiftBaselines(map, cam, s, &rows[variants.size()], &rows[variants.size() + 1]);
    if (si == 0 && b.long_frames > 0)
      long_run = LongRun(map, cam, s, b.long_frames);
    std::fflush(stdout);
  }
  std::printf("\nload average at start: %s", load_average.c_str());
  PrintTable(b, rows, a_index, truth, decode_s);
  std::printf("%s\nbench wall time %.0f s\n", long_run.c_str(), Since(start));
  return 0;
}

} // namespace
} // namespace ptzmr::tracker_bench

// Bad options (a value Check() refuses) and unreadable input end in one line, not an abort.
int main(int argc, char** argv) {
  try {
    return ptzmr::tracker_bench::Run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ptzmr_tracker_bench: error: %s\n", e.what());
    return 1;
  }
}
