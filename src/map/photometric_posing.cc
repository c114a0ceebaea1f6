// PoseLeftOutViews (photometric_align.h): the map builder's use of the photometric alignment.
#include "fixed_text.h"
#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/map/focal_statistics.h"
#include "ptzmr/map/photometric_align.h"
#include "ptzmr/util/parallel.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <set>

namespace ptzmr {
namespace {

double HalfDiagonalFovRad(double focal_px, const CameraIntrinsics& intrinsics) {
  return std::atan(0.5 * std::hypot(intrinsics.width, intrinsics.height) / std::max(focal_px, 1.0));
}

using map_detail::Fixed;

Eigen::Vector3d Axis(const PtzPose& pose) {
  return MountFromCam(pose.pan_rad, pose.tilt_rad).col(2);
}

// The focal prior of a target whose focal reading is `reading` (0: none) from its references: the
// sweep is at one zoom, so the references' robust focal (median of ln f, σ their MAD spread, floored)
// tells the target's focal better than its own reading — but only when its reading agrees with the
// references' readings (|ln ratio| ≤ agreement × the readings' noise): otherwise the target was taken
// at another zoom and gets no prior. No reading: nothing to check, no prior.
FocalPrior PriorFromReferences(const std::vector<ViewFeatures>& views, const std::vector<PtzPose>& poses,
                               const std::vector<int>& references, double reading, double reading_noise,
                               const PhotometricAlignOptions& options) {
  FocalPrior prior;
  if (!(reading > 0.0) || !(reading_noise > 0.0))
    return prior;
  std::vector<double> ln_readings, ln_focals;
  for (const int u : references) {
    const ViewFeatures& view = views[static_cast<std::size_t>(u)];
    if (view.focal_px && *view.focal_px > 0.0)
      ln_readings.push_back(std::log(*view.focal_px));
    ln_focals.push_back(std::log(poses[static_cast<std::size_t>(u)].focal_px));
  }
  if (ln_readings.empty() || ln_focals.empty())
    return prior;
  if (!FocalReadingAgrees(std::log(reading), MedianOf(ln_readings), ln_readings.size(), reading_noise,
                          options.focal_agreement))
    return prior;
  prior.active = true;
  prior.focal_px = std::exp(MedianOf(ln_focals));
  prior.sigma = FocalPriorSigma(ln_focals, options.min_focal_prior_sigma);
  return prior;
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
  const double median_focal = MedianOf(focals);
  // The views posed by features (references of first choice) and the focal readings' noise: the
  // robust spread of ln(reading / estimate) over them (a common scale error of the readings cancels).
  const std::vector<char> feature_posed(poses->kept.begin(), poses->kept.end());
  std::vector<double> reading_errors;
  for (std::size_t v = 0; v < views.size(); ++v) {
    if (feature_posed[v] && views[v].focal_px && *views[v].focal_px > 0.0)
      reading_errors.push_back(std::log(*views[v].focal_px / poses->poses[v].focal_px));
  }
  const double reading_noise = FocalReadingNoise(reading_errors, options.min_reading_noise);

  std::map<int, std::string> failure;                         // last reason per attempted view
  std::map<int, std::set<std::vector<int>>> references_tried; // reference sets of the attempts
  // Each pass aligns, in parallel, against the views posed before it: pass 0 against the views posed
  // by features only; later ones may use views posed photometrically (chained alignments add their
  // errors up: used only where nothing else overlaps, i.e. where the reference set changed).
  struct Task {
    int view = 0;
    PtzPose reading, prior;
    std::vector<int> references;
    FocalPrior focal_prior;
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
      Task task;
      task.view = d.view;
      task.reading = task.prior = PtzPose::FromDegrees(*view.pan_deg, *view.tilt_deg, focal);
      // The nearest posed views whose field of view can overlap the reading's: feature-posed ones
      // first (chaining adds errors up), all posed ones where those are none or failed.
      std::vector<std::pair<double, int>> near, all;
      for (std::size_t u = 0; u < views.size(); ++u) {
        if (!poses->kept[u] || views[u].image.empty())
          continue;
        const PtzPose& pose = poses->poses[u];
        const double angle = AngleBetween(Axis(task.prior), Axis(pose));
        if (angle < HalfDiagonalFovRad(focal, intrinsics) + HalfDiagonalFovRad(pose.focal_px, intrinsics)) {
          all.emplace_back(angle, static_cast<int>(u));
          if (feature_posed[u])
            near.emplace_back(angle, static_cast<int>(u));
        }
      }
      std::set<std::vector<int>>& tried = references_tried[d.view];
      for (std::vector<std::pair<double, int>>* candidates : {&near, &all}) {
        std::sort(candidates->begin(), candidates->end());
        candidates->resize(std::min(candidates->size(), static_cast<std::size_t>(options.max_references)));
        std::vector<int> set;
        for (const auto& [angle, u] : *candidates)
          set.push_back(u);
        if (!set.empty() && !tried.contains(set)) {
          task.references = set;
          break;
        }
      }
      if (task.references.empty()) {
        if (tried.empty())
          references_tried.erase(d.view);
        continue; // nothing new to align against
      }
      tried.insert(task.references);
      if (options.focal_prior) {
        task.focal_prior = PriorFromReferences(views, poses->poses, task.references,
                                               view.focal_px ? *view.focal_px : 0.0, reading_noise, options);
        if (task.focal_prior.active)
          task.prior.focal_px = task.focal_prior.focal_px; // a better start than the reading
      }
      tasks.push_back(std::move(task));
    }
    ParallelFor(tasks.size(), options.num_threads, [&](std::size_t k) {
      Task& task = tasks[k];
      std::vector<PhotometricReference> references;
      for (const int u : task.references)
        references.push_back(
            {views[static_cast<std::size_t>(u)].image, poses->poses[static_cast<std::size_t>(u)]});
      task.result = AlignPhotometric(views[static_cast<std::size_t>(task.view)].image, task.prior, references,
                                     intrinsics, options, task.focal_prior);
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
        poses->initial_poses[v] = task.reading;
      std::erase_if(poses->dropped, [&](const DroppedView& d) { return d.view == task.view; });
      failure.erase(task.view);
      report.posed_views.push_back(views[v].name);
      const std::string prior_note = task.focal_prior.active
                                         ? "focal prior " + Fixed(task.focal_prior.focal_px, 2) + " px +- " +
                                               Fixed(100.0 * task.focal_prior.sigma, 3) + " %"
                                         : "no focal prior";
      report.with_focal_prior += task.focal_prior.active ? 1 : 0;
      std::string names;
      for (const int u : task.references)
        names += (names.empty() ? "" : " ") + views[static_cast<std::size_t>(u)].name;
      report.notes.push_back(views[v].name + ": references " + names + ", " + prior_note + ", sigma " +
                             Fixed(result.std_px.maxCoeff(), 3) + " px, isotropy " +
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
