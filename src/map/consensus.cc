#include "ptzmr/map/consensus.h"

#include "channel_difference.h"
#include "consensus_foreground.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/util/error.h"
#include "ptzmr/util/progress.h"
#include "seam_labels.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <opencv2/imgproc.hpp>
#include <string>

namespace ptzmr {

void ConsensusOptions::Check() const {
  Require(threshold > 0.0, "consensus background: threshold must be positive");
  Require(min_frames >= 1, "consensus background: min_frames must be at least 1");
  Require(std::isfinite(cache_mb) && cache_mb >= 0.0, "consensus background: cache_mb must be ≥ 0");
  Require(std::isfinite(disagreement_cost) && disagreement_cost >= 0.0,
          "consensus background: disagreement_cost must be ≥ 0");
  Require(std::isfinite(foreground_cost) && foreground_cost >= 0.0,
          "consensus background: foreground_cost must be ≥ 0");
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

using consensus_internal::kUnusableCost;
using Sample = std::array<float, 3>;

float Difference(const Sample& a, const Sample& b) {
  return consensus_internal::MaxChannelDifference(a, b);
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

// count[i]: the samples within `threshold` of sample i (itself included), own_count[i]: of them own frames.
void Agreement(const std::vector<Sample>& samples, std::size_t n, std::size_t n_own, float threshold,
               std::vector<int>* count, std::vector<int>* own_count) {
  for (std::size_t i = 0; i < n; ++i)
    (*count)[i] = (*own_count)[i] = 0;
  for (std::size_t i = 0; i < n; ++i) {
    ++(*count)[i];
    (*own_count)[i] += i < n_own ? 1 : 0;
    for (std::size_t j = i + 1; j < n; ++j) {
      if (Difference(samples[i], samples[j]) > threshold)
        continue;
      ++(*count)[i], ++(*count)[j];
      (*own_count)[i] += j < n_own ? 1 : 0;
      (*own_count)[j] += i < n_own ? 1 : 0;
    }
  }
}

// Whether the mode `best` (≥ 2 agreeing samples) outvotes every sample that disagrees with it: a tie
// between two groups seeds no foreground.
bool StrictMode(const std::vector<Sample>& samples, std::size_t n, std::size_t best, float threshold,
                const std::vector<int>& count) {
  if (n == 0 || count[best] < 2)
    return false;
  for (std::size_t i = 0; i < n; ++i) {
    if (count[i] >= count[best] && Difference(samples[i], samples[best]) > threshold)
      return false;
  }
  return true;
}

} // namespace

cv::Mat ConsensusBackground(const std::vector<cv::Mat>& frames, const std::vector<cv::Mat>& others,
                            const std::vector<cv::Mat>& other_valid, const ConsensusOptions& options,
                            cv::Mat* doubtful) {
  options.Check();
  Require(!frames.empty(), "consensus background: no frames");
  Require(frames.size() < 255, "consensus background: at most 254 frames per view");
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
  const std::size_t neighbours = n_own; // the label of the neighbouring views' consensus
  const float threshold = static_cast<float>(options.threshold);
  const float disagreement = static_cast<float>(options.disagreement_cost);
  const std::size_t max_samples = n_own + others.size();

  // The labelling (see the header): labels 0..n_own−1 are the own frames, label n_own the consensus
  // of the warped samples (the mean of those agreeing with the one most of them agree with).
  consensus_internal::SeamLabelProblem problem;
  problem.images.resize(n_own + 1);
  problem.costs.resize(n_own + 1);
  for (std::size_t k = 0; k < n_own; ++k)
    frames[k].convertTo(problem.images[k], CV_32FC3);
  problem.images[neighbours] = cv::Mat::zeros(size, CV_32FC3);
  for (cv::Mat& c : problem.costs)
    c.create(size, CV_32F);
  cv::Mat region = cv::Mat::zeros(size, CV_8U);
  cv::Mat labels(size, CV_8U);
  cv::Mat out(size, CV_8UC3);
  std::vector<cv::Mat> seeds(n_own), grow(n_own), alone(n_own), supported(n_own);
  for (std::size_t k = 0; k < n_own; ++k) {
    seeds[k] = cv::Mat::zeros(size, CV_8U);
    grow[k] = cv::Mat::zeros(size, CV_8U);
    alone[k] = cv::Mat::zeros(size, CV_8U);
    supported[k] = cv::Mat::zeros(size, CV_8U); // another sample agrees with own frame k
  }

  // Pass 1, per pixel: the data costs, the foreground seeds and growth pixels, and the region to
  // label: pixels whose mode (the sample agreeing with the most others) is not shared by every own
  // frame. Elsewhere the view's pixel is the mean of its own frames.
  cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& rows) {
    std::vector<Sample> samples(max_samples);
    std::vector<int> count(max_samples), own_count(max_samples);
    for (int y = rows.start; y < rows.end; ++y) {
      auto* dst = out.ptr<cv::Vec3b>(y);
      auto* neighbour_image = problem.images[neighbours].ptr<cv::Vec3f>(y);
      uchar* in_region = region.ptr<uchar>(y);
      for (int x = 0; x < size.width; ++x) {
        const std::size_t n = GatherSamples(frames, others, other_valid, y, x, &samples);
        Agreement(samples, n, n_own, threshold, &count, &own_count);
        std::size_t best = 0, best_warped = n_own;
        for (std::size_t i = 1; i < n; ++i) {
          if (count[i] > count[best] || (count[i] == count[best] && own_count[i] > own_count[best]))
            best = i;
          if (i > n_own && count[i] - own_count[i] > count[best_warped] - own_count[best_warped])
            best_warped = i;
        }
        // The neighbours' label: the warped samples agreeing with the one most of them agree with, where
        // at least two do and no other group of warped samples is as large (their frames have occluders
        // too, and no foreground masks here).
        bool neighbours_agree = best_warped < n && count[best_warped] - own_count[best_warped] >= 2;
        for (std::size_t i = n_own; i < n && neighbours_agree; ++i) {
          neighbours_agree = count[i] - own_count[i] < count[best_warped] - own_count[best_warped] ||
                             Difference(samples[i], samples[best_warped]) <= threshold;
        }
        const bool outvoting = StrictMode(samples, n, best, threshold, count);
        for (std::size_t k = 0; k < n_own; ++k) {
          problem.costs[k].ptr<float>(y)[x] =
              disagreement * static_cast<float>(n - static_cast<std::size_t>(count[k]));
          // Outvoted by agreeing samples with an own frame among them (warped ones alone are blurred by
          // the interpolation and do not seed), growing where another own frame disagrees.
          seeds[k].ptr<uchar>(y)[x] =
              outvoting && own_count[best] >= 1 && Difference(samples[k], samples[best]) > threshold ? 255
                                                                                                     : 0;
          grow[k].ptr<uchar>(y)[x] = own_count[k] < static_cast<int>(n_own) ? 255 : 0;
          alone[k].ptr<uchar>(y)[x] = own_count[k] == 1 && n_own > 1 ? 255 : 0;
          supported[k].ptr<uchar>(y)[x] = count[k] >= 2 ? 255 : 0;
        }
        float& neighbour_cost = problem.costs[neighbours].ptr<float>(y)[x];
        neighbour_cost = kUnusableCost;
        Sample value{};
        if (neighbours_agree) {
          MeanAgreeing(samples, n_own, n, samples[best_warped], threshold, &value);
          neighbour_image[x] = {value[0], value[1], value[2]};
          int agreeing = 0;
          for (std::size_t i = 0; i < n; ++i)
            agreeing += Difference(samples[i], value) <= threshold ? 1 : 0;
          neighbour_cost = disagreement * static_cast<float>(n - static_cast<std::size_t>(agreeing));
        }
        in_region[x] = count[best] < 2 || own_count[best] < static_cast<int>(n_own) ? 255 : 0;
        if (in_region[x] == 0) {
          MeanAgreeing(samples, 0, n_own, samples[best], threshold, &value);
          Store(value, &dst[x]);
        }
      }
    }
  });

  // Foreground masks (consensus_foreground.h) in two rounds: a seed where the outvoting own frames
  // are themselves foreground or within reach of it (two occluders agreeing by chance outvote the
  // clean frame) is dropped, the mode being taken again without them, and the masks are grown again
  // from the seeds kept. An own frame costs foreground_cost more where its mask has it.
  consensus_internal::ForegroundGrowth growth;
  // Within one occluder, noise and JPEG; its edge is a larger step. Integer levels (8-bit frames).
  growth.step = static_cast<int>(0.5f * threshold);
  growth.gap_px = 8; // a wheel's edge beyond its middle, which matches a dark shadow
  consensus_internal::ForegroundGrowth first_growth = growth;
  first_growth.reach_px = 16; // about a wheel's radius at the data sets' scale
  std::vector<cv::Mat> foreground(n_own);
  cv::parallel_for_(cv::Range(0, static_cast<int>(n_own)), [&](const cv::Range& r) {
    for (int k = r.start; k < r.end; ++k) {
      const std::size_t i = static_cast<std::size_t>(k);
      foreground[i] =
          consensus_internal::GrowForeground(seeds[i], grow[i], alone[i], frames[i], first_growth);
    }
  });
  cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& rows) {
    std::vector<Sample> samples(max_samples);
    std::vector<int> count(max_samples), own_count(max_samples);
    for (int y = rows.start; y < rows.end; ++y) {
      for (int x = 0; x < size.width; ++x) {
        bool any_seed = false;
        for (std::size_t k = 0; k < n_own; ++k)
          any_seed |= seeds[k].ptr<uchar>(y)[x] != 0;
        if (!any_seed)
          continue;
        const std::size_t n = GatherSamples(frames, others, other_valid, y, x, &samples);
        std::size_t m = 0, m_own = 0;
        for (std::size_t i = 0; i < n; ++i) {
          if (i >= n_own || foreground[i].ptr<uchar>(y)[x] == 0) {
            samples[m++] = samples[i];
            m_own += i < n_own ? 1 : 0;
          }
        }
        Agreement(samples, m, m_own, threshold, &count, &own_count);
        std::size_t best = 0;
        for (std::size_t i = 1; i < m; ++i) {
          if (count[i] > count[best] || (count[i] == count[best] && own_count[i] > own_count[best]))
            best = i;
        }
        for (std::size_t k = 0; k < n_own; ++k) {
          uchar& seed = seeds[k].ptr<uchar>(y)[x];
          const cv::Vec3b& own = frames[k].ptr<cv::Vec3b>(y)[x];
          const Sample v = {static_cast<float>(own[0]), static_cast<float>(own[1]),
                            static_cast<float>(own[2])};
          seed = seed != 0 && m > 0 && StrictMode(samples, m, best, threshold, count) &&
                         own_count[best] >= 1 && Difference(v, samples[best]) > threshold
                     ? 255
                     : 0;
        }
      }
    }
  });
  const float foreground_cost = static_cast<float>(options.foreground_cost);
  cv::parallel_for_(cv::Range(0, static_cast<int>(n_own)), [&](const cv::Range& r) {
    for (int k = r.start; k < r.end; ++k) {
      const std::size_t i = static_cast<std::size_t>(k);
      foreground[i] = consensus_internal::GrowForeground(seeds[i], grow[i], alone[i], frames[i], growth);
      cv::add(problem.costs[i], foreground_cost, problem.costs[i], foreground[i]);
    }
  });
  // The start labelling: the cheapest label (own frames first on ties; the neighbours' consensus only
  // in the region, so that the fixed pixels around it are own frames).
  for (int y = 0; y < size.height; ++y) {
    const uchar* in_region = region.ptr<uchar>(y);
    uchar* label = labels.ptr<uchar>(y);
    for (int x = 0; x < size.width; ++x) {
      const std::size_t candidates = in_region[x] != 0 ? n_own + 1 : n_own;
      float cheapest = kUnusableCost;
      for (std::size_t l = 0; l < candidates; ++l) {
        const float cost = problem.costs[l].ptr<float>(y)[x];
        if (cost < cheapest)
          cheapest = cost, label[x] = static_cast<uchar>(l);
      }
    }
  }

  // Pass 2: the labelling over the region and a pixel around it (so that its seams with the agreed
  // pixels count; seam_labels.h). Where no two samples agree, or occluders agree by chance, the
  // foreground masks keep the occluders' frames out, and among the frames left the seams decide: the
  // clean frame continues the agreed background without one (the region reasoning of deghosting,
  // Uyttendaele, Eden & Szeliski, CVPR 2001, with photomontage's seam cost).
  cv::dilate(region, problem.region, cv::Mat());
  consensus_internal::SolveSeamLabels(problem, &labels);

  // Pass 3, in the region: the view's pixel is the mean of its own frames agreeing with the chosen
  // sample. It is doubtful where no own frame that another sample agrees with does.
  cv::Mat doubt = cv::Mat::zeros(size, CV_8U);
  cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& rows) {
    std::vector<Sample> samples(n_own);
    for (int y = rows.start; y < rows.end; ++y) {
      const uchar* in_region = problem.region.ptr<uchar>(y);
      const uchar* label = labels.ptr<uchar>(y);
      auto* dst = out.ptr<cv::Vec3b>(y);
      uchar* is_doubtful = doubt.ptr<uchar>(y);
      for (int x = 0; x < size.width; ++x) {
        if (in_region[x] == 0)
          continue;
        GatherSamples(frames, {}, {}, y, x, &samples);
        const cv::Vec3f& chosen = problem.images[label[x]].ptr<cv::Vec3f>(y)[x];
        const Sample centre = {chosen[0], chosen[1], chosen[2]};
        bool confident = false;
        for (std::size_t k = 0; k < n_own; ++k)
          confident |= supported[k].ptr<uchar>(y)[x] != 0 && Difference(samples[k], centre) <= threshold;
        is_doubtful[x] = confident ? 0 : 255;
        Sample value = centre;
        MeanAgreeing(samples, 0, n_own, centre, threshold, &value);
        Store(value, &dst[x]);
      }
    }
  });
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
