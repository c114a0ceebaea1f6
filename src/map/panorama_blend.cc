// Blending of the panorama (ComposePanorama, panorama.h, step 5): multi-band blending
// (cv::detail::MultiBandBlender, Burt & Adelson 1983) or feathering (cv::detail::FeatherBlender), with
// the number of bands from the blend width as stitching_detailed's --blend_strength; before feeding, a
// view's pixels outside its seam are replaced by a push-pull continuation of those inside (as
// enblend's masks), so the coarse bands read nothing from outside the seam.
#include "panorama_internal.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace ptzmr::panorama_detail {

// Replaces the pixels of `image` (CV_8UC3) outside `mask` by a smooth continuation of those inside
// (push-pull: masked means up a pyramid, then filled back down). Multi-band blending reads pixels
// outside a view's mask through its Laplacian pyramid, so an occluder just outside the seam would
// leak into the coarse bands; with the fill it cannot (what enblend does with its masks).
void FillOutsideMask(const cv::Mat& mask, cv::Mat* image) {
  if (cv::countNonZero(mask) == 0 || cv::countNonZero(mask) == static_cast<int>(mask.total()))
    return;
  std::vector<cv::Mat> colour(1), weight(1);
  mask.convertTo(weight[0], CV_32F, 1.0 / 255.0);
  image->convertTo(colour[0], CV_32FC3);
  cv::Mat w3;
  cv::cvtColor(weight[0], w3, cv::COLOR_GRAY2BGR);
  colour[0] = colour[0].mul(w3);
  while (colour.back().cols > 1 && colour.back().rows > 1 && colour.size() < 12) {
    cv::Mat c, w;
    cv::pyrDown(colour.back(), c);
    cv::pyrDown(weight.back(), w);
    colour.push_back(c);
    weight.push_back(w);
  }
  // Normalised colour at the coarsest level, then each finer level keeps its own where it has weight.
  const auto normalise = [](const cv::Mat& c, const cv::Mat& w) {
    cv::Mat w3n, out;
    cv::cvtColor(cv::max(w, 1e-6), w3n, cv::COLOR_GRAY2BGR);
    cv::divide(c, w3n, out);
    return out;
  };
  cv::Mat filled = normalise(colour.back(), weight.back());
  for (int level = static_cast<int>(colour.size()) - 2; level >= 0; --level) {
    const std::size_t l = static_cast<std::size_t>(level);
    cv::Mat up;
    cv::pyrUp(filled, up, colour[l].size());
    const cv::Mat own = normalise(colour[l], weight[l]);
    cv::Mat alpha, alpha3;
    cv::min(weight[l] * 4.0, 1.0, alpha); // trust the level's own mean where it has enough weight
    cv::cvtColor(alpha, alpha3, cv::COLOR_GRAY2BGR);
    cv::Mat one_minus;
    cv::subtract(cv::Scalar::all(1.0), alpha3, one_minus);
    filled = own.mul(alpha3) + up.mul(one_minus);
  }
  cv::Mat filled8;
  filled.convertTo(filled8, CV_8UC3);
  filled8.copyTo(*image, mask == 0);
}

cv::Ptr<cv::detail::Blender> MakeBlender(const Canvas& canvas, const PanoramaOptions& options) {
  const cv::Rect canvas_rect(0, 0, canvas.width, canvas.height);
  const double blend_width =
      std::sqrt(static_cast<double>(canvas.width) * canvas.height) * options.blend_strength / 100.0;
  cv::Ptr<cv::detail::Blender> blender;
  if (blend_width < 1.0) {
    blender = cv::detail::Blender::createDefault(cv::detail::Blender::NO);
  } else if (options.blend == PanoramaOptions::Blend::kMultiBand) {
    const int bands = std::max(1, static_cast<int>(std::ceil(std::log(blend_width) / std::log(2.0))) - 1);
    blender = cv::makePtr<cv::detail::MultiBandBlender>(false, bands);
  } else {
    blender = cv::makePtr<cv::detail::FeatherBlender>(static_cast<float>(1.0 / blend_width));
  }
  blender->prepare(canvas_rect);
  return blender;
}

} // namespace ptzmr::panorama_detail
