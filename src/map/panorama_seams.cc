// Seams of the panorama (ComposePanorama, panorama.h, step 4), at low resolution: each piece's
// domain is its warp mask less its doubtful pixels (consensus.h) where another view saw the ray with
// confidence (ghost removal by seam placement, Uyttendaele et al. 2001, as enblend's masks), then
// OpenCV's seam finders cut the domains: cv::detail::GraphCutSeamFinder on colour and gradient
// (Kwatra et al. 2003, as stitching_detailed's "gc_colorgrad") or cv::detail::VoronoiSeamFinder.
#include "panorama_internal.h"

#include <cstdint>
#include <opencv2/stitching/detail/seam_finders.hpp>

namespace ptzmr::panorama_detail {
namespace {

// The pixels each piece may take in the seam search: its warp mask without its doubtful pixels
// (consensus.h) where a piece of another view saw the ray with confidence, so that seams go around
// what a view's frames could not agree on when another view has it clean (ghost removal by seam
// placement, as Uyttendaele et al. 2001 and enblend's masks do).
std::vector<cv::Mat> SeamDomains(const std::vector<Piece>& pieces, const std::vector<cv::Rect>& rects,
                                 const std::vector<cv::Mat>& masks, const std::vector<cv::Mat>& doubtful) {
  std::vector<cv::Mat> domains(pieces.size());
  for (std::size_t p = 0; p < pieces.size(); ++p)
    domains[p] = masks[p].clone();
  for (std::size_t p = 0; p < pieces.size(); ++p) {
    if (doubtful[p].empty())
      continue;
    for (int y = 0; y < rects[p].height; ++y) {
      const std::uint8_t* d = doubtful[p].ptr<std::uint8_t>(y);
      std::uint8_t* m = domains[p].ptr<std::uint8_t>(y);
      for (int x = 0; x < rects[p].width; ++x) {
        if (d[x] == 0 || m[x] == 0)
          continue;
        const cv::Point at = rects[p].tl() + cv::Point(x, y);
        for (std::size_t q = 0; q < pieces.size(); ++q) {
          if (pieces[q].view == pieces[p].view || !rects[q].contains(at))
            continue;
          const cv::Point local = at - rects[q].tl();
          if (masks[q].at<std::uint8_t>(local) != 0 &&
              (doubtful[q].empty() || doubtful[q].at<std::uint8_t>(local) == 0)) {
            m[x] = 0;
            break;
          }
        }
      }
    }
  }
  return domains;
}

} // namespace

std::vector<cv::Mat> FindSeams(const std::vector<Piece>& pieces, const std::vector<cv::Rect>& rects,
                               const std::vector<cv::Mat>& images, const std::vector<cv::Mat>& masks,
                               const std::vector<cv::Mat>& doubtful, const std::vector<double>& gains,
                               PanoramaOptions::Seams seams) {
  std::vector<cv::UMat> seam_masks(pieces.size());
  const std::vector<cv::Mat> domains = SeamDomains(pieces, rects, masks, doubtful);
  for (std::size_t p = 0; p < pieces.size(); ++p)
    domains[p].copyTo(seam_masks[p]);
  if (seams != PanoramaOptions::Seams::kNone && pieces.size() > 1) {
    std::vector<cv::UMat> sources(pieces.size());
    std::vector<cv::Point> corners(pieces.size());
    for (std::size_t p = 0; p < pieces.size(); ++p) {
      images[p].convertTo(sources[p], CV_32F, gains[static_cast<std::size_t>(pieces[p].view)]);
      corners[p] = rects[p].tl();
    }
    if (seams == PanoramaOptions::Seams::kGraphCut) {
      cv::detail::GraphCutSeamFinder finder(cv::detail::GraphCutSeamFinderBase::COST_COLOR_GRAD);
      finder.find(sources, corners, seam_masks);
    } else {
      cv::detail::VoronoiSeamFinder finder;
      finder.find(sources, corners, seam_masks);
    }
  }
  std::vector<cv::Mat> out(pieces.size());
  for (std::size_t p = 0; p < pieces.size(); ++p)
    seam_masks[p].copyTo(out[p]);
  return out;
}

} // namespace ptzmr::panorama_detail
