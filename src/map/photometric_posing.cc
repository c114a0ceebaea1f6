// PoseLeftOutViews (photometric_align.h): the map builder's use of the photometric alignment.
#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/map/photometric_align.h"
#include "ptzmr/util/parallel.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>

namespace ptzmr {
namespace {

double HalfDiagonalFovRad(double focal_px, const CameraIntrinsics& intrinsics) {
  return std::atan(0.5 * std::hypot(intrinsics.width, intrinsics.height) / std::max(focal_px, 1.0));
}

std::string Fixed(double value, int digits) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", digits, value);
  return buffer;
}

Eigen::Vector3d Axis(const PtzPose& pose) {
  return MountFromCam(pose.pan_rad, pose.tilt_rad).col(2);
}

} // namespace

PhotometricPosingReport PoseLeftOutViews(const std::vector<ViewFeatures>& views,
                                         const CameraIntrinsics& intrinsics,
                                         const PhotometricAlignOptions& options, ViewPosesReport* poses) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  PhotometricPosingReport report;
  if (!intrinsics.distortion.IsZero() || poses->dropped.empty())
    return report;
  std::vector<double> focals;
  for (std::size_t v = 0; v < views.size(); ++v) {
    if (poses->kept[v])
      focals.push_back(poses->poses[v].focal_px);
  }
  if (focals.empty())
    return report;
  std::nth_element(focals.begin(), focals.begin() + static_cast<std::ptrdiff_t>(focals.size() / 2),
                   focals.end());
  const double median_focal = focals[focals.size() / 2];

  std::map<int, std::string> failure;               // last reason per attempted view
  std::map<int, std::vector<int>> references_tried; // reference set of the last attempt
  // Each pass aligns, in parallel, against the views posed before it: pass 0 against the views posed
  // by features only; later ones may use views posed photometrically (chained alignments add their
  // errors up: used only where nothing else overlaps, i.e. where the reference set changed).
  struct Task {
    int view = 0;
    PtzPose prior;
    std::vector<int> references;
    PhotometricAlignResult result;
  };
  for (bool progress = true; progress;) {
    progress = false;
    std::vector<Task> tasks;
    for (const DroppedView& d : poses->dropped) {
      const ViewFeatures& view = views[static_cast<std::size_t>(d.view)];
      if (!view.pan_deg || !view.tilt_deg || view.image.empty())
        continue;
      const double focal = view.focal_px && *view.focal_px > 0.0 ? *view.focal_px : median_focal;
      Task task{d.view, PtzPose::FromDegrees(*view.pan_deg, *view.tilt_deg, focal), {}, {}};
      // The nearest posed views whose field of view can overlap the reading's.
      std::vector<std::pair<double, int>> near;
      for (std::size_t u = 0; u < views.size(); ++u) {
        if (!poses->kept[u] || views[u].image.empty())
          continue;
        const PtzPose& pose = poses->poses[u];
        const double angle = AngleBetween(Axis(task.prior), Axis(pose));
        if (angle < HalfDiagonalFovRad(focal, intrinsics) + HalfDiagonalFovRad(pose.focal_px, intrinsics))
          near.emplace_back(angle, static_cast<int>(u));
      }
      std::sort(near.begin(), near.end());
      near.resize(std::min(near.size(), static_cast<std::size_t>(options.max_references)));
      for (const auto& [angle, u] : near)
        task.references.push_back(u);
      auto tried = references_tried.find(d.view);
      if (tried != references_tried.end() && tried->second == task.references)
        continue; // nothing new to align against
      references_tried[d.view] = task.references;
      tasks.push_back(std::move(task));
    }
    ParallelFor(tasks.size(), options.num_threads, [&](std::size_t k) {
      Task& task = tasks[k];
      std::vector<PhotometricReference> references;
      for (const int u : task.references)
        references.push_back(
            {views[static_cast<std::size_t>(u)].image, poses->poses[static_cast<std::size_t>(u)]});
      task.result = AlignPhotometric(views[static_cast<std::size_t>(task.view)].image, task.prior, references,
                                     intrinsics, options);
    });
    for (const Task& task : tasks) {
      const std::size_t v = static_cast<std::size_t>(task.view);
      const PhotometricAlignResult& result = task.result;
      if (!result.success) {
        failure[task.view] = result.reason;
        continue;
      }
      poses->kept[v] = true;
      poses->poses[v] = result.pose;
      if (poses->initial_poses.size() == views.size())
        poses->initial_poses[v] = task.prior;
      std::erase_if(poses->dropped, [&](const DroppedView& d) { return d.view == task.view; });
      failure.erase(task.view);
      report.posed_views.push_back(views[v].name);
      report.notes.push_back(views[v].name + ": " + std::to_string(task.references.size()) +
                             " references, sigma " + Fixed(result.std_px.maxCoeff(), 3) + " px, isotropy " +
                             Fixed(result.isotropy, 4) + ", correlation " + Fixed(result.correlation, 3) +
                             ", start spread " + Fixed(result.start_spread_px, 3) + " px");
      ++report.posed;
      progress = true;
    }
  }
  report.attempted = static_cast<int>(references_tried.size());
  for (DroppedView& d : poses->dropped) {
    auto it = failure.find(d.view);
    if (it != failure.end())
      d.reason += "; not posed photometrically: " + it->second;
  }
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

} // namespace ptzmr
