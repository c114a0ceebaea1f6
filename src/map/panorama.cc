// ComposePanorama (panorama.h): input checks, the panorama size, and the order of the stages, each in
// its own file (panorama_internal.h): canvas and warps, exposure, seams, blending; the pipeline of
// OpenCV's stitching_detailed with this project's exact camera model.
#include "ptzmr/map/panorama.h"

#include "panorama_internal.h"
#include "ptzmr/geometry/angles.h"
#include "ptzmr/util/error.h"
#include "ptzmr/util/progress.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <opencv2/imgproc.hpp>
#include <string>

namespace ptzmr {
namespace {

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
  Progress progress("panorama", static_cast<std::size_t>(3 * n + 2), options.quiet);

  using namespace panorama_detail;
  const CanvasLayout layout = LayOutCanvas(poses, intr, pano_w, options.blend_strength);
  const Canvas& canvas = layout.canvas;
  const std::vector<Piece>& pieces = layout.pieces;
  progress.Advance();

  // Low resolution: warps for gains and seams.
  const double scale =
      std::min(1.0, std::sqrt(options.seam_megapix * 1e6 / (static_cast<double>(intr.width) * intr.height)));
  std::vector<cv::Rect> low_rects(pieces.size());
  std::vector<cv::Mat> low_images(pieces.size()), low_masks(pieces.size()), low_doubtful(pieces.size());
  for (std::size_t p = 0; p < pieces.size(); ++p) {
    low_rects[p] = ScaledRect(pieces[p].roi, scale);
    const int v = pieces[p].view;
    WarpToCanvas(bgr[static_cast<std::size_t>(v)], poses[static_cast<std::size_t>(v)], intr, canvas,
                 low_rects[p], scale, cv::INTER_LINEAR, &low_images[p], &low_masks[p]);
    if (!doubtful.empty() && !doubtful[static_cast<std::size_t>(v)].empty()) {
      // Linear: a low-resolution pixel touching a doubtful one is doubtful.
      cv::Mat unused;
      WarpToCanvas(doubtful[static_cast<std::size_t>(v)], poses[static_cast<std::size_t>(v)], intr, canvas,
                   low_rects[p], scale, cv::INTER_LINEAR, &low_doubtful[p], &unused);
      low_doubtful[p] = low_doubtful[p] > 0;
    }
    progress.Advance();
  }
  // Gains from the overlaps of pieces of different views.
  report.gains.assign(images.size(), 1.0);
  if (options.gain_compensation && n > 1)
    report.gains = OverlapGains(pieces, low_rects, low_images, low_masks, n);
  // Seams on the gain-compensated low-resolution warps.
  const std::vector<cv::Mat> seam_masks =
      FindSeams(pieces, low_rects, low_images, low_masks, low_doubtful, report.gains, options.seams);
  progress.Advance();

  // Full resolution: warp, gain, seam mask, blend, one view at a time.
  cv::Ptr<cv::detail::Blender> blender = MakeBlender(canvas, options);
  std::vector<bool> used(images.size(), false);
  for (std::size_t p = 0; p < pieces.size(); ++p) {
    const int v = pieces[p].view;
    cv::Mat warped, mask;
    WarpToCanvas(bgr[static_cast<std::size_t>(v)], poses[static_cast<std::size_t>(v)], intr, canvas,
                 pieces[p].roi, 1.0, options.interpolation, &warped, &mask);
    if (report.gains[static_cast<std::size_t>(v)] != 1.0)
      warped.convertTo(warped, CV_8UC3, report.gains[static_cast<std::size_t>(v)]);
    // The low-resolution seam mask, dilated by a low-resolution pixel (so no seen pixel is lost to
    // the coarser grid) and looked up per full-resolution pixel.
    cv::Mat dilated;
    cv::dilate(seam_masks[p], dilated, cv::Mat());
    const cv::Rect& r = pieces[p].roi;
    const cv::Rect& lr = low_rects[p];
    for (int y = 0; y < r.height; ++y) {
      const int ly =
          std::clamp(static_cast<int>(std::floor((r.y + y + 0.5) * scale)) - lr.y, 0, lr.height - 1);
      const std::uint8_t* s = dilated.ptr<std::uint8_t>(ly);
      std::uint8_t* m = mask.ptr<std::uint8_t>(y);
      for (int x = 0; x < r.width; ++x) {
        const int lx =
            std::clamp(static_cast<int>(std::floor((r.x + x + 0.5) * scale)) - lr.x, 0, lr.width - 1);
        if (s[lx] == 0)
          m[x] = 0;
      }
    }
    if (cv::countNonZero(mask) > 0) {
      if (options.blend == PanoramaOptions::Blend::kMultiBand)
        FillOutsideMask(mask, &warped);
      used[static_cast<std::size_t>(v)] = true;
      cv::Mat warped_s;
      warped.convertTo(warped_s, CV_16SC3);
      blender->feed(warped_s, mask, r.tl());
    }
    progress.Advance();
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
  return report;
}

} // namespace ptzmr
