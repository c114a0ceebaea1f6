#include "ptzmr/map/map_builder.h"

#include "ptzmr/io/atomic_file.h"
#include "ptzmr/io/dataset.h"
#include "ptzmr/util/error.h"
#include "ptzmr/util/progress.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <opencv2/imgcodecs.hpp>

namespace ptzmr {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

struct ViewFrames {
  std::string name;
  std::vector<std::filesystem::path> files;
  std::optional<double> pan_deg, tilt_deg, focal_px; // the first reading given among the frames
};

std::vector<ViewFrames> GroupViews(const std::vector<ViewRow>& rows, const std::filesystem::path& dir) {
  std::vector<ViewFrames> views;
  std::map<std::string, std::size_t> index;
  for (const ViewRow& row : rows) {
    auto [it, inserted] = index.emplace(row.view, views.size());
    if (inserted)
      views.push_back({row.view, {}, {}, {}, {}});
    ViewFrames& view = views[it->second];
    view.files.push_back(dir / row.file);
    if (!view.pan_deg)
      view.pan_deg = row.pan_deg;
    if (!view.tilt_deg)
      view.tilt_deg = row.tilt_deg;
    if (!view.focal_px)
      view.focal_px = row.focal_px;
  }
  return views;
}

std::vector<cv::Mat> LoadFrames(const ViewFrames& view, cv::Size* size) {
  std::vector<cv::Mat> frames;
  for (const auto& file : view.files) {
    RequireReadableFile(file, "frame of view " + view.name);
    cv::Mat image = cv::imread(file.string(), cv::IMREAD_COLOR);
    Require(!image.empty(), file.string() + ": cannot decode the image (view " + view.name + ")");
    if (size->empty())
      *size = image.size();
    Require(image.size() == *size, file.string() + ": image is " + std::to_string(image.cols) + "x" +
                                       std::to_string(image.rows) + ", the others are " +
                                       std::to_string(size->width) + "x" + std::to_string(size->height));
    frames.push_back(std::move(image));
  }
  return frames;
}

} // namespace

SiftOptions PoseSiftOptions(const MapBuildOptions& options, int image_width) {
  SiftOptions sift = options.sift;
  const double min_scale = static_cast<double>(options.pose_detection_min_width) / std::max(image_width, 1);
  sift.detection_scale = std::min(1.0, std::max(options.pose_detection_scale, min_scale));
  return sift;
}

void MapBuildOptions::Check() const {
  Require(pose_detection_scale > 0.05 && pose_detection_scale <= 1.0,
          "map: pose_detection_scale must lie in (0.05, 1]");
  Require(pose_detection_min_width >= 0, "map: pose_detection_min_width must not be negative");
  Require(num_threads >= 0, "map: num_threads must not be negative");
  background.Check();
  sift.Check();
  poses.Check();
  panorama.Check();
  keyrays.Check();
  consensus.Check();
  photometric.Check();
}

MapBuildReport BuildMap(const std::filesystem::path& views_dir, const MapBuildOptions& options) {
  options.Check();
  const auto start = Clock::now();
  MapBuildReport report;
  const std::filesystem::path views_csv = views_dir / "views.csv";
  RequireReadableFile(views_csv, "views file");
  const std::vector<ViewFrames> groups = GroupViews(ReadViews(views_csv), views_dir);
  Require(groups.size() >= 2, views_csv.string() + ": at least two views are needed to build a map");

  // Stage 1: backgrounds.
  std::vector<cv::Mat> backgrounds(groups.size());
  std::vector<int> num_frames(groups.size(), 0);
  cv::Size size;
  {
    Progress progress("backgrounds", groups.size(), options.quiet);
    for (std::size_t v = 0; v < groups.size(); ++v) {
      const auto load_start = Clock::now();
      std::vector<cv::Mat> frames = LoadFrames(groups[v], &size);
      report.timings.load_s += Seconds(load_start);
      const auto background_start = Clock::now();
      backgrounds[v] = MedianBackground(frames, options.background);
      report.timings.background_s += Seconds(background_start);
      num_frames[v] = static_cast<int>(frames.size());
      report.num_frames += num_frames[v];
      report.view_names.push_back(groups[v].name);
      progress.Advance();
    }
  }
  const CameraIntrinsics intrinsics = CameraIntrinsics::Centered(size.width, size.height);

  // Stage 2: features and poses.
  auto features_start = Clock::now();
  std::vector<ViewFeatures> views(groups.size());
  const SiftOptions pose_sift = PoseSiftOptions(options, size.width);
  {
    if (!options.quiet)
      std::fprintf(stderr, "SIFT features of %zu views (pose stage, scale %.2f)\n", groups.size(),
                   pose_sift.detection_scale);
    std::vector<FeatureSet> features = DetectSiftEach(backgrounds, pose_sift, options.num_threads);
    for (std::size_t v = 0; v < groups.size(); ++v) {
      views[v] = {groups[v].name,     std::move(features[v]), groups[v].pan_deg,
                  groups[v].tilt_deg, groups[v].focal_px,     RefinementImage(backgrounds[v])};
    }
  }
  report.timings.pose_features_s = report.timings.features_s = Seconds(features_start);
  ViewPosesOptions pose_options = options.poses;
  pose_options.quiet = options.quiet;
  report.poses = EstimateViewPoses(views, intrinsics, pose_options);
  report.timings.pairwise_s = report.poses.pairwise_seconds;
  report.timings.bundle_s = report.poses.bundle_seconds;
  report.timings.refine_s = report.poses.refine_seconds;
  if (options.photometric_posing) {
    report.photometric = PoseLeftOutViews(views, intrinsics, options.photometric, &report.poses);
    report.timings.photometric_s = report.photometric.seconds;
    if (!options.quiet && report.photometric.attempted > 0)
      std::fprintf(stderr, "photometric alignment: %d of %d left-out views posed\n", report.photometric.posed,
                   report.photometric.attempted);
    for (const std::string& note : report.photometric.notes)
      if (!options.quiet)
        std::fprintf(stderr, "  posed photometrically: %s\n", note.c_str());
  }
  for (const DroppedView& d : report.poses.dropped)
    report.dropped_views.push_back(d.name + ": " + d.reason);

  CameraIntrinsics camera = intrinsics;
  camera.distortion = report.poses.bundle.distortion;
  std::vector<cv::Mat> kept_images;
  std::vector<PtzPose> kept_poses;
  std::vector<ViewObservations> observations;
  for (std::size_t v = 0; v < groups.size(); ++v) {
    if (!report.poses.kept[v])
      continue;
    report.map.views.push_back({groups[v].name, report.poses.poses[v], num_frames[v]});
    kept_images.push_back(backgrounds[v]);
    kept_poses.push_back(report.poses.poses[v]);
    observations.push_back({std::move(views[v].features), report.poses.poses[v], camera});
  }
  // Stage 4 needs every feature at full resolution (the tracker matches against them).
  if (pose_sift.detection_scale < 1.0) {
    const auto keyray_features_start = Clock::now();
    if (!options.quiet)
      std::fprintf(stderr, "SIFT features of %zu views (key-rays, full resolution)\n", kept_images.size());
    std::vector<FeatureSet> full = DetectSiftEach(kept_images, options.sift, options.num_threads);
    for (std::size_t k = 0; k < full.size(); ++k)
      observations[k].features = std::move(full[k]);
    report.timings.features_s += Seconds(keyray_features_start);
  }
  report.map.camera = camera;

  // Stage 3: panorama (from consensus backgrounds, stage 2b; seams away from their doubtful pixels).
  if (options.make_panorama) {
    std::vector<cv::Mat> kept_doubtful;
    if (options.consensus_backgrounds) {
      const auto consensus_start = Clock::now();
      std::vector<cv::Mat> all, doubtful;
      const auto frames_of = [&](std::size_t v) {
        cv::Size frame_size(camera.width, camera.height);
        return LoadFrames(groups[v], &frame_size);
      };
      ConsensusBackgrounds(frames_of, report.poses.poses, report.poses.kept, num_frames, camera,
                           options.consensus, options.quiet, &all, &doubtful);
      kept_images.clear();
      for (std::size_t v = 0; v < groups.size(); ++v) {
        if (report.poses.kept[v]) {
          kept_images.push_back(all[v].empty() ? backgrounds[v] : all[v]);
          kept_doubtful.push_back(doubtful[v]);
        }
      }
      report.timings.consensus_s = Seconds(consensus_start);
    }
    const auto panorama_start = Clock::now();
    PanoramaOptions panorama_options = options.panorama;
    panorama_options.quiet = options.quiet;
    PanoramaReport panorama =
        ComposePanorama(kept_images, kept_poses, camera, panorama_options, kept_doubtful);
    Require(panorama.success, "the panorama could not be composed");
    report.map.panorama = panorama.panorama;
    report.timings.panorama_s = Seconds(panorama_start);
  }

  // Stage 4: key-rays.
  const auto keyrays_start = Clock::now();
  KeyRayBuildOptions keyray_options = options.keyrays;
  keyray_options.quiet = options.quiet;
  report.map.keyrays = KeyRayMap::Build(observations, keyray_options, &report.keyray_stats);
  report.timings.keyrays_s = Seconds(keyrays_start);
  report.timings.total_s = Seconds(start);
  return report;
}

} // namespace ptzmr
