#include "seam_labels.h"

#include "channel_difference.h"
#include "ptzmr/util/error.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/imgproc/detail/gcgraph.hpp>

namespace ptzmr::consensus_internal {
namespace {

float ColourDistance(const cv::Vec3f& a, const cv::Vec3f& b) {
  return MaxChannelDifference(a, b);
}

class Seams {
public:
  explicit Seams(const std::vector<cv::Mat>& images) : images_(images) {}
  // The cost of labels a at p and b at q side by side.
  double Cost(cv::Point p, cv::Point q, int a, int b) const {
    if (a == b)
      return 0.0;
    const cv::Mat& ia = images_[static_cast<std::size_t>(a)];
    const cv::Mat& ib = images_[static_cast<std::size_t>(b)];
    return static_cast<double>(ColourDistance(ia.at<cv::Vec3f>(p), ib.at<cv::Vec3f>(p))) +
           static_cast<double>(ColourDistance(ia.at<cv::Vec3f>(q), ib.at<cv::Vec3f>(q)));
  }

private:
  const std::vector<cv::Mat>& images_;
};

// One α-expansion move over the pixels of one connected part; x_p = 1 (sink side) takes α.
// Pairwise E(x_p, x_q) = A + (C − A) x_p + (D − C) x_q + (B + C − A − D)(1 − x_p) x_q (Kolmogorov &
// Zabih, PAMI 2004), with B + C − A − D ≥ 0 for a metric. Returns true if a label changed.
bool ExpandOnce(const SeamLabelProblem& problem, const Seams& seams, const std::vector<cv::Point>& pixels,
                const cv::Mat& index, int alpha, cv::Mat* labels) {
  const int n = static_cast<int>(pixels.size());
  const cv::Mat& cost_alpha = problem.costs[static_cast<std::size_t>(alpha)];
  // A move is worth a graph only if α is available somewhere in the part where it is not the label.
  bool any_usable = false;
  for (const cv::Point& p : pixels)
    any_usable |= labels->at<uchar>(p) != alpha && cost_alpha.at<float>(p) < kUnusableCost;
  if (!any_usable)
    return false;
  std::vector<double> cost0(pixels.size()), cost1(pixels.size());
  cv::detail::GCGraph<double> graph(static_cast<unsigned>(n), static_cast<unsigned>(4 * n));
  for (int i = 0; i < n; ++i)
    graph.addVtx();
  const cv::Size size = labels->size();
  bool any_edge = false;
  for (int i = 0; i < n; ++i) {
    const cv::Point p = pixels[static_cast<std::size_t>(i)];
    const int f = labels->at<uchar>(p);
    const double own = problem.costs[static_cast<std::size_t>(f)].at<float>(p);
    const float a = cost_alpha.at<float>(p);
    const bool usable = f != alpha && a < kUnusableCost;
    cost0[static_cast<std::size_t>(i)] += own;
    cost1[static_cast<std::size_t>(i)] += usable ? static_cast<double>(a) : (f == alpha ? own : 1e12);
    const cv::Point neighbours[4] = {{p.x + 1, p.y}, {p.x, p.y + 1}, {p.x - 1, p.y}, {p.x, p.y - 1}};
    for (int k = 0; k < 4; ++k) {
      const cv::Point q = neighbours[k];
      if (q.x < 0 || q.y < 0 || q.x >= size.width || q.y >= size.height)
        continue;
      const int g = labels->at<uchar>(q);
      const int j = index.at<int>(q);
      if (problem.region.at<uchar>(q) == 0) { // a fixed neighbour: unary terms
        cost0[static_cast<std::size_t>(i)] += seams.Cost(p, q, f, g);
        cost1[static_cast<std::size_t>(i)] += seams.Cost(p, q, alpha, g);
        continue;
      }
      if (k >= 2)
        continue; // each pair of region pixels once (right and down)
      const double a_cost = seams.Cost(p, q, f, g), b_cost = seams.Cost(p, q, f, alpha),
                   c_cost = seams.Cost(p, q, alpha, g);
      const double linear_p = c_cost - a_cost, linear_q = -c_cost;
      (linear_p > 0.0 ? cost1[static_cast<std::size_t>(i)] : cost0[static_cast<std::size_t>(i)]) +=
          std::abs(linear_p);
      (linear_q > 0.0 ? cost1[static_cast<std::size_t>(j)] : cost0[static_cast<std::size_t>(j)]) +=
          std::abs(linear_q);
      const double w = std::max(0.0, b_cost + c_cost - a_cost);
      if (w > 0.0)
        graph.addEdges(i, j, w, 0.0), any_edge = true;
    }
  }
  for (int i = 0; i < n; ++i) {
    const double c0 = cost0[static_cast<std::size_t>(i)], c1 = cost1[static_cast<std::size_t>(i)];
    const double base = std::min(c0, c1);
    graph.addTermWeights(i, c1 - base, c0 - base); // source→i is cut when i takes α (sink side)
  }
  if (any_edge)
    graph.maxFlow(); // (it refuses a graph without edges; then each pixel decides alone)
  bool changed = false;
  for (int i = 0; i < n; ++i) {
    const bool keep = any_edge ? graph.inSourceSegment(i)
                               : cost1[static_cast<std::size_t>(i)] >= cost0[static_cast<std::size_t>(i)];
    if (keep)
      continue;
    uchar& label = labels->at<uchar>(pixels[static_cast<std::size_t>(i)]);
    changed |= label != alpha;
    label = static_cast<uchar>(alpha);
  }
  return changed;
}

} // namespace

void SolveSeamLabels(const SeamLabelProblem& problem, cv::Mat* labels) {
  const std::size_t num_labels = problem.images.size();
  Require(num_labels >= 1 && num_labels <= 255 && problem.costs.size() == num_labels,
          "seam labels: one cost per label image, 1 to 255 labels");
  Require(labels->type() == CV_8U && problem.region.type() == CV_8U &&
              labels->size() == problem.region.size(),
          "seam labels: 8-bit labels and region of one size");
  if (cv::countNonZero(problem.region) == 0)
    return;
  cv::Mat parts;
  const int num_parts = cv::connectedComponents(problem.region, parts, 4, CV_32S);
  std::vector<std::vector<cv::Point>> pixels(static_cast<std::size_t>(num_parts));
  cv::Mat index(problem.region.size(), CV_32S, cv::Scalar(-1));
  for (int y = 0; y < parts.rows; ++y) {
    const int* part = parts.ptr<int>(y);
    int* idx = index.ptr<int>(y);
    for (int x = 0; x < parts.cols; ++x) {
      if (part[x] == 0)
        continue;
      auto& list = pixels[static_cast<std::size_t>(part[x])];
      idx[x] = static_cast<int>(list.size());
      list.push_back({x, y});
    }
  }
  // Largest parts first, so that the parallel loop ends evenly.
  std::vector<int> order;
  for (int c = 1; c < num_parts; ++c)
    order.push_back(c);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return pixels[static_cast<std::size_t>(a)].size() > pixels[static_cast<std::size_t>(b)].size();
  });
  const Seams seams(problem.images);
  cv::parallel_for_(cv::Range(0, static_cast<int>(order.size())), [&](const cv::Range& range) {
    for (int r = range.start; r < range.end; ++r) {
      const std::vector<cv::Point>& part =
          pixels[static_cast<std::size_t>(order[static_cast<std::size_t>(r)])];
      for (int cycle = 0; cycle < problem.max_cycles; ++cycle) {
        bool changed = false;
        for (std::size_t alpha = 0; alpha < num_labels; ++alpha)
          changed |= ExpandOnce(problem, seams, part, index, static_cast<int>(alpha), labels);
        if (!changed)
          break;
      }
    }
  });
}

} // namespace ptzmr::consensus_internal
