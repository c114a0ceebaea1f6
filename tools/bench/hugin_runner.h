// Hugin's command-line pipeline (hugin-tools) for the poses of a rotation-only panorama, as a column of
// ptzmr_map_bench. It runs the tools Hugin's users run, each as a child process with a timeout, in a
// temporary folder that is always removed:
//   pto_gen      one project of the views, one hfov from the median focal reading (as from EXIF)
//   pto_var      lenses unlinked (each view its own hfov), the readings' pan/tilt as yaw/pitch when
//                prealigned, optimiser variables y, p, r, v of every image but the anchor's position
//   cpfind       control points, --prealigned (only pairs that overlap by the readings; ptzmr's pair
//                candidates come from the readings too) when every view has pan and tilt readings,
//                --multirow (Hugin's default strategy) otherwise; images halved first (its default)
//   cpclean      statistical removal of wrong control points (pairwise, then whole panorama); as it
//                skips the whole-panorama step when an image is unconnected, such images are first
//                removed (as a Hugin user would): a project of the connected views gets their points
//   autooptimiser -p (multirow only: pairwise initial positions), then -n: Hugin's "Positions and View
//                (y,p,r,v)" with per-image hfov and no lens distortion (the data sets have none). The
//                one-liner `autooptimiser -a -m -l -s` adds photometry (-m), levelling (-l, a gauge) and
//                output size (-s), none of which moves the poses, and with pto_gen's linked lens it fits
//                one hfov plus distortion a, b, c instead of a focal length per view.
// The optimised yaw/pitch/roll/hfov become OpenCV-style cameras (R camera→world in OpenCV's camera
// axes, focal in pixels), so the bench turns them onto the truth with the same global rotation as the
// OpenCV columns. Views outside the biggest group connected by control points are not kept.
#pragma once

#include "ptzmr/io/dataset.h"

#include <opencv2/core.hpp>
#include <opencv2/stitching/detail/camera.hpp>
#include <string>
#include <vector>

namespace ptzmr::bench {

struct HuginOptions {
  enum class Matching { kAuto, kPrealigned, kMultirow };
  Matching matching = Matching::kAuto; // kAuto: prealigned when every view has pan and tilt readings
  bool per_image_fov = true;           // unlink v: each view its own focal length
  bool full_scale = false;             // cpfind --fullscale (by default it halves the images first)
  double timeout_s = 900.0;            // per tool; a hung cpfind is killed (with its process group)
  void Check() const;
};

struct HuginReport {
  bool available = false; // hugin-tools found on PATH
  bool ok = false;        // every tool finished with status 0 and the result was parsed
  std::string method = "hugin";
  std::string note;         // why not available / not ok, or the matching mode used
  double seconds = 0.0;     // wall time of the whole Hugin pipeline (writing the images not included)
  double cpu_seconds = 0.0; // user + system CPU time of the tools (getrusage(RUSAGE_CHILDREN))
  std::string stages;       // per-tool wall seconds, for the bench's log
  int control_points = 0;   // after cpclean
  // Views of the biggest component connected by control points, with their optimised cameras.
  std::vector<cv::detail::CameraParams> cameras;
  std::vector<int> indices;             // input index of each camera (like cv::Stitcher::component())
  std::vector<std::string> unconnected; // names of the views left out
};

// images[i] is the background of view names[i], readings[i] its row of views.csv.
HuginReport RunHugin(const std::vector<cv::Mat>& images, const std::vector<std::string>& names,
                     const std::vector<ViewRow>& readings, const HuginOptions& options = {});

} // namespace ptzmr::bench
