// Seams of the panorama (ComposePanorama, panorama.h, step 4), at low resolution: each piece's
// domain is its warp mask less its doubtful pixels (consensus.h) where another view saw the ray with
// confidence (ghost removal by seam placement, Uyttendaele et al. 2001, as enblend's masks), then
// OpenCV's seam finders cut the domains: cv::detail::GraphCutSeamFinder on colour and gradient
// (Kwatra et al. 2003, as stitching_detailed's "gc_colorgrad") or cv::detail::VoronoiSeamFinder.
#include "panorama_internal.h"
#include "ptzmr/util/parallel.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <opencv2/imgproc.hpp>
#include <opencv2/stitching/detail/seam_finders.hpp>
#include <utility>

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

// Whether masks a and b (CV_8U, at canvas rects ra and rb) are both set at some pixel.
bool MasksMeet(const cv::UMat& a, const cv::Rect& ra, const cv::UMat& b, const cv::Rect& rb) {
  const cv::Rect roi = ra & rb;
  const cv::Mat ma = a.getMat(cv::ACCESS_READ), mb = b.getMat(cv::ACCESS_READ);
  for (int y = roi.y; y < roi.y + roi.height; ++y) {
    const std::uint8_t* pa = ma.ptr<std::uint8_t>(y - ra.y) + (roi.x - ra.x);
    const std::uint8_t* pb = mb.ptr<std::uint8_t>(y - rb.y) + (roi.x - rb.x);
    for (int x = 0; x < roi.width; ++x) {
      if (pa[x] != 0 && pb[x] != 0)
        return true;
    }
  }
  return false;
}

} // namespace

std::vector<std::vector<std::pair<int, int>>> SeamRounds(const std::vector<std::pair<int, int>>& pairs,
                                                         std::size_t num_pieces) {
  std::vector<std::vector<std::pair<int, int>>> rounds;
  std::vector<std::size_t> next_round(num_pieces, 0); // the first round after the last pair of a piece
  for (const auto& [i, j] : pairs) {
    const std::size_t a = static_cast<std::size_t>(i), b = static_cast<std::size_t>(j);
    const std::size_t r = std::max(next_round[a], next_round[b]);
    if (r == rounds.size())
      rounds.emplace_back();
    rounds[r].emplace_back(i, j);
    next_round[a] = next_round[b] = r + 1;
  }
  return rounds;
}

std::vector<cv::Mat> FindSeams(const std::vector<Piece>& pieces, const std::vector<cv::Rect>& rects,
                               const std::vector<cv::Mat>& images, const std::vector<cv::Mat>& masks,
                               const std::vector<cv::Mat>& doubtful, const std::vector<double>& gains,
                               PanoramaOptions::Seams seams, int num_threads) {
  std::vector<cv::UMat> seam_masks(pieces.size());
  const std::vector<cv::Mat> domains = SeamDomains(pieces, rects, masks, doubtful);
  for (std::size_t p = 0; p < pieces.size(); ++p)
    domains[p].copyTo(seam_masks[p]);
  if (seams != PanoramaOptions::Seams::kNone && pieces.size() > 1) {
    std::vector<cv::UMat> sources(pieces.size());
    ParallelFor(pieces.size(), num_threads, [&](std::size_t p) {
      images[p].convertTo(sources[p], CV_32F, gains[static_cast<std::size_t>(pieces[p].view)]);
    });
    // OpenCV's pairwise finders cut the pairs of overlapping pieces one after the other (i < j in
    // lexicographic order), each cut reading the two masks of its pair and clearing one of them where
    // both are set. So a pair whose masks do not meet changes nothing (and masks only shrink: it never
    // will), and rounds of pairs of distinct pieces, each piece's pairs in their order, each round cut
    // in parallel, give exactly the masks of the sequential loop.
    std::vector<std::pair<int, int>> pairs;
    for (std::size_t i = 0; i < pieces.size(); ++i) {
      for (std::size_t j = i + 1; j < pieces.size(); ++j) {
        if (!(rects[i] & rects[j]).empty() && MasksMeet(seam_masks[i], rects[i], seam_masks[j], rects[j]))
          pairs.emplace_back(static_cast<int>(i), static_cast<int>(j));
      }
    }
    for (const std::vector<std::pair<int, int>>& round : SeamRounds(pairs, pieces.size())) {
      ParallelFor(round.size(), num_threads, [&](std::size_t k) {
        const std::size_t i = static_cast<std::size_t>(round[k].first);
        const std::size_t j = static_cast<std::size_t>(round[k].second);
        // A cut only narrows the masks where both are set; earlier cuts may have left none.
        if (!MasksMeet(seam_masks[i], rects[i], seam_masks[j], rects[j]))
          return;
        // The finders read the pair's overlap and a band of kGap pixels around it (OpenCV's `gap`): the
        // pieces cropped to that (views into them) give the same cut for less work, the gradients of the
        // colour-gradient cost included (filters of a view read the pixels around it).
        constexpr int kGap = 10;
        const cv::Rect band = ((rects[i] & rects[j]) - cv::Point(kGap, kGap)) + cv::Size(2 * kGap, 2 * kGap);
        const cv::Rect crop_i = band & rects[i], crop_j = band & rects[j];
        const std::vector<cv::UMat> pair_sources = {sources[i](crop_i - rects[i].tl()),
                                                    sources[j](crop_j - rects[j].tl())};
        const std::vector<cv::Point> pair_corners = {crop_i.tl(), crop_j.tl()};
        std::vector<cv::UMat> pair_masks = {seam_masks[i](crop_i - rects[i].tl()),
                                            seam_masks[j](crop_j - rects[j].tl())}; // views of the masks
        if (seams == PanoramaOptions::Seams::kGraphCut) {
          cv::detail::GraphCutSeamFinder finder(cv::detail::GraphCutSeamFinderBase::COST_COLOR_GRAD);
          finder.find(pair_sources, pair_corners, pair_masks);
        } else {
          cv::detail::VoronoiSeamFinder finder;
          finder.find(pair_sources, pair_corners, pair_masks);
        }
      });
    }
  }
  std::vector<cv::Mat> out(pieces.size());
  for (std::size_t p = 0; p < pieces.size(); ++p)
    seam_masks[p].copyTo(out[p]);
  return out;
}

void ApplySeamMask(const cv::Mat& low_seam, const cv::Rect& low_rect, const cv::Rect& rect, double scale,
                   cv::Mat* mask) {
  cv::Mat dilated;
  cv::dilate(low_seam, dilated, cv::Mat());
  std::vector<int> low_x(static_cast<std::size_t>(rect.width));
  for (int x = 0; x < rect.width; ++x) {
    low_x[static_cast<std::size_t>(x)] = std::clamp(
        static_cast<int>(std::floor((rect.x + x + 0.5) * scale)) - low_rect.x, 0, low_rect.width - 1);
  }
  for (int y = 0; y < rect.height; ++y) {
    const int ly = std::clamp(static_cast<int>(std::floor((rect.y + y + 0.5) * scale)) - low_rect.y, 0,
                              low_rect.height - 1);
    const std::uint8_t* s = dilated.ptr<std::uint8_t>(ly);
    std::uint8_t* m = mask->ptr<std::uint8_t>(y);
    for (int x = 0; x < rect.width; ++x) {
      if (s[low_x[static_cast<std::size_t>(x)]] == 0)
        m[x] = 0;
    }
  }
}

} // namespace ptzmr::panorama_detail
