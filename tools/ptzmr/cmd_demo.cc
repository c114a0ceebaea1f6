// `ptzmr demo`: the whole pipeline on the built-in scene, as a list of stages
//   synth → map → track → eval → render
// each of which runs once the library provides it. Today: synth (a data set with ground truth from the
// built-in panorama) and eval (the camera's own readings in views.csv against background/truth.csv:
// the baseline every later pose estimate must beat). New stages are added to Stages() below; a stage
// reads and extends the DemoContext (paths, figures) and prints one line of what it did.
//
// DIR is built under a temporary name and renamed into place at the end: a failed demo leaves nothing.
#include "command.h"
#include "ptzmr/eval/pose_eval.h"
#include "ptzmr/io/atomic_file.h"
#include "ptzmr/io/dataset.h"
#include "ptzmr/io/video_source.h"
#include "ptzmr/map/map_builder.h"
#include "ptzmr/map/map_file.h"
#include "ptzmr/tracking/tracker.h"
#include "ptzmr/synth/builtin_scene.h"
#include "ptzmr/synth/dataset_synth.h"
#include "ptzmr/util/error.h"
#include "ptzmr/util/progress.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

constexpr const char* kMarker = "demo.json"; // a folder holding it is a demo's and may be replaced

struct DemoCliOptions {
  std::string out = "ptzmr-demo";
  bool quick = false;
  std::uint32_t seed = 1;
  int builtin_width = 4096;
};

// What the stages share: where things are and what was measured.
struct DemoContext {
  DemoCliOptions options;
  fs::path final_dir; // where everything ends up
  fs::path work_dir;  // the temporary folder being filled (renamed to final_dir at the end)
  fs::path dataset;   // work_dir / "dataset"
  nlohmann::ordered_json figures = nlohmann::ordered_json::object();
  std::vector<std::string> lines; // the summary printed at the end (paths relative to final_dir)
};

struct DemoStage {
  const char* name;
  const char* what;
  std::function<void(DemoContext&)> run;
};

ptzmr::SynthOptions DemoSynthOptions(const DemoCliOptions& o) {
  ptzmr::SynthOptions s;
  s.seed = o.seed;
  s.panorama_name = "builtin";
  if (o.quick) {
    // Small enough for a test: a 3 × 2 grid of 640 × 360 views, a 20-frame live clip.
    auto& b = s.background;
    b.width = 640;
    b.height = 360;
    b.focal_px = 450.0;
    b.pan_min_deg = -60.0;
    b.pan_max_deg = 60.0;
    b.tilt_min_deg = -30.0;
    b.tilt_max_deg = 15.0;
    b.frames_per_view = 2;
    auto& l = s.live;
    l.width = 640;
    l.height = 360;
    l.frames = 20;
    l.commanded.start_focal_px = 550.0;
    l.commanded.focal_min_px = 450.0;
    l.commanded.focal_max_px = 1100.0;
  }
  return s;
}

void RunSynth(DemoContext& c) {
  const int width = c.options.quick ? 2048 : c.options.builtin_width;
  const cv::Mat panorama = ptzmr::MakeBuiltinPanorama(width, c.options.seed);
  ptzmr::Require(cv::imwrite((c.work_dir / "scene_panorama.jpg").string(), panorama),
                 "cannot write " + (c.work_dir / "scene_panorama.jpg").string());
  ptzmr::SynthOptions s = DemoSynthOptions(c.options);
  s.quiet = false;
  ptzmr::SynthesizeDataset(panorama, c.dataset, s);
  const auto views = ptzmr::ReadViews(c.dataset / "background" / "views.csv");
  const auto truth = ptzmr::ReadViewPoses(c.dataset / "background" / "truth.csv");
  const auto frames = ptzmr::ReadFramePoses(c.dataset / "live" / "truth.csv");
  c.figures["synth"] = {{"panorama_width", width},
                        {"background_views", truth.size()},
                        {"background_frames", views.size()},
                        {"live_frames", frames.size()}};
  c.lines.push_back("scene        scene_panorama.jpg (built-in panorama, " + std::to_string(width) +
                    " px wide)");
  c.lines.push_back("data set     dataset/ (" + std::to_string(truth.size()) + " background views, " +
                    std::to_string(views.size()) + " frames; " + std::to_string(frames.size()) +
                    " live frames in dataset/live/video.avi)");
}

// The camera's own readings (views.csv, one per view) as a pose estimate, against the truth.
void RunEvalReadings(DemoContext& c) {
  const auto views = ptzmr::ReadViews(c.dataset / "background" / "views.csv");
  std::vector<ptzmr::ViewPoseRow> readings;
  std::map<std::string, bool> seen;
  std::size_t incomplete = 0;
  for (const ptzmr::ViewRow& v : views) {
    if (seen.count(v.view))
      continue;
    seen[v.view] = true;
    if (!v.pan_deg || !v.tilt_deg || !v.focal_px) {
      ++incomplete;
      continue;
    }
    readings.push_back({v.view, *v.pan_deg, *v.tilt_deg, *v.focal_px});
  }
  ptzmr::Require(incomplete == 0, "the demo's views.csv has views without readings");
  const fs::path readings_csv = c.work_dir / "eval" / "readings_views.csv";
  fs::create_directories(readings_csv.parent_path());
  ptzmr::WriteViewPoses(readings_csv, readings);
  const ptzmr::PoseEvaluation e =
      ptzmr::EvaluateViewPoses(ptzmr::ReadViewPoses(c.dataset / "background" / "truth.csv"), readings);
  const std::string json = ptzmr::EvaluationToJson(e);
  ptzmr::AtomicWriteText(c.work_dir / "eval" / "readings_views.json", json + "\n");
  c.figures["eval_readings"] = nlohmann::ordered_json::parse(json);
  char line[512];
  std::snprintf(line, sizeof(line),
                "readings     eval/readings_views.json: camera readings vs truth over %zu views: aligned pan "
                "median %.3f max %.3f deg (offset %.3f), tilt median %.3f max %.3f deg, focal median %.2f %%",
                e.count, e.aligned.pan_deg.median, e.aligned.pan_deg.max, e.pan_offset_deg,
                e.aligned.tilt_deg.median, e.aligned.tilt_deg.max, 100.0 * e.aligned.focal_rel.median);
  c.lines.push_back(line);
}

// One summary line of an evaluation: aligned errors (CONVENTIONS §6).
std::string EvalLine(const char* label, const std::string& json_name, const ptzmr::PoseEvaluation& e) {
  char line[512];
  std::snprintf(line, sizeof(line),
                "%-12s eval/%s: over %zu: aligned pan median %.4f max %.4f deg (offset %.3f), tilt median %.4f "
                "max %.4f deg, focal median %.3f %%",
                label, json_name.c_str(), e.count, e.aligned.pan_deg.median, e.aligned.pan_deg.max,
                e.pan_offset_deg, e.aligned.tilt_deg.median, e.aligned.tilt_deg.max,
                100.0 * e.aligned.focal_rel.median);
  return line;
}

void WriteEval(DemoContext& c, const std::string& key, const ptzmr::PoseEvaluation& e) {
  const std::string json = ptzmr::EvaluationToJson(e);
  fs::create_directories(c.work_dir / "eval");
  ptzmr::AtomicWriteText(c.work_dir / "eval" / (key + ".json"), json + "\n");
  c.figures["eval_" + key] = nlohmann::ordered_json::parse(json);
}

// `ptzmr map` on the data set's background views; the view poses evaluated against the truth.
void RunMap(DemoContext& c) {
  ptzmr::MapBuildOptions options;
  options.quiet = false;
  const ptzmr::MapBuildReport report = ptzmr::BuildMap(c.dataset / "background", options);
  ptzmr::SaveMap(c.work_dir / "scene.map", report.map);
  ptzmr::Require(cv::imwrite((c.work_dir / "map_panorama.png").string(), report.map.panorama),
                 "cannot write " + (c.work_dir / "map_panorama.png").string());
  std::vector<ptzmr::ViewPoseRow> poses;
  for (const ptzmr::MapView& v : report.map.views)
    poses.push_back({v.name, v.pose.pan_deg(), v.pose.tilt_deg(), v.pose.focal_px});
  fs::create_directories(c.work_dir / "eval");
  ptzmr::WriteViewPoses(c.work_dir / "eval" / "map_views.csv", poses);
  c.figures["map"] = {{"views_posed", poses.size()},
                      {"views_left_out", report.dropped_views},
                      {"keyrays", report.map.keyrays.size()},
                      {"seconds", report.timings.total_s}};
  c.lines.push_back("map          scene.map, map_panorama.png (" + std::to_string(poses.size()) + " views, " +
                    std::to_string(report.map.keyrays.size()) + " key-rays)");
  if (!report.dropped_views.empty()) {
    c.lines.push_back("map          " + std::to_string(report.dropped_views.size()) +
                      " views left out (see demo.json); view poses not evaluated");
    return;
  }
  const ptzmr::PoseEvaluation e =
      ptzmr::EvaluateViewPoses(ptzmr::ReadViewPoses(c.dataset / "background" / "truth.csv"), poses);
  WriteEval(c, "map_views", e);
  c.lines.push_back(EvalLine("map views", "map_views.json", e));
}

// `ptzmr track` on the live video against the map (prediction from recent motion); evaluated.
void RunTrack(DemoContext& c) {
  const ptzmr::PtzMap map = ptzmr::LoadMap(c.work_dir / "scene.map");
  ptzmr::VideoSourceOptions video_options;
  video_options.frames_csv = c.dataset / "live" / "frames.csv";
  video_options.mode = ptzmr::VideoSourceOptions::Mode::kFile;
  const auto source = ptzmr::VideoSource::Open((c.dataset / "live" / "video.avi").string(), video_options);
  ptzmr::Tracker tracker(map.keyrays, map.camera, ptzmr::TrackerOptions{});
  const long long total = source->frame_count();
  ptzmr::Progress progress("track", total > 0 ? static_cast<std::size_t>(total) : 0);
  std::vector<ptzmr::FramePoseRow> rows;
  ptzmr::VideoFrame frame;
  double track_s = 0.0;
  while (source->Read(&frame)) {
    const ptzmr::TrackerFrameResult r = tracker.Track(frame.image, frame.t_s);
    track_s += r.seconds;
    rows.push_back({frame.index, frame.t_s, r.pose.pan_deg(), r.pose.tilt_deg(), r.pose.focal_px, r.inliers,
                    r.status});
    progress.Advance();
  }
  progress.Finish();
  ptzmr::Require(!rows.empty(), "the demo's live video gave no frame (" + source->end_reason() + ")");
  ptzmr::WritePoses(c.work_dir / "poses.csv", rows);
  const ptzmr::PoseEvaluation e =
      ptzmr::EvaluateFramePoses(ptzmr::ReadFramePoses(c.dataset / "live" / "truth.csv"), rows);
  WriteEval(c, "track", e);
  c.figures["track"] = {{"frames", rows.size()},
                        {"ms_per_frame", 1e3 * track_s / static_cast<double>(rows.size())}};
  char line[256];
  std::snprintf(line, sizeof(line), "track        poses.csv (%zu frames, %.1f %% tracked, %.1f ms/frame)",
                rows.size(), 100.0 * e.status.tracked, 1e3 * track_s / static_cast<double>(rows.size()));
  c.lines.push_back(line);
  c.lines.push_back(EvalLine("track", "track.json", e));
}

std::vector<DemoStage> Stages() {
  return {
      {"synth", "render a data set from the built-in scene", RunSynth},
      {"eval", "camera readings against the truth", RunEvalReadings},
      {"map", "panorama and key-ray map from the background views", RunMap},
      {"track", "pose every live frame against the map", RunTrack},
      // render: not in the demo yet (issue 5).
  };
}

void Run(const DemoCliOptions& o) {
  ptzmr::Require(!o.out.empty(), "--out must not be empty");
  ptzmr::Require(o.builtin_width >= 256 && o.builtin_width % 2 == 0,
                 "--builtin-width must be even and at least 256");
  DemoContext c;
  c.options = o;
  c.final_dir = fs::absolute(o.out).lexically_normal();
  std::error_code ec;
  if (fs::exists(c.final_dir, ec)) {
    ptzmr::Require(fs::is_directory(c.final_dir, ec), c.final_dir.string() + " exists and is not a folder");
    ptzmr::Require(fs::is_empty(c.final_dir, ec) || fs::exists(c.final_dir / kMarker, ec),
                   c.final_dir.string() + " exists and is not a demo folder (no " + kMarker +
                       "); choose another --out");
  }
  fs::create_directories(c.final_dir.parent_path(), ec);
  ptzmr::AtomicDirectory dir(c.final_dir);
  c.work_dir = dir.path();
  c.dataset = c.work_dir / "dataset";

  const auto start = std::chrono::steady_clock::now();
  const std::vector<DemoStage> stages = Stages();
  nlohmann::ordered_json ran = nlohmann::ordered_json::array();
  for (std::size_t i = 0; i < stages.size(); ++i) {
    std::fprintf(stderr, "[%zu/%zu] %s: %s\n", i + 1, stages.size(), stages[i].name, stages[i].what);
    stages[i].run(c);
    ran.push_back(stages[i].name);
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  nlohmann::ordered_json summary;
  summary["stages"] = ran;
  summary["not_yet_available"] = {"map", "track", "render"};
  summary["seconds"] = seconds;
  summary["figures"] = c.figures;
  ptzmr::AtomicWriteText(c.work_dir / kMarker, summary.dump(2) + "\n");
  dir.Commit();

  std::printf("ptzmr demo: done in %.1f s; everything is in %s\n", seconds, c.final_dir.string().c_str());
  for (const std::string& line : c.lines)
    std::printf("  %s\n", line.c_str());
  std::printf("  summary      %s (all figures)\n", kMarker);
  std::printf("  not yet: render (its stage joins the demo as the library provides it)\n");
}

void AddDemoCommand(CLI::App& app) {
  auto opts = std::make_shared<DemoCliOptions>();
  CLI::App* sub =
      app.add_subcommand("demo", "The whole pipeline on the built-in scene (nothing to download)");
  sub->footer(
      "Stages: synth (a data set with ground truth from the built-in panorama) -> map -> track -> eval ->\n"
      "render; each runs once the library provides it. Today: synth, then eval of the camera's own\n"
      "readings (views.csv) against background/truth.csv, the baseline a map must beat.\n"
      "Outputs in DIR: scene_panorama.jpg, dataset/ (CONVENTIONS §3 layout), eval/*.json (ptzmr eval's\n"
      "JSON), demo.json (every figure). DIR is written atomically; an existing DIR is replaced only if it\n"
      "is empty or an earlier demo's.");
  sub->add_option("--out", opts->out, "Output folder")->capture_default_str();
  sub->add_flag("--quick", opts->quick,
                "Small settings (a few 640x360 views, 20 live frames): seconds, for tests");
  sub->add_option("--seed", opts->seed, "Random seed of the scene and the data set")->capture_default_str();
  sub->add_option("--builtin-width", opts->builtin_width,
                  "Width of the built-in panorama, px (without --quick)")
      ->capture_default_str();
  sub->callback([opts] { Run(*opts); });
}

} // namespace

PTZMR_REGISTER_COMMAND(AddDemoCommand, 90);
