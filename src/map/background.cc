#include "ptzmr/map/background.h"

#include "ptzmr/util/error.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <type_traits>

namespace ptzmr {
namespace {

template <typename T> T FromFloat(float v) {
  if constexpr (std::is_same_v<T, float>) {
    return v;
  } else {
    return cv::saturate_cast<T>(v);
  }
}

// Median over the frames of every pixel and channel, as float (the mean of the two middle values for
// an even number of frames).
template <typename T> cv::Mat MedianImage(const std::vector<cv::Mat>& frames) {
  const int rows = frames[0].rows;
  const int cols = frames[0].cols;
  const int channels = frames[0].channels();
  const std::size_t n = frames.size();
  cv::Mat median(rows, cols, CV_32FC(channels));
  cv::parallel_for_(cv::Range(0, rows), [&](const cv::Range& range) {
    std::vector<float> values(n);
    std::vector<const T*> src(n);
    for (int r = range.start; r < range.end; ++r) {
      for (std::size_t k = 0; k < n; ++k)
        src[k] = frames[k].ptr<T>(r);
      float* out = median.ptr<float>(r);
      for (int i = 0; i < cols * channels; ++i) {
        for (std::size_t k = 0; k < n; ++k)
          values[k] = static_cast<float>(src[k][i]);
        std::sort(values.begin(), values.end());
        out[i] = (n % 2 == 1) ? values[n / 2] : 0.5f * (values[n / 2 - 1] + values[n / 2]);
      }
    }
  });
  return median;
}

// Robust noise σ of the frames: 1.4826 · median of |frame − median| over a regular subsample of
// pixels, frames and channels (about 200 000 residuals: plenty for a median, fast on big frames).
template <typename T> double NoiseSigma(const std::vector<cv::Mat>& frames, const cv::Mat& median) {
  const std::size_t total = median.total() * static_cast<std::size_t>(median.channels()) * frames.size();
  const std::size_t stride = std::max<std::size_t>(1, total / 200000);
  const int width = median.cols * median.channels();
  std::vector<float> residuals;
  residuals.reserve(total / stride + 1);
  std::size_t counter = 0;
  for (int r = 0; r < median.rows; ++r) {
    const float* m = median.ptr<float>(r);
    for (const cv::Mat& frame : frames) {
      const T* f = frame.ptr<T>(r);
      for (int i = 0; i < width; ++i, ++counter) {
        if (counter % stride == 0)
          residuals.push_back(std::abs(static_cast<float>(f[i]) - m[i]));
      }
    }
  }
  if (residuals.empty())
    return 0.0;
  auto mid = residuals.begin() + static_cast<std::ptrdiff_t>(residuals.size() / 2);
  std::nth_element(residuals.begin(), mid, residuals.end());
  return 1.4826 * static_cast<double>(*mid);
}

template <typename T>
cv::Mat Background(const std::vector<cv::Mat>& frames, const MedianBackgroundOptions& options,
                   cv::Mat* moving) {
  const cv::Mat median = MedianImage<T>(frames);
  const int rows = median.rows;
  const int cols = median.cols;
  const int channels = median.channels();
  cv::Mat result(rows, cols, frames[0].type());
  cv::Mat mask = cv::Mat::zeros(rows, cols, CV_8U);
  // Two frames: the median is their mean; nothing can be told apart from noise.
  const bool reject = frames.size() >= 3;
  const double depth_scale = std::is_same_v<T, float>           ? 1.0 / 255.0
                             : std::is_same_v<T, std::uint16_t> ? 257.0
                                                                : 1.0;
  const float threshold = static_cast<float>(std::max(options.inlier_threshold * depth_scale,
                                                      options.inlier_sigmas * NoiseSigma<T>(frames, median)));
  const std::size_t n = frames.size();
  cv::parallel_for_(cv::Range(0, rows), [&](const cv::Range& range) {
    std::vector<const T*> src(n);
    std::vector<float> sum(static_cast<std::size_t>(channels));
    for (int r = range.start; r < range.end; ++r) {
      for (std::size_t k = 0; k < n; ++k)
        src[k] = frames[k].ptr<T>(r);
      const float* m = median.ptr<float>(r);
      T* out = result.ptr<T>(r);
      std::uint8_t* mask_row = mask.ptr<std::uint8_t>(r);
      for (int x = 0; x < cols; ++x) {
        const int base = x * channels;
        if (!options.average_inliers) {
          for (int c = 0; c < channels; ++c)
            out[base + c] = FromFloat<T>(m[base + c]);
          continue;
        }
        std::fill(sum.begin(), sum.end(), 0.0f);
        int inliers = 0;
        for (std::size_t k = 0; k < n; ++k) {
          float worst = 0.0f;
          for (int c = 0; c < channels; ++c) {
            worst = std::max(worst, std::abs(static_cast<float>(src[k][base + c]) - m[base + c]));
          }
          if (reject && worst > threshold)
            continue;
          ++inliers;
          for (int c = 0; c < channels; ++c)
            sum[static_cast<std::size_t>(c)] += static_cast<float>(src[k][base + c]);
        }
        if (inliers < static_cast<int>(n))
          mask_row[x] = 255;
        for (int c = 0; c < channels; ++c) {
          // At least the frames equal to the median are inliers for odd n; for even n all can be
          // rejected (two clusters): the median is then the answer.
          out[base + c] = FromFloat<T>(
              inliers > 0 ? sum[static_cast<std::size_t>(c)] / static_cast<float>(inliers) : m[base + c]);
        }
      }
    }
  });
  if (moving != nullptr)
    *moving = mask;
  return result;
}

} // namespace

void MedianBackgroundOptions::Check() const {
  Require(std::isfinite(inlier_threshold) && inlier_threshold >= 0.0,
          "background: inlier_threshold must be ≥ 0");
  Require(std::isfinite(inlier_sigmas) && inlier_sigmas >= 0.0, "background: inlier_sigmas must be ≥ 0");
}

cv::Mat MedianBackground(const std::vector<cv::Mat>& frames, const MedianBackgroundOptions& options,
                         cv::Mat* moving_mask) {
  options.Check();
  Require(!frames.empty(), "background: no frames");
  const cv::Mat& first = frames[0];
  Require(!first.empty() && first.dims == 2, "background: empty frame");
  const int depth = first.depth();
  Require(depth == CV_8U || depth == CV_16U || depth == CV_32F,
          "background: frames must be 8-bit, 16-bit or float images");
  Require(first.channels() >= 1 && first.channels() <= 4, "background: frames must have 1 to 4 channels");
  for (std::size_t k = 1; k < frames.size(); ++k) {
    Require(frames[k].size() == first.size() && frames[k].type() == first.type(),
            "background: frame " + std::to_string(k) + " differs in size or type from frame 0 (" +
                std::to_string(frames[k].cols) + "x" + std::to_string(frames[k].rows) + " vs " +
                std::to_string(first.cols) + "x" + std::to_string(first.rows) + ")");
  }
  if (frames.size() == 1) {
    if (moving_mask != nullptr)
      *moving_mask = cv::Mat::zeros(first.size(), CV_8U);
    return first.clone();
  }
  switch (depth) {
  case CV_8U:
    return Background<std::uint8_t>(frames, options, moving_mask);
  case CV_16U:
    return Background<std::uint16_t>(frames, options, moving_mask);
  default:
    return Background<float>(frames, options, moving_mask);
  }
}

} // namespace ptzmr
