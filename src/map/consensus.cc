#include "ptzmr/map/consensus.h"

#include "ptzmr/geometry/rotation.h"
#include "ptzmr/util/error.h"
#include "ptzmr/util/progress.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <opencv2/imgproc.hpp>
#include <string>

namespace ptzmr {

void ConsensusOptions::Check() const {
  Require(threshold > 0.0, "consensus background: threshold must be positive");
  Require(min_frames >= 1, "consensus background: min_frames must be at least 1");
  Require(std::isfinite(cache_mb) && cache_mb >= 0.0, "consensus background: cache_mb must be ≥ 0");
}

void WarpBetweenViews(const cv::Mat& image, const PtzPose& from, const PtzPose& to,
                      const CameraIntrinsics& intrinsics, cv::Mat* warped, cv::Mat* valid) {
  Require(image.type() == CV_8UC3, "consensus background: images must be 8-bit BGR");
  if (intrinsics.distortion.IsZero()) {
    // A rotating camera without distortion: x_from ∝ K_from R_fromᵀ R_to K_to⁻¹ x_to.
    const auto k = [&](double f) {
      Eigen::Matrix3d m;
      m << f, 0.0, intrinsics.cx, 0.0, f, intrinsics.cy, 0.0, 0.0, 1.0;
      return m;
    };
    const Eigen::Matrix3d h = k(from.focal_px) * MountFromCam(from.pan_rad, from.tilt_rad).transpose() *
                              MountFromCam(to.pan_rad, to.tilt_rad) * k(to.focal_px).inverse();
    cv::Mat hm(3, 3, CV_64F);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c)
        hm.at<double>(r, c) = h(r, c);
    // Only rays in front of `from`: the warp of a point behind it would wrap around.
    const Eigen::Vector3d axis_to = MountFromCam(to.pan_rad, to.tilt_rad).col(2);
    const Eigen::Vector3d axis_from = MountFromCam(from.pan_rad, from.tilt_rad).col(2);
    if (axis_to.dot(axis_from) > 0.0) {
      cv::warpPerspective(image, *warped, hm, cv::Size(intrinsics.width, intrinsics.height),
                          cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT);
      cv::Mat ones(image.size(), CV_8U, cv::Scalar(255));
      cv::warpPerspective(ones, *valid, hm, cv::Size(intrinsics.width, intrinsics.height),
                          cv::INTER_NEAREST | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT);
      cv::erode(*valid, *valid, cv::Mat()); // bilinear samples at the border mix in the black outside
      return;
    }
  }
  cv::Mat map_x(intrinsics.height, intrinsics.width, CV_32F),
      map_y(intrinsics.height, intrinsics.width, CV_32F);
  cv::parallel_for_(cv::Range(0, intrinsics.height), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      auto* mx = map_x.ptr<float>(y);
      auto* my = map_y.ptr<float>(y);
      for (int x = 0; x < intrinsics.width; ++x) {
        const Projection p = ProjectRayInMount(PixelToRayInMount({x, y}, to, intrinsics), from, intrinsics);
        const bool inside = p.in_front && p.pixel.allFinite() && p.pixel.x() >= 0.0 && p.pixel.y() >= 0.0 &&
                            p.pixel.x() <= image.cols - 1.0 && p.pixel.y() <= image.rows - 1.0;
        mx[x] = inside ? static_cast<float>(p.pixel.x()) : -1e6f;
        my[x] = inside ? static_cast<float>(p.pixel.y()) : -1e6f;
      }
    }
  });
  cv::remap(image, *warped, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  *valid = map_x > -1e5f;
}

namespace {

using Sample = std::array<float, 3>;

float Difference(const Sample& a, const Sample& b) {
  return std::max({std::abs(a[0] - b[0]), std::abs(a[1] - b[1]), std::abs(a[2] - b[2])});
}

// The samples of one pixel: own frames first (n_own of them), then the valid warped ones.
std::size_t GatherSamples(const std::vector<cv::Mat>& frames, const std::vector<cv::Mat>& others,
                          const std::vector<cv::Mat>& other_valid, int y, int x,
                          std::vector<Sample>* samples) {
  std::size_t n = 0;
  const auto put = [&](const cv::Vec3b& v) {
    (*samples)[n++] = {static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2])};
  };
  for (const cv::Mat& f : frames)
    put(f.ptr<cv::Vec3b>(y)[x]);
  for (std::size_t i = 0; i < others.size(); ++i) {
    if (other_valid[i].ptr<uchar>(y)[x] != 0)
      put(others[i].ptr<cv::Vec3b>(y)[x]);
  }
  return n;
}

Sample ChannelMedian(std::vector<Sample>& samples, std::size_t n, std::vector<float>* scratch) {
  Sample median{};
  for (std::size_t c = 0; c < 3; ++c) {
    for (std::size_t i = 0; i < n; ++i)
      (*scratch)[i] = samples[i][c];
    const auto mid = scratch->begin() + static_cast<std::ptrdiff_t>(n / 2);
    std::nth_element(scratch->begin(), mid, scratch->begin() + static_cast<std::ptrdiff_t>(n));
    median[c] = *mid;
  }
  return median;
}

void Store(const Sample& value, cv::Vec3b* dst) {
  for (int c = 0; c < 3; ++c)
    (*dst)[c] = cv::saturate_cast<uchar>(value[static_cast<std::size_t>(c)]);
}

// The mean of the samples [begin, end) within `threshold` of `centre`; false if there are none.
bool MeanAgreeing(const std::vector<Sample>& samples, std::size_t begin, std::size_t end,
                  const Sample& centre, float threshold, Sample* mean) {
  Sample sum{};
  int count = 0;
  for (std::size_t i = begin; i < end; ++i) {
    if (Difference(samples[i], centre) > threshold)
      continue;
    ++count;
    for (std::size_t c = 0; c < 3; ++c)
      sum[c] += samples[i][c];
  }
  if (count == 0)
    return false;
  for (std::size_t c = 0; c < 3; ++c)
    (*mean)[c] = sum[c] / static_cast<float>(count);
  return true;
}

} // namespace

cv::Mat ConsensusBackground(const std::vector<cv::Mat>& frames, const std::vector<cv::Mat>& others,
                            const std::vector<cv::Mat>& other_valid, const ConsensusOptions& options,
                            cv::Mat* doubtful) {
  options.Check();
  Require(!frames.empty(), "consensus background: no frames");
  Require(others.size() == other_valid.size(), "consensus background: one valid mask per other view");
  const cv::Size size = frames.front().size();
  for (const cv::Mat& f : frames)
    Require(f.type() == CV_8UC3 && f.size() == size,
            "consensus background: frames must be 8-bit BGR of one size");
  for (std::size_t i = 0; i < others.size(); ++i) {
    Require(others[i].type() == CV_8UC3 && others[i].size() == size && other_valid[i].type() == CV_8U &&
                other_valid[i].size() == size,
            "consensus background: warped views must match the frames");
  }
  const std::size_t n_own = frames.size();
  const float threshold = static_cast<float>(options.threshold);
  cv::Mat out(size, CV_8UC3);
  cv::Mat doubt = cv::Mat::zeros(size, CV_8U);
  cv::Mat ambiguous = cv::Mat::zeros(size, CV_8U);
  // outliers[k]: frame k disagrees with a consensus of at least two samples (it has an object there).
  std::vector<cv::Mat> outliers(n_own);
  for (cv::Mat& m : outliers)
    m = cv::Mat::zeros(size, CV_8U);
  const std::size_t max_samples = n_own + others.size();

  // Pass 1, per pixel: the weighted mode of the samples. weights[k] (CV_32F, or none: all 1) is the
  // trust in own frame k at each pixel; warped samples weigh 1. Only pixels where `where` is non-zero
  // (or all) are decided.
  const auto mode_pass = [&](const std::vector<cv::Mat>* weights, const cv::Mat* where) {
    cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& rows) {
      std::vector<Sample> samples(max_samples);
      std::vector<float> scratch(max_samples), weight(max_samples), support(max_samples),
          own_support(max_samples);
      std::vector<int> count(max_samples);
      for (int y = rows.start; y < rows.end; ++y) {
        auto* dst = out.ptr<cv::Vec3b>(y);
        for (int x = 0; x < size.width; ++x) {
          if (where != nullptr && where->ptr<uchar>(y)[x] == 0)
            continue;
          const std::size_t n = GatherSamples(frames, others, other_valid, y, x, &samples);
          for (std::size_t i = 0; i < n; ++i)
            weight[i] = weights != nullptr && i < n_own ? (*weights)[i].ptr<float>(y)[x] : 1.0f;
          for (std::size_t i = 0; i < n; ++i) {
            support[i] = own_support[i] = 0.0f;
            count[i] = 0;
            for (std::size_t j = 0; j < n; ++j) {
              if (Difference(samples[i], samples[j]) > threshold)
                continue;
              ++count[i];
              support[i] += weight[j];
              own_support[i] += j < n_own ? weight[j] : 0.0f;
            }
          }
          // The mode: the sample agreeing with the most (trusted) samples; on ties the one agreeing
          // with more own frames (sharper than interpolated neighbours), then own frames first.
          std::size_t best = 0;
          for (std::size_t i = 1; i < n; ++i) {
            if (support[i] > support[best] ||
                (support[i] == support[best] && own_support[i] > own_support[best]))
              best = i;
          }
          uchar& is_ambiguous = ambiguous.ptr<uchar>(y)[x];
          uchar& is_doubtful = doubt.ptr<uchar>(y)[x];
          // A lone winner (the trusted sample against distrusted agreeing ones) is left to pass 2.
          is_ambiguous = count[best] < 2 ? 255 : 0;
          is_doubtful = is_ambiguous;
          if (is_ambiguous != 0) {
            Store(ChannelMedian(samples, n, &scratch), &dst[x]); // until pass 2 decides
            continue;
          }
          for (std::size_t k = 0; k < n_own; ++k)
            outliers[k].ptr<uchar>(y)[x] = Difference(samples[k], samples[best]) > threshold ? 255 : 0;
          Sample value{};
          if (!MeanAgreeing(samples, 0, n_own, samples[best], threshold, &value)) {
            MeanAgreeing(samples, n_own, n, samples[best], threshold, &value);
            is_doubtful = 255; // from interpolated neighbours only
          }
          Store(value, &dst[x]);
        }
      }
    });
  };
  mode_pass(nullptr, nullptr);
  // Pass 1b, reweighted: samples can agree by chance (the black wheels of two cars), so an own frame
  // is trusted less where its own outliers (its objects) are dense around the pixel:
  // w = max(0.05, 1 − 2 · outlier fraction within kTrustRadius), and the mode is taken again there.
  constexpr int kTrustRadius = 10;
  std::vector<cv::Mat> weights(n_own);
  cv::Mat reweigh = cv::Mat::zeros(size, CV_8U);
  for (std::size_t k = 0; k < n_own; ++k) {
    cv::Mat fraction;
    cv::boxFilter(outliers[k], fraction, CV_32F, cv::Size(2 * kTrustRadius + 1, 2 * kTrustRadius + 1),
                  cv::Point(-1, -1), true, cv::BORDER_REPLICATE);
    fraction *= 1.0 / 255.0;
    reweigh |= fraction > 0.0f;
    cv::Mat w = 1.0 - 2.0 * fraction;
    weights[k] = cv::max(w, 0.05);
  }
  mode_pass(&weights, &reweigh);

  // Pass 2: where no two samples agree, the scene is what continues the agreed background around the
  // pixel: the sample whose colour is the most frequent among the agreed pixels nearby (an
  // occluder's colour is rare in the background beside it; the closest one decides where none
  // occurs). The window grows until it holds agreed pixels; resolved pixels are not used (an error
  // would spread). This decides per region rather than per pixel, as the deghosting of Uyttendaele
  // et al. 2001 does with its regions of difference.
  if (cv::countNonZero(ambiguous) > 0) {
    // An occluder agreeing by chance with a dark or bright grain of textured ground leaves specks of
    // agreement inside an ambiguous region: the region is closed over them, and only agreed pixels
    // a few pixels away from any ambiguous one are references.
    constexpr int kRegionRadius = 7;
    const cv::Mat box = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(5, 5));
    cv::morphologyEx(ambiguous, ambiguous, cv::MORPH_CLOSE, box);
    cv::Mat reference;
    cv::erode(ambiguous == 0, reference, box);
    doubt |= ambiguous;
    const cv::Mat decided = out.clone();
    // Per source (own frame k, or warped image j at n_own + j): the share of the agreed pixels near
    // an ambiguous pixel that its sample matches.
    const std::size_t sources = n_own + others.size();
    std::vector<cv::Mat> score(sources);
    for (cv::Mat& m : score)
      m = cv::Mat::zeros(size, CV_32F);
    cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& rows) {
      std::vector<Sample> samples(max_samples);
      std::vector<float> closest(max_samples);
      std::vector<int> frequency(max_samples);
      std::vector<std::size_t> source(max_samples);
      for (int y = rows.start; y < rows.end; ++y) {
        const uchar* a = ambiguous.ptr<uchar>(y);
        for (int x = 0; x < size.width; ++x) {
          if (a[x] == 0)
            continue;
          const std::size_t n = GatherSamples(frames, others, other_valid, y, x, &samples);
          for (std::size_t i = 0, j = 0; i < n; ++i) {
            if (i < n_own) {
              source[i] = i;
              continue;
            }
            while (other_valid[j].ptr<uchar>(y)[x] == 0)
              ++j;
            source[i] = n_own + j++;
          }
          int agreed = 0;
          for (int radius = 4; radius <= 32 && agreed == 0; radius *= 2) {
            std::fill(closest.begin(), closest.end(), std::numeric_limits<float>::infinity());
            std::fill(frequency.begin(), frequency.end(), 0);
            for (int v = std::max(0, y - radius); v <= std::min(size.height - 1, y + radius); ++v) {
              const uchar* rv = reference.ptr<uchar>(v);
              const cv::Vec3b* dv = decided.ptr<cv::Vec3b>(v);
              for (int u = std::max(0, x - radius); u <= std::min(size.width - 1, x + radius); ++u) {
                if (rv[u] == 0)
                  continue;
                ++agreed;
                const Sample b = {static_cast<float>(dv[u][0]), static_cast<float>(dv[u][1]),
                                  static_cast<float>(dv[u][2])};
                for (std::size_t i = 0; i < n; ++i) {
                  const float d = Difference(samples[i], b);
                  closest[i] = std::min(closest[i], d);
                  frequency[i] += d <= threshold ? 1 : 0;
                }
              }
            }
          }
          for (std::size_t i = 0; i < n && agreed > 0; ++i) {
            // Closeness only breaks ties (it is below one agreed pixel's share).
            score[source[i]].ptr<float>(y)[x] =
                (static_cast<float>(frequency[i]) - closest[i] / 1024.0f) / static_cast<float>(agreed);
          }
        }
      }
    });
    // The scores summed over a window of the region, so one source wins over whole parts of it
    // rather than pixel by pixel (an occluder matches a dark grain here and there, the scene all
    // along).
    for (cv::Mat& m : score)
      cv::boxFilter(m, m, CV_32F, cv::Size(2 * kRegionRadius + 1, 2 * kRegionRadius + 1), cv::Point(-1, -1),
                    false);
    cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& rows) {
      for (int y = rows.start; y < rows.end; ++y) {
        const uchar* a = ambiguous.ptr<uchar>(y);
        auto* dst = out.ptr<cv::Vec3b>(y);
        for (int x = 0; x < size.width; ++x) {
          if (a[x] == 0)
            continue;
          std::size_t best = 0;
          float best_score = -std::numeric_limits<float>::infinity();
          for (std::size_t src = 0; src < sources; ++src) {
            if (src >= n_own && other_valid[src - n_own].ptr<uchar>(y)[x] == 0)
              continue;
            const float value = score[src].ptr<float>(y)[x];
            if (value > best_score) {
              best_score = value;
              best = src;
            }
          }
          if (best_score == 0.0f)
            continue; // nothing agreed near: the median stays
          dst[x] =
              best < n_own ? frames[best].ptr<cv::Vec3b>(y)[x] : others[best - n_own].ptr<cv::Vec3b>(y)[x];
        }
      }
    });
  }
  if (doubtful != nullptr)
    *doubtful = doubt;
  return out;
}

namespace {

// Frames of the views, read when first needed and kept while they fit in the cache.
class FrameCache {
public:
  FrameCache(const std::function<std::vector<cv::Mat>(std::size_t)>& frames_of, double budget_bytes)
      : frames_of_(frames_of), budget_(budget_bytes) {}
  const std::vector<cv::Mat>& Get(std::size_t v) {
    auto it = cache_.find(v);
    if (it != cache_.end())
      return it->second;
    std::vector<cv::Mat> frames = frames_of_(v);
    for (const cv::Mat& f : frames) {
      Require(f.type() == CV_8UC3, "consensus background: frames must be 8-bit BGR");
      bytes_ += static_cast<double>(f.total() * f.elemSize());
    }
    return cache_.emplace(v, std::move(frames)).first->second;
  }
  // Drops views not in `keep` while over the budget.
  void Trim(const std::vector<std::size_t>& keep) {
    for (auto it = cache_.begin(); it != cache_.end() && bytes_ > budget_;) {
      if (std::find(keep.begin(), keep.end(), it->first) != keep.end()) {
        ++it;
        continue;
      }
      for (const cv::Mat& f : it->second)
        bytes_ -= static_cast<double>(f.total() * f.elemSize());
      it = cache_.erase(it);
    }
  }

private:
  const std::function<std::vector<cv::Mat>(std::size_t)>& frames_of_;
  double budget_;
  double bytes_ = 0.0;
  std::map<std::size_t, std::vector<cv::Mat>> cache_;
};

} // namespace

void ConsensusBackgrounds(const std::function<std::vector<cv::Mat>(std::size_t)>& frames_of,
                          const std::vector<PtzPose>& poses, const std::vector<bool>& use,
                          const std::vector<int>& num_frames, const CameraIntrinsics& camera,
                          const ConsensusOptions& options, bool quiet, std::vector<cv::Mat>* backgrounds,
                          std::vector<cv::Mat>* doubtful) {
  options.Check();
  Require(use.size() == poses.size() && num_frames.size() == poses.size(),
          "consensus background: one use flag and frame count per view");
  backgrounds->assign(poses.size(), cv::Mat());
  doubtful->assign(poses.size(), cv::Mat());
  const double half_diagonal = 0.5 * std::hypot(camera.width, camera.height);
  FrameCache cache(frames_of, options.cache_mb * 1024.0 * 1024.0);
  Progress progress("consensus backgrounds", poses.size(), quiet);
  for (std::size_t v = 0; v < poses.size(); ++v) {
    progress.Advance();
    if (!use[v] || num_frames[v] < options.min_frames)
      continue;
    // The views whose field of view can overlap this one's (axes closer than the two half-diagonals).
    std::vector<std::size_t> needed = {v};
    const Eigen::Vector3d axis = PixelToRayInMount({camera.cx, camera.cy}, poses[v], camera);
    for (std::size_t w = 0; w < poses.size(); ++w) {
      if (w == v || !use[w])
        continue;
      const Eigen::Vector3d other = PixelToRayInMount({camera.cx, camera.cy}, poses[w], camera);
      const double limit =
          std::atan(half_diagonal / poses[v].focal_px) + std::atan(half_diagonal / poses[w].focal_px);
      if (std::acos(std::clamp(axis.dot(other), -1.0, 1.0)) < limit)
        needed.push_back(w);
    }
    std::vector<cv::Mat> others, valid;
    for (std::size_t i = 1; i < needed.size(); ++i) {
      for (const cv::Mat& frame : cache.Get(needed[i])) {
        cv::Mat warped, mask;
        WarpBetweenViews(frame, poses[needed[i]], poses[v], camera, &warped, &mask);
        if (cv::countNonZero(mask) == 0)
          continue;
        others.push_back(std::move(warped));
        valid.push_back(std::move(mask));
      }
    }
    (*backgrounds)[v] = ConsensusBackground(cache.Get(v), others, valid, options, &(*doubtful)[v]);
    cache.Trim(needed);
  }
}

} // namespace ptzmr
