// The map file: everything ptzmr track and ptzmr render need, in one SQLite 3 database (in the
// manner of COLMAP's database), versioned and self-describing:
//
//   PRAGMA application_id = 0x50545A4D ('PTZM'), PRAGMA user_version = format version
//   meta(key TEXT PRIMARY KEY, value TEXT)     format_version, ptzmr_version, created_utc,
//        camera_width, camera_height, camera_cx, camera_cy, camera_k1 … camera_k3, num_views,
//        num_keyrays, keyray_cell_size_rad, descriptor_dim, descriptor_type ("uint8"),
//        panorama_width, panorama_height, checksum (FNV-1a 64 of every table's content, hex)
//   views(id INTEGER PRIMARY KEY, name TEXT, pan_rad REAL, tilt_rad REAL, focal_px REAL,
//         num_frames INTEGER, pan_deg REAL, tilt_deg REAL)   (degrees for people reading it)
//   keyrays(id INTEGER PRIMARY KEY, x REAL, y REAL, z REAL, scale_rad REAL, orientation_deg REAL,
//           response REAL, num_views INTEGER, descriptor BLOB)   (128 bytes, uint8)
//   panorama(id INTEGER PRIMARY KEY, format TEXT, width INTEGER, height INTEGER, data BLOB)
//           (one row, PNG of the BGRA panorama; absent when the map has none)
//
// Floating-point values are stored as SQLite REALs (IEEE doubles): exact for the doubles of poses and
// the floats of key-rays, so a round trip is bit-exact. SaveMap writes a temporary file in the
// target's folder and renames it (AtomicWrite): a crash at any point leaves the previous map. LoadMap
// checks, in order: readable file, SQLite database (else "not a ptzmr map"), application id, format
// version (newer → "map format version N is newer than this ptzmr (reads up to M); upgrade ptzmr"),
// structural integrity (PRAGMA quick_check, which catches truncation), counts and the checksum.
#pragma once

#include "ptzmr/geometry/camera.h"
#include "ptzmr/map/keyray_map.h"

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace ptzmr {

// The format version this ptzmr writes and the newest it reads.
inline constexpr int kMapFormatVersion = 1;

struct MapView {
  std::string name; // the `view` of views.csv
  PtzPose pose;
  int num_frames = 1; // frames the background was made of
};

struct PtzMap {
  CameraIntrinsics camera;
  std::vector<MapView> views;
  KeyRayMap keyrays;
  cv::Mat panorama;          // CV_8UC4 BGRA full sphere (CONVENTIONS §2), or empty
  std::string created_utc;   // ISO 8601, "2026-12-14T19:31:51Z"; SaveMap fills it when empty
  std::string ptzmr_version; // of the writer; SaveMap fills it when empty
};

// Metadata only (the meta table): cheap, for `ptzmr info`-like use and for checks before loading.
struct MapInfo {
  int format_version = 0;
  std::string ptzmr_version;
  std::string created_utc;
  CameraIntrinsics camera;
  int num_views = 0;
  int num_keyrays = 0;
  int panorama_width = 0; // 0 without a panorama
  int panorama_height = 0;
};

struct MapSaveOptions {
  // Called between the stages of the write ("meta", "views", "keyrays", "panorama", "commit");
  // progress reporting and tests (throwing from it simulates a writer that dies midway).
  std::function<void(const std::string& stage)> on_stage;
  int png_compression = 3; // cv::IMWRITE_PNG_COMPRESSION for the panorama (0..9)
};

struct MapLoadOptions {
  bool panorama = true; // decode the panorama (the tracker does not need it)
  bool verify = true;   // PRAGMA quick_check and the checksum
};

// Writes map to path atomically. Throws Error on an invalid map (descriptor rows ≠ key-rays, a
// panorama that is not CV_8UC4 2:1) or a failed write (the previous file, if any, is left as it was).
void SaveMap(const std::filesystem::path& path, const PtzMap& map, const MapSaveOptions& options = {});

// Reads a map written by SaveMap (any format version ≤ kMapFormatVersion). Throws Error, naming the
// file, on anything else (see the file comment).
PtzMap LoadMap(const std::filesystem::path& path, const MapLoadOptions& options = {});

// The meta table only, with the same file/type/version checks as LoadMap but no integrity check.
MapInfo ReadMapInfo(const std::filesystem::path& path);

// Now as "YYYY-MM-DDTHH:MM:SSZ".
std::string CurrentUtcTimestamp();

} // namespace ptzmr
