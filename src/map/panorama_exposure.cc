// Exposure compensation of the panorama (ComposePanorama, panorama.h, step 3): one gain per view by
// least squares on the mean intensities of the overlaps, with a prior pulling gains to 1 (Brown &
// Lowe, IJCV 2007, §6; the model of OpenCV's cv::detail::GainCompensator, with a weaker prior).
#include "panorama_internal.h"

#include <Eigen/Dense>
#include <cmath>
#include <cstdint>

namespace ptzmr::panorama_detail {
namespace {

// One gain per view: least squares on the mean intensities Ī_ij of view i where it overlaps view j,
//   Σ_ij N_ij ((g_i Ī_ij − g_j Ī_ji)² / σ_N² + (1 − g_i)² / σ_g²),  σ_N = 10, σ_g = 1
// (Brown & Lowe 2007, §6, as OpenCV's GainCompensator, with a weaker prior σ_g, see below).
std::vector<double> SolveGains(const std::vector<std::vector<double>>& count,
                               const std::vector<std::vector<double>>& mean) {
  const int n = static_cast<int>(count.size());
  // σ_g = 1 rather than the paper's 0.1: at mean intensity ~100 a prior of 0.1 weighs as much as the data
  // and leaves ~10 % of a 1.25x exposure step visible; the prior only has to fix the overall level.
  constexpr double kSigmaN = 10.0, kSigmaG = 1.0;
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(n);
  for (int i = 0; i < n; ++i) {
    a(i, i) += 1e-9; // views without overlaps keep gain 1
    b(i) += 1e-9;
    for (int j = 0; j < n; ++j) {
      if (i == j)
        continue;
      const double nij = count[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
      if (nij <= 0.0)
        continue;
      const double iij = mean[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
      const double iji = mean[static_cast<std::size_t>(j)][static_cast<std::size_t>(i)];
      // ∂/∂g_i of the (i, j) and (j, i) terms.
      a(i, i) += 2.0 * nij * (iij * iij / (kSigmaN * kSigmaN)) + nij / (kSigmaG * kSigmaG);
      a(i, j) -= 2.0 * nij * iij * iji / (kSigmaN * kSigmaN);
      b(i) += nij / (kSigmaG * kSigmaG);
    }
  }
  const Eigen::VectorXd g = a.ldlt().solve(b);
  std::vector<double> gains(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i)
    gains[static_cast<std::size_t>(i)] = std::isfinite(g(i)) && g(i) > 0.0 ? g(i) : 1.0;
  return gains;
}

} // namespace

std::vector<double> OverlapGains(const std::vector<Piece>& pieces, const std::vector<cv::Rect>& rects,
                                 const std::vector<cv::Mat>& images, const std::vector<cv::Mat>& masks,
                                 int num_views) {
  const std::size_t n = static_cast<std::size_t>(num_views);
  std::vector<std::vector<double>> count(n, std::vector<double>(n, 0.0));
  std::vector<std::vector<double>> sum(count);
  for (std::size_t p = 0; p < pieces.size(); ++p) {
    for (std::size_t q = 0; q < pieces.size(); ++q) {
      const int i = pieces[p].view, j = pieces[q].view;
      if (i == j)
        continue;
      const cv::Rect overlap = rects[p] & rects[q];
      if (overlap.empty())
        continue;
      const cv::Rect rp = overlap - rects[p].tl(), rq = overlap - rects[q].tl();
      for (int y = 0; y < overlap.height; ++y) {
        const cv::Vec3b* ip = images[p].ptr<cv::Vec3b>(rp.y + y) + rp.x;
        const std::uint8_t* mp = masks[p].ptr<std::uint8_t>(rp.y + y) + rp.x;
        const std::uint8_t* mq = masks[q].ptr<std::uint8_t>(rq.y + y) + rq.x;
        for (int x = 0; x < overlap.width; ++x) {
          if (mp[x] == 0 || mq[x] == 0)
            continue;
          count[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] += 1.0;
          sum[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] +=
              (ip[x][0] + ip[x][1] + ip[x][2]) / 3.0;
        }
      }
    }
  }
  std::vector<std::vector<double>> mean(count);
  for (std::size_t i = 0; i < count.size(); ++i) {
    for (std::size_t j = 0; j < count.size(); ++j)
      mean[i][j] = count[i][j] > 0.0 ? sum[i][j] / count[i][j] : 0.0;
  }
  return SolveGains(count, mean);
}

} // namespace ptzmr::panorama_detail
