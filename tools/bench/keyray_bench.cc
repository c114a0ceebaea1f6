// Key-ray map benchmark: the spatial index's QueryVisible against projecting every key-ray (the
// baseline), LoadMap of a 100 000 key-ray map against reading the file's bytes, and memory per
// key-ray against float descriptors. Build Release; run: ptzmr_keyray_bench [--keyrays N].
#include "ptzmr/geometry/angles.h"
#include "ptzmr/map/keyray_map.h"
#include "ptzmr/map/map_file.h"

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <unistd.h>

namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

} // namespace

int main(int argc, char** argv) {
  using namespace ptzmr;
  CLI::App app{"Key-ray map: spatial index, map file load time, memory"};
  int num_keyrays = 100000;
  int num_poses = 500;
  double margin_px = 20.0;
  app.add_option("--keyrays", num_keyrays, "key-rays in the map")->check(CLI::Range(1, 10000000));
  app.add_option("--poses", num_poses, "query poses")->check(CLI::Range(1, 1000000));
  app.add_option("--margin", margin_px, "query margin (px)");
  CLI11_PARSE(app, argc, argv);

  // Key-rays where a PTZ camera looks: tilt −30°..60°, all pans; random descriptors.
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<KeyRay> rays(static_cast<std::size_t>(num_keyrays));
  for (KeyRay& k : rays) {
    const double sin_tilt =
        std::sin(DegToRad(-30.0)) + u(rng) * (std::sin(DegToRad(60.0)) - std::sin(DegToRad(-30.0)));
    k.ray_in_mount = DirectionFromRayAngles({kPi * (2.0 * u(rng) - 1.0), std::asin(sin_tilt)}).cast<float>();
    k.scale_rad = 0.003f;
    k.num_views = 2;
  }
  cv::Mat descriptors(num_keyrays, 128, CV_8U);
  cv::randu(descriptors, 0, 256);
  const KeyRayMap map(rays, descriptors, DegToRad(2.0));
  const CameraIntrinsics intr = CameraIntrinsics::Centered(1280, 720);
  std::vector<PtzPose> poses;
  for (int i = 0; i < num_poses; ++i) {
    poses.push_back(
        PtzPose::FromDegrees(360.0 * u(rng) - 180.0, -20.0 + 70.0 * u(rng), 800.0 * std::pow(5.0, u(rng))));
  }

  // 1. QueryVisible vs projecting every key-ray.
  std::vector<int> visible;
  std::size_t found_index = 0, found_brute = 0;
  const auto t0 = Clock::now();
  for (const PtzPose& p : poses) {
    map.QueryVisible(p, intr, margin_px, &visible);
    found_index += visible.size();
  }
  const auto t1 = Clock::now();
  for (const PtzPose& p : poses) {
    for (std::size_t i = 0; i < map.size(); ++i) {
      const Projection proj = ProjectRayInMount(map[i].ray_in_mount.cast<double>(), p, intr);
      if (proj.in_front && proj.pixel.x() >= -0.5 - margin_px &&
          proj.pixel.x() < intr.width - 0.5 + margin_px && proj.pixel.y() >= -0.5 - margin_px &&
          proj.pixel.y() < intr.height - 0.5 + margin_px) {
        ++found_brute;
      }
    }
  }
  const auto t2 = Clock::now();
  const double index_us = 1e6 * Seconds(t0, t1) / num_poses;
  const double brute_us = 1e6 * Seconds(t1, t2) / num_poses;

  // 2. Map file: save, load (with and without the panorama), against reading the bytes.
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("ptzmr_keyray_bench_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  PtzMap ptz_map;
  ptz_map.camera = intr;
  ptz_map.keyrays = map;
  // A real 4096 x 2048 panorama (noise would be a PNG worst case no map has).
  const cv::Mat photo = cv::imread(PTZMR_DEFAULT_SHARED_DATA "/panoramas/pannellum-examplepano.jpg");
  if (photo.empty()) {
    std::fprintf(stderr, "ptzmr_keyray_bench: cannot read the shared panorama\n");
    return 1;
  }
  cv::cvtColor(photo, ptz_map.panorama, cv::COLOR_BGR2BGRA);
  const auto t3 = Clock::now();
  SaveMap(dir / "bench.ptzmap", ptz_map);
  const auto t4 = Clock::now();
  const PtzMap loaded = LoadMap(dir / "bench.ptzmap");
  const auto t5 = Clock::now();
  MapLoadOptions tracker;
  tracker.panorama = false;
  const PtzMap loaded_tracker = LoadMap(dir / "bench.ptzmap", tracker);
  const auto t6 = Clock::now();
  tracker.verify = false;
  const PtzMap loaded_unverified = LoadMap(dir / "bench.ptzmap", tracker);
  const auto t6b = Clock::now();
  const auto t6c = Clock::now();
  std::ifstream in(dir / "bench.ptzmap", std::ios::binary);
  std::vector<char> bytes(std::filesystem::file_size(dir / "bench.ptzmap"));
  in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  const auto t7 = Clock::now();
  const auto file_mb = static_cast<double>(bytes.size()) / 1e6;
  std::filesystem::remove_all(dir);

  // 3. Memory.
  const double bytes_per_keyray = static_cast<double>(map.MemoryBytes()) / static_cast<double>(map.size());
  const double float_bytes_per_keyray = static_cast<double>(sizeof(KeyRay) + 128 * sizeof(float));

  std::printf("key-ray map benchmark: %d key-rays, %d poses (1280x720, f 800..4000 px, margin %.0f px)\n",
              num_keyrays, num_poses, margin_px);
  std::printf("%-44s %14s %14s %10s\n", "", "ptzmr", "baseline", "ratio");
  std::printf("%-44s %12.1f us %12.1f us %9.1fx\n", "QueryVisible vs projecting every key-ray", index_us,
              brute_us, brute_us / index_us);
  std::printf("%-44s %14.1f %14.1f %10s\n", "  key-rays found per pose",
              static_cast<double>(found_index) / num_poses, static_cast<double>(found_brute) / num_poses,
              found_index == found_brute ? "equal" : "DIFFER");
  std::printf("%-44s %12.3f s  %12.3f s  %9.1fx\n", "LoadMap (with 4096x2048 panorama) vs read",
              Seconds(t4, t5), Seconds(t6c, t7), Seconds(t4, t5) / Seconds(t6c, t7));
  std::printf("%-44s %12.3f s  %12.3f s  %9.1fx\n", "LoadMap (no panorama, tracker) vs read", Seconds(t5, t6),
              Seconds(t6c, t7), Seconds(t5, t6) / Seconds(t6c, t7));
  std::printf("%-44s %12.3f s  %12.3f s  %9.1fx\n", "LoadMap (no panorama, no verification) vs read",
              Seconds(t6, t6b), Seconds(t6c, t7), Seconds(t6, t6b) / Seconds(t6c, t7));
  std::printf("%-44s %12.3f s  %14s %10s\n", "SaveMap", Seconds(t3, t4), "", "");
  std::printf("%-44s %12.1f MB %14s %10s\n", "map file size", file_mb, "", "");
  std::printf("%-44s %12.1f B  %12.1f B  %9.2fx\n", "memory per key-ray vs float descriptors",
              bytes_per_keyray, float_bytes_per_keyray, float_bytes_per_keyray / bytes_per_keyray);
  return (found_index == found_brute && loaded.keyrays.size() == map.size() &&
          loaded_tracker.keyrays.size() == map.size() && loaded_unverified.keyrays.size() == map.size())
             ? 0
             : 1;
}
