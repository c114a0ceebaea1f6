#include "tracker_bench_report.h"

#include "ptzmr/geometry/angles.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

namespace ptzmr::tracker_bench {
namespace {

// Aligned errors (CONVENTIONS §6): one pan offset per method over all its tracked frames of all seeds.
struct Accuracy {
  double pan_offset_deg = 0, pan_med = 0, pan_p95 = 0, tilt_med = 0, tilt_p95 = 0, focal_med_pct = 0;
  double pan_p95_moving = 0, tilt_p95_moving = 0;
  int frames = 0, tracked = 0, moving = 0;
};

double PanOffsetDeg(const Row& r, const PooledTruth& truth) {
  std::vector<double> dpan;
  for (std::size_t i = 0; i < r.poses.size(); ++i) {
    if (r.ok[i])
      dpan.push_back(WrapDeg(r.poses[i].pan_deg() - truth.pose[i].pan_deg()));
  }
  return Quantile(dpan, 0.5);
}

// Over the frames of one seed (seed_index >= 0) or of all (-1).
Accuracy Measure(const Row& r, const PooledTruth& truth, double pan_offset_deg, int seed_index) {
  Accuracy a;
  a.pan_offset_deg = pan_offset_deg;
  std::vector<double> dpan, dtilt, dfocal, dpan_moving, dtilt_moving;
  for (std::size_t i = 0; i < r.poses.size(); ++i) {
    if (seed_index >= 0 && truth.seed_index[i] != seed_index)
      continue;
    ++a.frames;
    if (!r.ok[i])
      continue;
    ++a.tracked;
    const PtzPose& t = truth.pose[i];
    const double pan = std::abs(WrapDeg(r.poses[i].pan_deg() - t.pan_deg()) - pan_offset_deg);
    const double tilt = std::abs(r.poses[i].tilt_deg() - t.tilt_deg());
    dpan.push_back(pan);
    dtilt.push_back(tilt);
    dfocal.push_back(100 * std::abs(r.poses[i].focal_px / t.focal_px - 1));
    if (truth.moving[i]) {
      dpan_moving.push_back(pan);
      dtilt_moving.push_back(tilt);
    }
  }
  a.moving = static_cast<int>(dpan_moving.size());
  a.pan_med = Quantile(dpan, 0.5);
  a.pan_p95 = Quantile(dpan, 0.95);
  a.tilt_med = Quantile(dtilt, 0.5);
  a.tilt_p95 = Quantile(dtilt, 0.95);
  a.focal_med_pct = Quantile(dfocal, 0.5);
  a.pan_p95_moving = Quantile(dpan_moving, 0.95);
  a.tilt_p95_moving = Quantile(dtilt_moving, 0.95);
  return a;
}

// A moving-frames figure, "n/a" when no tracked frame moved.
std::string MovingDeg(const Accuracy& a, double value) {
  char text[32] = "n/a";
  if (a.moving > 0)
    std::snprintf(text, sizeof(text), "%.5f", value);
  return text;
}

} // namespace

void PrintTable(const BenchOptions& b, const std::vector<Row>& rows, int a_index, const PooledTruth& truth,
                double decode_s) {
  const double n_images = static_cast<double>(truth.pose.size());
  const int n_moving = static_cast<int>(std::count(truth.moving.begin(), truth.moving.end(), true));
  std::string seed_list;
  for (unsigned s : b.seeds)
    seed_list += (seed_list.empty() ? "" : ",") + std::to_string(s);
  std::string load_average = "?";
  {
    std::ifstream in("/proc/loadavg");
    std::getline(in, load_average);
  }
  std::printf("\n%.0f frames %dx%d: %zu seeds (%s) x %d frames, %d moving (true pose differs from the "
              "previous frame's); decode %.2f ms/frame, MJPG, reported separately; load average now: %s\n",
              n_images, b.width, b.height, b.seeds.size(), seed_list.c_str(), b.frames, n_moving,
              1e3 * decode_s / n_images, load_average.c_str());
  std::printf("%-36s %9s %9s %8s %9s %8s %8s %8s %9s %10s %9s %9s %8s %10s %10s %10s %10s %10s %10s %10s "
              "%8s %8s\n",
              "method", "ms/frame", "frames/s", "vs (a)", "cpu ms/f", "med cpu", "p95 cpu", "max cpu",
              "det ms/f", "cpu vs (a)", "total/f", "1 core/s", "vs (a)", "pan med°", "pan p95°", "tilt med°",
              "tilt p95°", "pan p95m°", "tilt p95m°", "focal med%", "tracked", "SIFT fr.");
  const double a_ms = a_index >= 0 ? rows[static_cast<std::size_t>(a_index)].ms / n_images : 0.0;
  const double a_cpu = a_index >= 0 ? rows[static_cast<std::size_t>(a_index)].cpu_ms / n_images : 0.0;
  // Ratios to (a) only when (a) ran (--baselines 1).
  const auto vs_a = [&](double ratio) {
    char text[32] = "n/a";
    if (a_index >= 0)
      std::snprintf(text, sizeof(text), "%.1fx", ratio);
    return std::string(text);
  };
  std::vector<double> offsets;
  for (const Row& r : rows) {
    offsets.push_back(PanOffsetDeg(r, truth));
    const Accuracy a = Measure(r, truth, offsets.back(), -1);
    const double ms = r.ms / n_images;
    const double total = (r.cpu_ms + r.detect_ms) / n_images; // both threads: the one-core cost
    std::printf("%-36s %9.2f %9.1f %8s %9.2f %8.2f %8.2f %8.2f %9.2f %10s %9.2f %9.1f %8s %10.5f %10.5f "
                "%10.5f %10.5f %10s %10s %10.4f %7.1f%% %8d\n",
                r.name.c_str(), ms, 1e3 / ms, vs_a(a_ms / ms).c_str(), r.cpu_ms / n_images,
                Quantile(r.frame_cpu, 0.5), Quantile(r.frame_cpu, 0.95),
                r.frame_cpu.empty() ? 0.0 : *std::max_element(r.frame_cpu.begin(), r.frame_cpu.end()),
                r.detect_ms / n_images, vs_a(a_cpu / (std::max(r.cpu_ms, r.detect_ms) / n_images)).c_str(),
                total, 1e3 / total, vs_a(a_cpu / total).c_str(), a.pan_med, a.pan_p95, a.tilt_med, a.tilt_p95,
                MovingDeg(a, a.pan_p95_moving).c_str(), MovingDeg(a, a.tilt_p95_moving).c_str(),
                a.focal_med_pct, 100.0 * a.tracked / n_images, r.sift_frames);
  }
  std::printf("pan offsets removed (median pan error over all seeds, CONVENTIONS §6):");
  for (std::size_t k = 0; k < rows.size(); ++k)
    std::printf("%s %s %+.5f°", k ? ";" : "", rows[k].name.c_str(), offsets[k]);
  std::printf("\n");
  // Per seed: ptzmr's and (a)'s p95 over that seed's frames (all | moving), the pooled offset.
  for (std::size_t s = 0; s < b.seeds.size(); ++s) {
    const int si = static_cast<int>(s);
    std::string line;
    for (int k : {0, a_index}) {
      if (k < 0)
        continue;
      const Accuracy a =
          Measure(rows[static_cast<std::size_t>(k)], truth, offsets[static_cast<std::size_t>(k)], si);
      char text[160];
      std::snprintf(text, sizeof(text), "%s %s pan/tilt p95° %.5f/%.5f, moving %s/%s (%d tracked)",
                    line.empty() ? "" : ";", k == 0 ? "ptzmr" : "(a)", a.pan_p95, a.tilt_p95,
                    MovingDeg(a, a.pan_p95_moving).c_str(), MovingDeg(a, a.tilt_p95_moving).c_str(),
                    a.tracked);
      line += text;
    }
    // The other rows only when they lost frames of this seed.
    for (std::size_t k = 0; k < rows.size(); ++k) {
      const Accuracy a = Measure(rows[k], truth, offsets[k], si);
      if (static_cast<int>(k) != 0 && static_cast<int>(k) != a_index && a.tracked < a.frames)
        line += "; " + rows[k].name + " " + std::to_string(a.tracked) + " tracked";
    }
    int moving = 0;
    for (std::size_t i = 0; i < truth.moving.size(); ++i)
      moving += truth.moving[i] && truth.seed_index[i] == si ? 1 : 0;
    std::printf("seed %u (%d of %d frames moving):%s\n", b.seeds[s], moving, b.frames, line.c_str());
  }
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const Row& r = rows[k];
    if (r.detect_ms <= 0.0 && r.sift_frames >= 0 && static_cast<int>(k) != a_index && r.runs > 0) {
      // One thread does everything: its CPU after the first frames is the steady rate on one core.
      const double later = n_images - r.runs;
      const double tracker = (r.cpu_ms - r.first_cpu_ms) / later;
      std::printf("%s: %.2f ms/frame mean after each sequence's first frame (the first, relocalisation "
                  "against the whole map: %.1f ms mean of %d; SIFT frames included): one core %.0f frames/s, "
                  "%s (a)\n",
                  r.name.c_str(), tracker, r.first_cpu_ms / r.runs, r.runs, 1e3 / std::max(tracker, 1e-3),
                  vs_a(a_cpu / tracker).c_str());
      continue;
    }
    if (r.detect_ms <= 0.0)
      continue;
    const double det = r.detect_ms / n_images;
    const double later = n_images - r.runs; // frames after each sequence's first
    const double tracker = (r.cpu_ms - r.first_cpu_ms) / later;
    const double total_later = (r.cpu_ms - r.first_cpu_ms + r.detect_ms) / later;
    std::printf("%s: tracker thread %.2f ms/frame mean after each sequence's first frame (the first, "
                "relocalisation against the whole map: %.1f ms mean of %d); detection thread %.2f ms/frame "
                "(jobs: %d full frame, %d strips): at the tracker thread's %.0f frames/s it needs %.0f %% of "
                "a second core; both threads %.2f ms/frame after the first frames (one core: %.0f frames/s, "
                "%s (a))\n",
                r.name.c_str(), tracker, r.first_cpu_ms / r.runs, r.runs, det, r.detections.full,
                r.detections.strips, 1e3 / std::max(tracker, 1e-3), 100.0 * det / std::max(tracker, 1e-3),
                total_later, 1e3 / total_later, vs_a(a_cpu / total_later).c_str());
  }
  std::printf(
      "ms/frame: wall time of the run per frame (decode excluded; ptzmr waits for a detection due "
      "at its frame, so this is the file-mode rate); cpu ms/f: the tracker thread's mean CPU time per "
      "frame (med, p95, max cpu: of the median, 95th-percentile and slowest frame; (b), (c) include their "
      "shared SIFT detection); det ms/f: the detection thread's; cpu vs (a): (a)'s CPU time over the busier "
      "thread's (the rate with two free cores, whatever the load); total/f: both threads' CPU per frame, "
      "the first frames included (the cost on one core), 1 core/s: its rate, vs (a): (a)'s CPU over it; "
      "pan/tilt med, p95: aligned |error| over the tracked frames of all seeds, p95m: over the moving "
      "frames only; SIFT fr.: SIFT frames on the tracker thread\n");
}

} // namespace ptzmr::tracker_bench
