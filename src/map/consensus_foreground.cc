#include "consensus_foreground.h"

#include "channel_difference.h"

#include <algorithm>
#include <cstdlib>
#include <opencv2/imgproc.hpp>
#include <vector>

namespace ptzmr::consensus_internal {
namespace {

int Step(const cv::Vec3b& a, const cv::Vec3b& b) {
  return MaxChannelDifference(a, b);
}

// Flood fill from the points on *stack to the 4-neighbours whose colour step is ≤ step and that
// try_visit accepts (it marks them).
template <typename Visit>
void Flood(std::vector<cv::Point>* stack, const cv::Mat& frame, int step, const Visit& try_visit) {
  while (!stack->empty()) {
    const cv::Point p = stack->back();
    stack->pop_back();
    const cv::Vec3b& here = frame.at<cv::Vec3b>(p);
    const cv::Point neighbours[4] = {{p.x + 1, p.y}, {p.x - 1, p.y}, {p.x, p.y + 1}, {p.x, p.y - 1}};
    for (const cv::Point& q : neighbours) {
      if (q.x < 0 || q.y < 0 || q.x >= frame.cols || q.y >= frame.rows ||
          Step(frame.at<cv::Vec3b>(q), here) > step)
        continue;
      if (try_visit(q))
        stack->push_back(q);
    }
  }
}

// The growth through `grow` from every pixel of *mask.
void GrowThrough(const cv::Mat& grow, const cv::Mat& frame, int step, cv::Mat* mask) {
  std::vector<cv::Point> stack;
  for (int y = 0; y < mask->rows; ++y) {
    const uchar* m = mask->ptr<uchar>(y);
    for (int x = 0; x < mask->cols; ++x)
      if (m[x] != 0)
        stack.push_back({x, y});
  }
  Flood(&stack, frame, step, [&](cv::Point q) {
    uchar& m = mask->at<uchar>(q);
    if (m != 0 || grow.at<uchar>(q) == 0)
      return false;
    m = 255;
    return true;
  });
}

// Joins the parts of `alone` (outside *mask) that come near *mask; false if none does.
bool JoinParts(const cv::Mat& alone, const cv::Mat& frame, const ForegroundGrowth& growth, cv::Mat* mask) {
  const int step = growth.step;
  cv::Mat near;
  cv::dilate(*mask, near, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5)));
  cv::Mat part_of(mask->size(), CV_32S, cv::Scalar(-1));
  std::vector<cv::Point> members;
  bool joined = false;
  for (int y = 0; y < mask->rows; ++y) {
    for (int x = 0; x < mask->cols; ++x) {
      if (alone.at<uchar>(y, x) == 0 || mask->at<uchar>(y, x) != 0 || part_of.at<int>(y, x) >= 0)
        continue;
      members.assign(1, {x, y});
      part_of.at<int>(y, x) = 0;
      bool touches = near.at<uchar>(y, x) != 0;
      // Breadth first, so that the gap (pixels since the last one of `alone`) is about the shortest.
      std::vector<cv::Point> queue(1, {x, y});
      for (std::size_t head = 0; head < queue.size(); ++head) {
        const cv::Point p = queue[head];
        const cv::Vec3b& here = frame.at<cv::Vec3b>(p);
        const int gap = part_of.at<int>(p);
        const cv::Point neighbours[4] = {{p.x + 1, p.y}, {p.x - 1, p.y}, {p.x, p.y + 1}, {p.x, p.y - 1}};
        for (const cv::Point& q : neighbours) {
          if (q.x < 0 || q.y < 0 || q.x >= frame.cols || q.y >= frame.rows || mask->at<uchar>(q) != 0 ||
              part_of.at<int>(q) >= 0 || Step(frame.at<cv::Vec3b>(q), here) > step)
            continue;
          const int q_gap = alone.at<uchar>(q) != 0 ? 0 : gap + 1;
          if (q_gap > growth.gap_px)
            continue;
          part_of.at<int>(q) = q_gap;
          if (q_gap == 0)
            members.push_back(q);
          touches |= near.at<uchar>(q) != 0;
          queue.push_back(q);
        }
      }
      if (!touches || static_cast<int>(members.size()) < growth.min_part_px)
        continue;
      for (const cv::Point& q : members)
        mask->at<uchar>(q) = 255;
      joined = true;
    }
  }
  return joined;
}

} // namespace

cv::Mat GrowForeground(const cv::Mat& seeds, const cv::Mat& grow, const cv::Mat& alone, const cv::Mat& frame,
                       const ForegroundGrowth& growth) {
  cv::Mat mask = seeds.clone();
  GrowThrough(grow, frame, growth.step, &mask);
  for (int round = 0; round < growth.join_rounds; ++round) {
    if (!JoinParts(alone, frame, growth, &mask))
      break;
  }
  cv::Mat wider;
  for (int i = 0; i < growth.reach_px; ++i) {
    cv::dilate(mask, wider, cv::Mat());
    mask |= wider & grow;
  }
  return mask;
}

} // namespace ptzmr::consensus_internal
