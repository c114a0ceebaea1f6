// ptzmr map: background views → poses → seamless panorama → key-ray map (CONVENTIONS §5).
#include "command.h"
#include "ptzmr/geometry/angles.h"
#include "ptzmr/io/atomic_file.h"
#include "ptzmr/io/dataset.h"
#include "ptzmr/map/map_builder.h"
#include "ptzmr/map/map_file.h"
#include "ptzmr/util/error.h"
#include "ptzmr/util/progress.h"

#include <cstdio>
#include <memory>
#include <opencv2/imgcodecs.hpp>

namespace ptzmr::cli {
namespace {

struct MapCommandOptions {
  std::string views_dir;
  std::string out;
  std::string panorama;
  std::string poses_out;
  int max_panorama_width = 8192;
  int max_features = 4000;
  double inlier_px = 3.0;
  bool distortion = false;
  bool roll = false;
  bool no_panorama = false;
  int threads = 0;
  bool timings = false;
};

void WriteImageAtomically(const std::filesystem::path& path, const cv::Mat& image) {
  std::string ext = path.extension().string();
  Require(!ext.empty(), path.string() + ": the panorama file needs an extension (.png or .jpg)");
  std::vector<uchar> bytes;
  bool ok = false;
  try {
    ok = cv::imencode(ext, image, bytes);
  } catch (const cv::Exception&) {
    ok = false;
  }
  Require(ok, path.string() + ": cannot encode the panorama as " + ext);
  AtomicWriteText(path, std::string(bytes.begin(), bytes.end()));
}

void RunMap(const MapCommandOptions& o) {
  Require(!(o.no_panorama && !o.panorama.empty()), "--panorama and --no-panorama exclude each other");
  MapBuildOptions options;
  options.quiet = false;
  options.sift.max_features = o.max_features;
  options.poses.pairwise.inlier_threshold_px = o.inlier_px;
  options.poses.bundle.refine_distortion = o.distortion;
  options.poses.bundle.refine_roll = o.roll;
  options.poses.num_threads = o.threads;
  options.poses.bundle.num_threads = o.threads > 0 ? o.threads : 2;
  options.panorama.max_width = o.max_panorama_width;
  options.make_panorama = !o.no_panorama;
  options.panorama.print_timings = o.timings;
  // Fail on an unwritable output before the long work, not after.
  for (const std::string& out : {o.out, o.panorama, o.poses_out}) {
    if (out.empty())
      continue;
    const std::filesystem::path parent = std::filesystem::absolute(out).parent_path();
    Require(std::filesystem::is_directory(parent), out + ": folder " + parent.string() + " does not exist");
  }

  const MapBuildReport report = BuildMap(o.views_dir, options);
  for (const std::string& d : report.dropped_views)
    std::fprintf(stderr, "ptzmr map: warning: view left out: %s\n", d.c_str());

  SaveMap(o.out, report.map);
  if (!o.panorama.empty())
    WriteImageAtomically(o.panorama, report.map.panorama);
  if (!o.poses_out.empty()) {
    std::vector<ViewPoseRow> rows;
    for (const MapView& v : report.map.views)
      rows.push_back({v.name, v.pose.pan_deg(), v.pose.tilt_deg(), v.pose.focal_px});
    WriteViewPoses(o.poses_out, rows);
  }
  const BundleReport& ba = report.poses.bundle;
  std::printf("views: %zu posed, %zu left out (%d frames)\n", report.map.views.size(),
              report.dropped_views.size(), report.num_frames);
  if (report.photometric.attempted > 0)
    std::printf("photometric alignment: %d of %d left-out views posed (%.2f s)\n", report.photometric.posed,
                report.photometric.attempted, report.photometric.seconds);
  std::printf("pairs: %d candidates, %d verified; bundle adjustment: %d of %d matches kept, rms %.3f px, "
              "median %.3f px, pan offset to readings %.4f deg\n",
              report.poses.num_candidate_pairs, report.poses.num_verified_pairs, ba.num_inliers,
              ba.num_matches, ba.final_rms_px, ba.final_median_px, ba.pan_offset_deg);
  if (o.distortion)
    std::printf("distortion: k1 %.6f k2 %.6f\n", ba.distortion.k1, ba.distortion.k2);
  if (o.roll)
    std::printf("mount roll: %.4f deg\n", RadToDeg(ba.roll_rad));
  std::printf("key-rays: %zu from %d features\n", report.map.keyrays.size(),
              report.keyray_stats.num_features);
  const MapBuildTimings& t = report.timings;
  std::printf("pair refinement: %d of %d pairs, %d matches by patch alignment\n",
              report.poses.num_refined_pairs, report.poses.num_verified_pairs,
              report.poses.num_refined_matches);
  std::printf("time: %.2f s (load %.2f, background %.2f, sift %.2f, pairs %.2f, refine %.2f, bundle %.2f, "
              "consensus %.2f, panorama %.2f, key-rays %.2f)\n",
              t.total_s, t.load_s, t.background_s, t.features_s, t.pairwise_s, t.refine_s, t.bundle_s,
              t.consensus_s, t.panorama_s, t.keyrays_s);
  std::printf("map written to %s\n", o.out.c_str());
}

void AddMapCommand(CLI::App& app) {
  auto o = std::make_shared<MapCommandOptions>();
  CLI::App* sub =
      app.add_subcommand("map", "Build the panorama and key-ray map of a scene from background views");
  sub->footer(
      "Build the map of a scene from background views: one background per view (temporal median of its\n"
      "frames), SIFT features, pairwise rotations, a global bundle adjustment of every view's pan, tilt\n"
      "and focal length (gauge: the camera's pan readings), a seamless equirectangular panorama and the\n"
      "key-ray map. Views that cannot be posed are left out and named on standard error.");
  sub->add_option("--views", o->views_dir, "DATASET/background: folder with views.csv and its frames")
      ->required()
      ->check(CLI::ExistingDirectory);
  sub->add_option("--out", o->out, "Map file to write (SQLite; written atomically)")->required();
  sub->add_option("--panorama", o->panorama,
                  "Also write the panorama image (PNG keeps alpha; JPEG is black where unseen)");
  sub->add_option("--poses-out", o->poses_out,
                  "Also write the posed views as view,pan_deg,tilt_deg,focal_px");
  sub->add_option("--max-panorama-width", o->max_panorama_width, "Cap on the panorama width in px (0 = none)")
      ->capture_default_str();
  sub->add_flag("--no-panorama", o->no_panorama, "Skip the panorama (a map for tracking only)");
  sub->add_option("--max-features", o->max_features, "SIFT features per view, strongest first (0 = all)")
      ->capture_default_str();
  sub->add_option("--inlier-px", o->inlier_px, "Pairwise RANSAC inlier threshold in px")
      ->capture_default_str();
  sub->add_flag("--distortion", o->distortion,
                "Also estimate a lens distortion (k1, k2) common to all views");
  sub->add_flag("--roll", o->roll, "Also estimate a fixed roll of the camera on its mount");
  sub->add_option("--threads", o->threads, "Threads for matching and bundle adjustment (0 = all cores)")
      ->capture_default_str();
  sub->add_flag("--timings", o->timings,
                "Also print the seconds of the panorama's sub-stages (layout, low-resolution warps, gains, "
                "seams, pieces, blender feed, blend) on standard error (profiling)");
  sub->callback([o] { RunMap(*o); });
}

} // namespace

PTZMR_REGISTER_COMMAND(AddMapCommand, 20);

} // namespace ptzmr::cli
