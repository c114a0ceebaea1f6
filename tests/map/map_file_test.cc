// The map file: exact round trip, and a clear Error for every kind of bad file (newer version,
// truncated, corrupt, not a map), and atomic writes (a writer that dies midway leaves the old map).
#include "ptzmr/geometry/angles.h"
#include "ptzmr/map/map_file.h"
#include "ptzmr/util/error.h"
#include "testing/testing.h"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <fstream>
#include <gtest/gtest.h>
#include <random>
#include <regex>
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

namespace ptzmr {
namespace {

namespace fs = std::filesystem;

PtzMap MakeMap(int num_keyrays, unsigned seed, int panorama_width = 256) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  PtzMap map;
  map.camera = CameraIntrinsics::Centered(1280, 720);
  map.camera.cx = 641.25;
  map.camera.distortion.k1 = -0.0123456789;
  map.camera.distortion.p2 = 1e-5 / 3.0;
  for (int v = 0; v < 5; ++v) {
    map.views.push_back(
        {"view_" + std::to_string(v) + (v == 3 ? " \"quoted\", ünïcode" : ""),
         PtzPose::FromDegrees(-170.0 + 71.3 * v + u(rng), 30.0 * u(rng) - 10.0, 800.0 + 1000.0 * u(rng)),
         1 + v});
  }
  std::vector<KeyRay> rays(static_cast<std::size_t>(num_keyrays));
  for (KeyRay& k : rays) {
    k.ray_in_mount = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized().cast<float>();
    k.scale_rad = static_cast<float>(1e-3 + 1e-2 * u(rng));
    k.orientation_deg = static_cast<float>(360.0 * u(rng));
    k.response = static_cast<float>(0.1 * u(rng));
    k.num_views = static_cast<std::uint16_t>(1 + rng() % 9);
  }
  cv::Mat descriptors(num_keyrays, 128, CV_8U);
  cv::randu(descriptors, 0, 256);
  map.keyrays = KeyRayMap(std::move(rays), descriptors, DegToRad(2.0));
  if (panorama_width > 0) {
    map.panorama.create(panorama_width / 2, panorama_width, CV_8UC4);
    cv::randu(map.panorama, 0, 256);
  }
  map.created_utc = "2026-12-14T19:31:51Z";
  map.ptzmr_version = "0.1.0";
  return map;
}

void ExpectEqualMaps(const PtzMap& a, const PtzMap& b) {
  EXPECT_EQ(a.camera.width, b.camera.width);
  EXPECT_EQ(a.camera.height, b.camera.height);
  EXPECT_EQ(a.camera.cx, b.camera.cx);
  EXPECT_EQ(a.camera.cy, b.camera.cy);
  EXPECT_EQ(a.camera.distortion.k1, b.camera.distortion.k1);
  EXPECT_EQ(a.camera.distortion.k2, b.camera.distortion.k2);
  EXPECT_EQ(a.camera.distortion.p1, b.camera.distortion.p1);
  EXPECT_EQ(a.camera.distortion.p2, b.camera.distortion.p2);
  EXPECT_EQ(a.camera.distortion.k3, b.camera.distortion.k3);
  ASSERT_EQ(a.views.size(), b.views.size());
  for (std::size_t i = 0; i < a.views.size(); ++i) {
    EXPECT_EQ(a.views[i].name, b.views[i].name);
    EXPECT_EQ(a.views[i].pose.pan_rad, b.views[i].pose.pan_rad);
    EXPECT_EQ(a.views[i].pose.tilt_rad, b.views[i].pose.tilt_rad);
    EXPECT_EQ(a.views[i].pose.focal_px, b.views[i].pose.focal_px);
    EXPECT_EQ(a.views[i].num_frames, b.views[i].num_frames);
  }
  ASSERT_EQ(a.keyrays.size(), b.keyrays.size());
  EXPECT_EQ(a.keyrays.cell_size_rad(), b.keyrays.cell_size_rad());
  for (std::size_t i = 0; i < a.keyrays.size(); ++i) {
    ASSERT_EQ(std::memcmp(&a.keyrays[i], &b.keyrays[i], sizeof(KeyRay)), 0) << "key-ray " << i;
  }
  ASSERT_EQ(a.keyrays.descriptors().size(), b.keyrays.descriptors().size());
  EXPECT_EQ(std::memcmp(a.keyrays.descriptors().data, b.keyrays.descriptors().data,
                        a.keyrays.descriptors().total()),
            0);
  ASSERT_EQ(a.panorama.size(), b.panorama.size());
  ASSERT_EQ(a.panorama.type(), b.panorama.type());
  if (!a.panorama.empty()) {
    EXPECT_EQ(std::memcmp(a.panorama.data, b.panorama.data, a.panorama.total() * a.panorama.elemSize()), 0);
  }
  EXPECT_EQ(a.created_utc, b.created_utc);
  EXPECT_EQ(a.ptzmr_version, b.ptzmr_version);
}

// The Error message of LoadMap, or "" if it loaded.
std::string LoadError(const fs::path& path) {
  try {
    LoadMap(path);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

void ExecSql(const fs::path& path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
  sqlite3_close(db);
}

std::vector<char> ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<char>(std::istreambuf_iterator<char>(in), {});
}

void WriteBytes(const fs::path& path, const std::vector<char>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

TEST(MapFile, RoundTripIsExact) {
  testing::TempDir dir;
  const PtzMap map = MakeMap(3000, 1);
  SaveMap(dir / "a.ptzmap", map);
  const PtzMap loaded = LoadMap(dir / "a.ptzmap");
  ExpectEqualMaps(map, loaded);
  // The index works on the loaded map as on the original.
  const PtzPose pose = PtzPose::FromDegrees(10.0, 5.0, 900.0);
  EXPECT_EQ(loaded.keyrays.QueryVisible(pose, map.camera, 10.0),
            map.keyrays.QueryVisible(pose, map.camera, 10.0));

  const MapInfo info = ReadMapInfo(dir / "a.ptzmap");
  EXPECT_EQ(info.format_version, kMapFormatVersion);
  EXPECT_EQ(info.num_views, 5);
  EXPECT_EQ(info.num_keyrays, 3000);
  EXPECT_EQ(info.camera.width, 1280);
  EXPECT_EQ(info.camera.cx, 641.25);
  EXPECT_EQ(info.panorama_width, 256);
  EXPECT_EQ(info.panorama_height, 128);
  EXPECT_EQ(info.created_utc, "2026-12-14T19:31:51Z");

  // Without the panorama (the tracker's load).
  MapLoadOptions no_panorama;
  no_panorama.panorama = false;
  EXPECT_TRUE(LoadMap(dir / "a.ptzmap", no_panorama).panorama.empty());
}

TEST(MapFile, EmptyMapAndDefaultsRoundTrip) {
  testing::TempDir dir;
  PtzMap map;
  map.camera = CameraIntrinsics::Centered(640, 360);
  map.keyrays = KeyRayMap({}, cv::Mat(), DegToRad(3.0));
  SaveMap(dir / "empty.ptzmap", map);
  const PtzMap loaded = LoadMap(dir / "empty.ptzmap");
  EXPECT_TRUE(loaded.views.empty());
  EXPECT_TRUE(loaded.keyrays.empty());
  EXPECT_TRUE(loaded.panorama.empty());
  EXPECT_TRUE(std::regex_match(loaded.created_utc, std::regex(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ)")))
      << loaded.created_utc;
  EXPECT_FALSE(loaded.ptzmr_version.empty());
}

TEST(MapFile, NewerFormatVersionIsRefusedWithAClearMessage) {
  testing::TempDir dir;
  SaveMap(dir / "m.ptzmap", MakeMap(100, 2));
  ExecSql(dir / "m.ptzmap", "PRAGMA user_version=7");
  const std::string error = LoadError(dir / "m.ptzmap");
  EXPECT_NE(error.find("map format version 7 is newer than this ptzmr (reads up to 1); upgrade ptzmr"),
            std::string::npos)
      << error;
  EXPECT_THROW(ReadMapInfo(dir / "m.ptzmap"), Error);
}

TEST(MapFile, TruncatedFilesAreRefused) {
  testing::TempDir dir;
  SaveMap(dir / "m.ptzmap", MakeMap(5000, 3));
  const std::vector<char> bytes = ReadBytes(dir / "m.ptzmap");
  ASSERT_GT(bytes.size(), 100000u);
  for (double fraction : {0.99, 0.9, 0.5, 0.1, 0.01}) {
    const fs::path cut = dir / ("cut" + std::to_string(fraction) + ".ptzmap");
    WriteBytes(cut, std::vector<char>(bytes.begin(),
                                      bytes.begin() +
                                          static_cast<long>(fraction * static_cast<double>(bytes.size()))));
    const std::string error = LoadError(cut);
    EXPECT_FALSE(error.empty()) << "fraction " << fraction;
    EXPECT_NE(error.find(cut.string()), std::string::npos) << error; // names the file
  }
}

TEST(MapFile, ModifiedOrDamagedContentIsRefused) {
  testing::TempDir dir;
  SaveMap(dir / "m.ptzmap", MakeMap(2000, 4));
  fs::copy_file(dir / "m.ptzmap", dir / "edited.ptzmap");
  ExecSql(dir / "edited.ptzmap", "UPDATE keyrays SET descriptor = zeroblob(128) WHERE id = 17");
  EXPECT_NE(LoadError(dir / "edited.ptzmap").find("checksum"), std::string::npos);
  fs::copy_file(dir / "m.ptzmap", dir / "moved.ptzmap");
  ExecSql(dir / "moved.ptzmap", "UPDATE views SET pan_rad = pan_rad + 1e-9 WHERE id = 2");
  EXPECT_NE(LoadError(dir / "moved.ptzmap").find("checksum"), std::string::npos);
  fs::copy_file(dir / "m.ptzmap", dir / "fewer.ptzmap");
  ExecSql(dir / "fewer.ptzmap", "DELETE FROM keyrays WHERE id = 5");
  EXPECT_FALSE(LoadError(dir / "fewer.ptzmap").empty());
  // Raw damage to stored values (a byte of a descriptor, found in the file): the checksum catches it.
  const PtzMap map = LoadMap(dir / "m.ptzmap");
  const std::vector<char> bytes = ReadBytes(dir / "m.ptzmap");
  std::mt19937 rng(4);
  for (int trial = 0; trial < 10; ++trial) {
    const int k = static_cast<int>(rng() % map.keyrays.size());
    const char* descriptor = reinterpret_cast<const char*>(map.keyrays.descriptors().ptr(k));
    const auto found = std::search(bytes.begin(), bytes.end(), descriptor, descriptor + 128);
    ASSERT_NE(found, bytes.end());
    std::vector<char> damaged = bytes;
    const std::size_t at = static_cast<std::size_t>(found - bytes.begin()) + rng() % 128;
    damaged[at] = static_cast<char>(damaged[at] ^ 0x01);
    const fs::path path = dir / ("damaged" + std::to_string(trial) + ".ptzmap");
    WriteBytes(path, damaged);
    EXPECT_NE(LoadError(path).find("checksum"), std::string::npos) << "byte " << at;
  }
}

TEST(MapFile, FilesThatAreNotMapsAreRefused) {
  testing::TempDir dir;
  std::vector<char> random(20000);
  std::mt19937 rng(5);
  for (char& c : random)
    c = static_cast<char>(rng());
  WriteBytes(dir / "random.ptzmap", random);
  EXPECT_NE(LoadError(dir / "random.ptzmap").find("not a ptzmr map"), std::string::npos)
      << LoadError(dir / "random.ptzmap");
  WriteBytes(dir / "empty.ptzmap", {});
  EXPECT_NE(LoadError(dir / "empty.ptzmap").find("not a ptzmr map"), std::string::npos);
  const std::string text = "view,file,pan_deg\n";
  WriteBytes(dir / "text.ptzmap", std::vector<char>(text.begin(), text.end()));
  EXPECT_NE(LoadError(dir / "text.ptzmap").find("not a ptzmr map"), std::string::npos);
  ExecSql(dir / "other.db", "CREATE TABLE meta(key TEXT, value TEXT)");
  EXPECT_NE(LoadError(dir / "other.db").find("not a ptzmr map"), std::string::npos);
  EXPECT_THROW(ReadMapInfo(dir / "random.ptzmap"), Error);
  EXPECT_FALSE(LoadError(dir / "missing.ptzmap").empty());
  EXPECT_FALSE(LoadError(dir.path()).empty()); // a folder
}

TEST(MapFile, AWriterThatFailsMidwayLeavesThePreviousMap) {
  testing::TempDir dir;
  const PtzMap old_map = MakeMap(1000, 6);
  SaveMap(dir / "m.ptzmap", old_map);
  const PtzMap new_map = MakeMap(2000, 7);
  for (const char* stage : {"views", "keyrays", "panorama", "meta", "commit"}) {
    MapSaveOptions dies;
    dies.on_stage = [&](const std::string& s) {
      if (s == stage)
        throw Error("simulated crash");
    };
    EXPECT_THROW(SaveMap(dir / "m.ptzmap", new_map, dies), Error);
    ExpectEqualMaps(old_map, LoadMap(dir / "m.ptzmap"));
  }
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir.path()))
    files += entry.is_regular_file() ? 1 : 0;
  EXPECT_EQ(files, 1); // no temporary left behind
}

TEST(MapFile, AWriterKilledAtAnyMomentLeavesACompleteMap) {
  testing::TempDir dir;
  const PtzMap old_map = MakeMap(500, 8, 0);
  SaveMap(dir / "m.ptzmap", old_map);
  const PtzMap new_map = MakeMap(60000, 9, 1024);
  for (int delay_ms : {5, 40, 120}) {
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      try {
        for (;;)
          SaveMap(dir / "m.ptzmap", new_map);
      } catch (...) {
      }
      _exit(0);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    kill(child, SIGKILL);
    int status = 0;
    waitpid(child, &status, 0);
    const PtzMap loaded = LoadMap(dir / "m.ptzmap"); // must not throw
    EXPECT_TRUE(loaded.keyrays.size() == old_map.keyrays.size() ||
                loaded.keyrays.size() == new_map.keyrays.size());
  }
}

TEST(MapFile, InvalidMapsAreNotWritten) {
  testing::TempDir dir;
  PtzMap map = MakeMap(10, 10);
  map.panorama = cv::Mat(100, 100, CV_8UC4); // not 2:1
  EXPECT_THROW(SaveMap(dir / "m.ptzmap", map), Error);
  map.panorama = cv::Mat(100, 200, CV_8UC3); // not BGRA
  EXPECT_THROW(SaveMap(dir / "m.ptzmap", map), Error);
  EXPECT_FALSE(fs::exists(dir / "m.ptzmap"));
}

} // namespace
} // namespace ptzmr
