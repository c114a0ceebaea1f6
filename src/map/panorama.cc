// ComposePanorama (panorama.h): input checks, the panorama size, and the order of the stages, each in
// its own file (panorama_internal.h): canvas and warps, exposure, seams, blending; the pipeline of
// OpenCV's stitching_detailed with this project's exact camera model.
#include "ptzmr/map/panorama.h"

#include "panorama_internal.h"
#include "ptzmr/geometry/angles.h"
#include "ptzmr/util/error.h"
#include "ptzmr/util/parallel.h"
#include "ptzmr/util/progress.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <string>
#include <thread>

namespace ptzmr {
namespace {

using Clock = std::chrono::steady_clock;

// Seconds since `since`, and `since` moved to now.
double Lap(Clock::time_point* since) {
  const Clock::time_point now = Clock::now();
  const double s = std::chrono::duration<double>(now - *since).count();
  *since = now;
  return s;
}

cv::Mat ToBgr(const cv::Mat& image) {
  if (image.type() == CV_8UC3)
    return image;
  cv::Mat out;
  if (image.type() == CV_8UC1)
    cv::cvtColor(image, out, cv::COLOR_GRAY2BGR);
  if (image.type() == CV_8UC4)
    cv::cvtColor(image, out, cv::COLOR_BGRA2BGR);
  return out;
}

} // namespace

void PanoramaOptions::Check() const {
  Require(max_width >= 0, "panorama: max_width must be ≥ 0");
  Require(width >= 0 && width % 2 == 0, "panorama: width must be 0 (automatic) or even");
  Require(std::isfinite(blend_strength) && blend_strength >= 0.0 && blend_strength <= 100.0,
          "panorama: blend_strength must be in [0, 100]");
  Require(std::isfinite(seam_megapix) && seam_megapix > 0.0, "panorama: seam_megapix must be > 0");
  Require(num_threads >= 0, "panorama: num_threads must be ≥ 0 (0 = all cores)");
  Require(std::isfinite(seam_total_megapix) && seam_total_megapix >= 0.0,
          "panorama: seam_total_megapix must be ≥ 0 (0 = no cap)");
  Require(interpolation == cv::INTER_NEAREST || interpolation == cv::INTER_LINEAR ||
              interpolation == cv::INTER_CUBIC || interpolation == cv::INTER_LANCZOS4,
          "panorama: interpolation must be nearest, linear, cubic or Lanczos");
}

PanoramaReport ComposePanorama(const std::vector<cv::Mat>& images, const std::vector<PtzPose>& poses,
                               const CameraIntrinsics& intr, const PanoramaOptions& options,
                               const std::vector<cv::Mat>& doubtful) {
  options.Check();
  Require(!images.empty(), "panorama: no views");
  Require(images.size() == poses.size(), "panorama: " + std::to_string(images.size()) + " images but " +
                                             std::to_string(poses.size()) + " poses");
  Require(doubtful.empty() || doubtful.size() == images.size(),
          "panorama: " + std::to_string(doubtful.size()) + " doubtful masks for " +
              std::to_string(images.size()) + " images");
  for (std::size_t i = 0; i < doubtful.size(); ++i) {
    Require(doubtful[i].empty() || (doubtful[i].type() == CV_8UC1 && doubtful[i].cols == intr.width &&
                                    doubtful[i].rows == intr.height),
            "panorama: doubtful mask " + std::to_string(i) + " must be 8-bit, of the camera's size");
  }
  Require(intr.width > 0 && intr.height > 0, "panorama: intrinsics without an image size");
  const int n = static_cast<int>(images.size());
  std::vector<cv::Mat> bgr(images.size());
  double max_focal = 0.0;
  for (int i = 0; i < n; ++i) {
    const cv::Mat& im = images[static_cast<std::size_t>(i)];
    Require(im.cols == intr.width && im.rows == intr.height,
            "panorama: view " + std::to_string(i) + " is " + std::to_string(im.cols) + "x" +
                std::to_string(im.rows) + ", the camera " + std::to_string(intr.width) + "x" +
                std::to_string(intr.height));
    Require(im.type() == CV_8UC1 || im.type() == CV_8UC3 || im.type() == CV_8UC4,
            "panorama: view " + std::to_string(i) + " must be 8-bit grey, BGR or BGRA");
    const PtzPose& p = poses[static_cast<std::size_t>(i)];
    Require(std::isfinite(p.pan_rad) && std::isfinite(p.tilt_rad) && std::isfinite(p.focal_px) &&
                p.focal_px > 0.0,
            "panorama: view " + std::to_string(i) + " has an invalid pose");
    bgr[static_cast<std::size_t>(i)] = ToBgr(im);
    max_focal = std::max(max_focal, p.focal_px);
  }
  PanoramaReport report;
  int pano_w = options.width;
  if (pano_w == 0) {
    pano_w = 2 * static_cast<int>(std::lround(kPi * max_focal));
    if (options.max_width > 0)
      pano_w = std::min(pano_w, options.max_width - options.max_width % 2);
  }
  pano_w = std::max(pano_w, 4);
  const int pano_h = pano_w / 2;
  report.px_per_rad = pano_w / (2.0 * kPi);

  using namespace panorama_detail;
  const Clock::time_point start = Clock::now();
  Clock::time_point lap = start;
  PanoramaTimings& t = report.timings;
  const CanvasLayout layout = LayOutCanvas(poses, intr, pano_w, options.blend_strength);
  const Canvas& canvas = layout.canvas;
  const std::vector<Piece>& pieces = layout.pieces;
  Progress progress("panorama", 2 * pieces.size() + 2, options.quiet);
  t.layout_s = Lap(&lap);

  // Low resolution: warps for gains and seams, at seam_megapix per view, and at most seam_total_megapix
  // over all pieces (the pairwise cuts cost about the summed overlaps: many views, coarser grid).
  double pieces_area = 0.0;
  for (const Piece& piece : pieces)
    pieces_area += piece.roi.area();
  double scale =
      std::min(1.0, std::sqrt(options.seam_megapix * 1e6 / (static_cast<double>(intr.width) * intr.height)));
  if (options.seam_total_megapix > 0.0)
    scale = std::min(scale, std::sqrt(options.seam_total_megapix * 1e6 / std::max(pieces_area, 1.0)));
  std::vector<cv::Rect> low_rects(pieces.size());
  std::vector<cv::Mat> low_images(pieces.size()), low_masks(pieces.size()), low_doubtful(pieces.size());
  ParallelFor(pieces.size(), options.num_threads, [&](std::size_t p) {
    low_rects[p] = ScaledRect(pieces[p].roi, scale);
    const std::size_t v = static_cast<std::size_t>(pieces[p].view);
    WarpToCanvas(bgr[v], poses[v], intr, canvas, low_rects[p], scale, cv::INTER_LINEAR, &low_images[p],
                 &low_masks[p]);
    if (!doubtful.empty() && !doubtful[v].empty()) {
      // Linear: a low-resolution pixel touching a doubtful one is doubtful.
      cv::Mat unused;
      WarpToCanvas(doubtful[v], poses[v], intr, canvas, low_rects[p], scale, cv::INTER_LINEAR,
                   &low_doubtful[p], &unused);
      low_doubtful[p] = low_doubtful[p] > 0;
    }
  });
  progress.Advance(pieces.size());
  t.low_warp_s = Lap(&lap);
  // Gains from the overlaps of pieces of different views.
  report.gains.assign(images.size(), 1.0);
  if (options.gain_compensation && n > 1)
    report.gains = OverlapGains(pieces, low_rects, low_images, low_masks, n);
  t.gains_s = Lap(&lap);
  // Seams on the gain-compensated low-resolution warps.
  const std::vector<cv::Mat> seam_masks = FindSeams(pieces, low_rects, low_images, low_masks, low_doubtful,
                                                    report.gains, options.seams, options.num_threads);
  progress.Advance();
  t.seams_s = Lap(&lap);

  // Full resolution: warp, gain, seam mask and fill of the pieces of a batch in parallel, then fed to
  // the blender in piece order (its float sums, and so the result, do not depend on the threads);
  // batches bound the memory to a few warped pieces.
  cv::Ptr<cv::detail::Blender> blender = MakeBlender(canvas, options);
  std::vector<bool> used(images.size(), false);
  const std::size_t threads = options.num_threads > 0 ? static_cast<std::size_t>(options.num_threads)
                                                      : std::max(1u, std::thread::hardware_concurrency());
  const std::size_t batch = 2 * threads;
  for (std::size_t first = 0; first < pieces.size(); first += batch) {
    const std::size_t count = std::min(batch, pieces.size() - first);
    std::vector<cv::Mat> warped(count), masks(count);
    ParallelFor(count, options.num_threads, [&](std::size_t k) {
      const std::size_t p = first + k;
      const std::size_t v = static_cast<std::size_t>(pieces[p].view);
      WarpToCanvas(bgr[v], poses[v], intr, canvas, pieces[p].roi, 1.0, options.interpolation, &warped[k],
                   &masks[k]);
      if (report.gains[v] != 1.0)
        warped[k].convertTo(warped[k], CV_8UC3, report.gains[v]);
      ApplySeamMask(seam_masks[p], low_rects[p], pieces[p].roi, scale, &masks[k]);
      if (cv::countNonZero(masks[k]) == 0) {
        masks[k].release();
        return;
      }
      if (options.blend == PanoramaOptions::Blend::kMultiBand)
        FillOutsideMask(masks[k], &warped[k]);
      warped[k].convertTo(warped[k], CV_16SC3);
    });
    t.pieces_s += Lap(&lap);
    for (std::size_t k = 0; k < count; ++k) {
      if (masks[k].empty())
        continue;
      used[static_cast<std::size_t>(pieces[first + k].view)] = true;
      blender->feed(warped[k], masks[k], pieces[first + k].roi.tl());
    }
    t.feed_s += Lap(&lap);
    progress.Advance(count);
  }
  for (int i = 0; i < n; ++i) {
    if (!used[static_cast<std::size_t>(i)])
      report.unused_views.push_back(i);
  }
  cv::Mat blended, blended_mask;
  blender->blend(blended, blended_mask);
  cv::Mat blended8;
  blended.convertTo(blended8, CV_8UC3);

  // Into the full sphere (columns modulo the width), alpha from the blend mask.
  report.panorama = cv::Mat::zeros(pano_h, pano_w, CV_8UC4);
  for (int y = 0; y < canvas.height; ++y) {
    const cv::Vec3b* src = blended8.ptr<cv::Vec3b>(y);
    const std::uint8_t* m = blended_mask.ptr<std::uint8_t>(y);
    cv::Vec4b* dst = report.panorama.ptr<cv::Vec4b>(y + canvas.row0);
    for (int x = canvas.margin; x < canvas.width - canvas.margin; ++x) {
      if (m[x] == 0)
        continue;
      const cv::Vec3b& c = src[x];
      dst[(x + canvas.col0) % pano_w] = cv::Vec4b(c[0], c[1], c[2], 255);
    }
  }
  cv::Mat alpha;
  cv::extractChannel(report.panorama, alpha, 3);
  report.covered = cv::boundingRect(alpha);
  progress.Advance();
  report.success = report.unused_views.size() < images.size();
  t.blend_s = Lap(&lap);
  t.total_s = std::chrono::duration<double>(Clock::now() - start).count();
  if (options.print_timings) {
    std::fprintf(
        stderr,
        "panorama %dx%d, %zu pieces: %.2f s (layout %.2f, low-res warps %.2f, gains %.2f, seams %.2f, "
        "pieces %.2f, feed %.2f, blend %.2f)\n",
        pano_w, pano_h, pieces.size(), t.total_s, t.layout_s, t.low_warp_s, t.gains_s, t.seams_s, t.pieces_s,
        t.feed_s, t.blend_s);
  }
  return report;
}

} // namespace ptzmr
