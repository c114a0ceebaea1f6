#include "ptzmr/map/map_file.h"

#include "ptzmr/io/atomic_file.h"
#include "ptzmr/util/error.h"
#include "ptzmr/util/version.h"

#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <sqlite3.h>

namespace fs = std::filesystem;

namespace ptzmr {
namespace {

constexpr int kApplicationId = 0x50545A4D; // 'PTZM'
constexpr int kDim = KeyRayMap::kDescriptorDim;

// FNV-1a, 64 bits: a cheap content checksum (SQLite checks its own structure, not the values).
class Fnv1a64 {
public:
  void Add(const void* data, std::size_t size) {
    const auto* bytes = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < size; ++i) {
      hash_ ^= bytes[i];
      hash_ *= 0x100000001b3ULL;
    }
  }
  template <typename T> void AddValue(const T& value) { Add(&value, sizeof(T)); }
  void AddString(const std::string& s) {
    AddValue(static_cast<std::uint64_t>(s.size()));
    Add(s.data(), s.size());
  }
  std::string Hex() const {
    char buffer[17];
    std::snprintf(buffer, sizeof(buffer), "%016" PRIx64, hash_);
    return buffer;
  }

private:
  std::uint64_t hash_ = 0xcbf29ce484222325ULL;
};

// RAII for a connection and a statement; every SQLite failure becomes an Error naming the file.
class Database {
public:
  Database(const fs::path& path, int flags, std::string label) : label_(std::move(label)) {
    if (sqlite3_open_v2(path.c_str(), &db_, flags, nullptr) != SQLITE_OK) {
      const std::string message = db_ != nullptr ? sqlite3_errmsg(db_) : "out of memory";
      sqlite3_close(db_);
      db_ = nullptr;
      throw Error(label_ + ": cannot open (" + message + ")");
    }
    sqlite3_extended_result_codes(db_, 0);
  }
  ~Database() { sqlite3_close(db_); }
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  sqlite3* get() const { return db_; }
  const std::string& label() const { return label_; }

  [[noreturn]] void Fail(int rc, const std::string& what) const {
    const std::string message = sqlite3_errmsg(db_);
    if (rc == SQLITE_NOTADB)
      throw Error(label_ + " is not a ptzmr map (not an SQLite database)");
    if (rc == SQLITE_CORRUPT)
      throw Error(label_ + " is corrupt or truncated (SQLite: " + message + ")");
    throw Error(label_ + ": " + what + " failed (SQLite: " + message + ")");
  }
  void Exec(const std::string& sql) const {
    const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, nullptr);
    if (rc != SQLITE_OK)
      Fail(rc, sql.substr(0, 40));
  }
  void Close() {
    const int rc = sqlite3_close(db_);
    if (rc != SQLITE_OK)
      Fail(rc, "closing");
    db_ = nullptr;
  }

private:
  sqlite3* db_ = nullptr;
  std::string label_;
};

class Statement {
public:
  Statement(const Database& db, const std::string& sql) : db_(db) {
    const int rc = sqlite3_prepare_v2(db.get(), sql.c_str(), -1, &stmt_, nullptr);
    if (rc != SQLITE_OK)
      db.Fail(rc, "preparing \"" + sql.substr(0, 40) + "\"");
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  // True while there is a row.
  bool Step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW)
      return true;
    if (rc == SQLITE_DONE)
      return false;
    db_.Fail(rc, "reading or writing");
  }
  void Run() {
    Step();
    Reset();
  }
  void Reset() {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }
  void Bind(int i, double v) { Check(sqlite3_bind_double(stmt_, i, v)); }
  void Bind(int i, std::int64_t v) { Check(sqlite3_bind_int64(stmt_, i, v)); }
  void Bind(int i, int v) { Check(sqlite3_bind_int(stmt_, i, v)); }
  void Bind(int i, const std::string& v) {
    Check(sqlite3_bind_text(stmt_, i, v.c_str(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
  }
  void BindBlob(int i, const void* data, std::size_t size) {
    Check(sqlite3_bind_blob64(stmt_, i, data, size, SQLITE_STATIC));
  }
  double Double(int i) const { return sqlite3_column_double(stmt_, i); }
  std::int64_t Int(int i) const { return sqlite3_column_int64(stmt_, i); }
  std::string Text(int i) const {
    const unsigned char* text = sqlite3_column_text(stmt_, i);
    return text == nullptr ? std::string()
                           : std::string(reinterpret_cast<const char*>(text),
                                         static_cast<std::size_t>(sqlite3_column_bytes(stmt_, i)));
  }
  const void* Blob(int i) const { return sqlite3_column_blob(stmt_, i); }
  std::size_t Bytes(int i) const { return static_cast<std::size_t>(sqlite3_column_bytes(stmt_, i)); }

private:
  void Check(int rc) const {
    if (rc != SQLITE_OK)
      db_.Fail(rc, "binding a value");
  }
  const Database& db_;
  sqlite3_stmt* stmt_ = nullptr;
};

std::string FormatDouble(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof(buffer), "%.17g", v);
  return buffer;
}

// Meta entries (all except the checksum) in key order, then the content.
void HashMeta(const std::map<std::string, std::string>& meta, Fnv1a64* hash) {
  for (const auto& [key, value] : meta) {
    if (key == "checksum")
      continue;
    hash->AddString(key);
    hash->AddString(value);
  }
}

void HashView(const MapView& v, Fnv1a64* hash) {
  hash->AddString(v.name);
  hash->AddValue(v.pose.pan_rad);
  hash->AddValue(v.pose.tilt_rad);
  hash->AddValue(v.pose.focal_px);
  hash->AddValue(static_cast<std::int64_t>(v.num_frames));
}

void HashKeyRay(const KeyRay& k, const std::uint8_t* descriptor, Fnv1a64* hash) {
  hash->AddValue(k.ray_in_mount.x());
  hash->AddValue(k.ray_in_mount.y());
  hash->AddValue(k.ray_in_mount.z());
  hash->AddValue(k.scale_rad);
  hash->AddValue(k.orientation_deg);
  hash->AddValue(k.response);
  hash->AddValue(k.num_views);
  hash->Add(descriptor, kDim);
}

std::map<std::string, std::string> MakeMeta(const PtzMap& map, const std::string& created,
                                            const std::string& version) {
  std::map<std::string, std::string> meta;
  meta["application"] = "ptzmr map";
  meta["format_version"] = std::to_string(kMapFormatVersion);
  meta["ptzmr_version"] = version;
  meta["created_utc"] = created;
  meta["camera_width"] = std::to_string(map.camera.width);
  meta["camera_height"] = std::to_string(map.camera.height);
  meta["camera_cx"] = FormatDouble(map.camera.cx);
  meta["camera_cy"] = FormatDouble(map.camera.cy);
  meta["camera_k1"] = FormatDouble(map.camera.distortion.k1);
  meta["camera_k2"] = FormatDouble(map.camera.distortion.k2);
  meta["camera_p1"] = FormatDouble(map.camera.distortion.p1);
  meta["camera_p2"] = FormatDouble(map.camera.distortion.p2);
  meta["camera_k3"] = FormatDouble(map.camera.distortion.k3);
  meta["num_views"] = std::to_string(map.views.size());
  meta["num_keyrays"] = std::to_string(map.keyrays.size());
  meta["keyray_cell_size_rad"] = FormatDouble(map.keyrays.cell_size_rad());
  meta["descriptor_dim"] = std::to_string(kDim);
  meta["descriptor_type"] = "uint8";
  meta["panorama_width"] = std::to_string(map.panorama.cols);
  meta["panorama_height"] = std::to_string(map.panorama.rows);
  return meta;
}

void WriteMap(const fs::path& temp, const fs::path& target, const PtzMap& map, const MapSaveOptions& options,
              const std::string& created, const std::string& version) {
  auto stage = [&](const char* name) {
    if (options.on_stage)
      options.on_stage(name);
  };
  Database db(temp, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, target.string());
  // A fresh temporary file that is discarded on any failure: no journal needed.
  db.Exec("PRAGMA journal_mode=OFF; PRAGMA synchronous=OFF;");
  db.Exec("PRAGMA application_id=" + std::to_string(kApplicationId) +
          "; PRAGMA user_version=" + std::to_string(kMapFormatVersion) + ";");
  db.Exec("BEGIN");
  db.Exec("CREATE TABLE meta(key TEXT PRIMARY KEY NOT NULL, value TEXT NOT NULL);"
          "CREATE TABLE views(id INTEGER PRIMARY KEY, name TEXT NOT NULL, pan_rad REAL NOT NULL, "
          "tilt_rad REAL NOT NULL, focal_px REAL NOT NULL, num_frames INTEGER NOT NULL, pan_deg REAL, "
          "tilt_deg REAL);"
          "CREATE TABLE keyrays(id INTEGER PRIMARY KEY, x REAL NOT NULL, y REAL NOT NULL, z REAL NOT NULL, "
          "scale_rad REAL NOT NULL, orientation_deg REAL NOT NULL, response REAL NOT NULL, "
          "num_views INTEGER NOT NULL, descriptor BLOB NOT NULL);"
          "CREATE TABLE panorama(id INTEGER PRIMARY KEY, format TEXT NOT NULL, width INTEGER NOT NULL, "
          "height INTEGER NOT NULL, data BLOB NOT NULL);");
  const std::map<std::string, std::string> meta = MakeMeta(map, created, version);
  Fnv1a64 hash;
  HashMeta(meta, &hash);
  stage("views");
  {
    Statement insert(db, "INSERT INTO views VALUES(?,?,?,?,?,?,?,?)");
    for (std::size_t i = 0; i < map.views.size(); ++i) {
      const MapView& v = map.views[i];
      insert.Bind(1, static_cast<std::int64_t>(i));
      insert.Bind(2, v.name);
      insert.Bind(3, v.pose.pan_rad);
      insert.Bind(4, v.pose.tilt_rad);
      insert.Bind(5, v.pose.focal_px);
      insert.Bind(6, v.num_frames);
      insert.Bind(7, v.pose.pan_deg());
      insert.Bind(8, v.pose.tilt_deg());
      insert.Run();
      HashView(v, &hash);
    }
  }
  stage("keyrays");
  {
    Statement insert(db, "INSERT INTO keyrays VALUES(?,?,?,?,?,?,?,?,?)");
    const cv::Mat& descriptors = map.keyrays.descriptors();
    for (std::size_t i = 0; i < map.keyrays.size(); ++i) {
      const KeyRay& k = map.keyrays[i];
      const std::uint8_t* d = descriptors.ptr<std::uint8_t>(static_cast<int>(i));
      insert.Bind(1, static_cast<std::int64_t>(i));
      insert.Bind(2, static_cast<double>(k.ray_in_mount.x()));
      insert.Bind(3, static_cast<double>(k.ray_in_mount.y()));
      insert.Bind(4, static_cast<double>(k.ray_in_mount.z()));
      insert.Bind(5, static_cast<double>(k.scale_rad));
      insert.Bind(6, static_cast<double>(k.orientation_deg));
      insert.Bind(7, static_cast<double>(k.response));
      insert.Bind(8, static_cast<int>(k.num_views));
      insert.BindBlob(9, d, kDim);
      insert.Run();
      HashKeyRay(k, d, &hash);
    }
  }
  stage("panorama");
  if (!map.panorama.empty()) {
    std::vector<uchar> png;
    if (!cv::imencode(".png", map.panorama, png, {cv::IMWRITE_PNG_COMPRESSION, options.png_compression})) {
      throw Error(target.string() + ": cannot encode the panorama as PNG");
    }
    Statement insert(db, "INSERT INTO panorama VALUES(0,'png',?,?,?)");
    insert.Bind(1, map.panorama.cols);
    insert.Bind(2, map.panorama.rows);
    insert.BindBlob(3, png.data(), png.size());
    insert.Run();
    hash.Add(png.data(), png.size());
  }
  stage("meta");
  {
    Statement insert(db, "INSERT INTO meta VALUES(?,?)");
    for (const auto& [key, value] : meta) {
      insert.Bind(1, key);
      insert.Bind(2, value);
      insert.Run();
    }
    insert.Bind(1, std::string("checksum"));
    insert.Bind(2, hash.Hex());
    insert.Run();
  }
  stage("commit");
  db.Exec("COMMIT");
  db.Close();
}

// Opens a map read-only and checks that it is one this ptzmr can read.
int OpenAndCheckVersion(const Database& db) {
  int application_id = 0;
  {
    Statement q(db, "PRAGMA application_id");
    if (q.Step())
      application_id = static_cast<int>(q.Int(0));
  }
  if (application_id != kApplicationId) {
    throw Error(db.label() + " is not a ptzmr map (an SQLite database of another kind)");
  }
  int version = 0;
  {
    Statement q(db, "PRAGMA user_version");
    if (q.Step())
      version = static_cast<int>(q.Int(0));
  }
  if (version > kMapFormatVersion) {
    throw Error(db.label() + ": map format version " + std::to_string(version) +
                " is newer than this ptzmr (reads up to " + std::to_string(kMapFormatVersion) +
                "); upgrade ptzmr");
  }
  Require(version >= 1, db.label() + " is not a ptzmr map (format version " + std::to_string(version) + ")");
  return version;
}

std::map<std::string, std::string> ReadMeta(const Database& db) {
  std::map<std::string, std::string> meta;
  Statement q(db, "SELECT key, value FROM meta");
  while (q.Step())
    meta[q.Text(0)] = q.Text(1);
  return meta;
}

class MetaReader {
public:
  MetaReader(const std::map<std::string, std::string>& meta, std::string label)
      : meta_(meta), label_(std::move(label)) {}
  const std::string& Text(const std::string& key) const {
    const auto it = meta_.find(key);
    if (it == meta_.end())
      throw Error(label_ + " is corrupt: its meta table has no \"" + key + "\"");
    return it->second;
  }
  double Double(const std::string& key) const {
    const std::string& s = Text(key);
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || *end != '\0' || errno != 0)
      throw Error(label_ + " is corrupt: bad " + key + " \"" + s + "\"");
    return v;
  }
  int Int(const std::string& key) const {
    const std::string& s = Text(key);
    char* end = nullptr;
    errno = 0;
    const long v = std::strtol(s.c_str(), &end, 10);
    if (s.empty() || *end != '\0' || errno != 0 || v < 0 || v > 2147483647L) {
      throw Error(label_ + " is corrupt: bad " + key + " \"" + s + "\"");
    }
    return static_cast<int>(v);
  }

private:
  const std::map<std::string, std::string>& meta_;
  std::string label_;
};

MapInfo InfoFromMeta(const std::map<std::string, std::string>& meta, const std::string& label) {
  const MetaReader r(meta, label);
  MapInfo info;
  info.format_version = r.Int("format_version");
  info.ptzmr_version = r.Text("ptzmr_version");
  info.created_utc = r.Text("created_utc");
  info.camera.width = r.Int("camera_width");
  info.camera.height = r.Int("camera_height");
  info.camera.cx = r.Double("camera_cx");
  info.camera.cy = r.Double("camera_cy");
  info.camera.distortion.k1 = r.Double("camera_k1");
  info.camera.distortion.k2 = r.Double("camera_k2");
  info.camera.distortion.p1 = r.Double("camera_p1");
  info.camera.distortion.p2 = r.Double("camera_p2");
  info.camera.distortion.k3 = r.Double("camera_k3");
  info.num_views = r.Int("num_views");
  info.num_keyrays = r.Int("num_keyrays");
  info.panorama_width = r.Int("panorama_width");
  info.panorama_height = r.Int("panorama_height");
  Require(r.Int("descriptor_dim") == kDim && r.Text("descriptor_type") == "uint8",
          label + ": unsupported descriptors (" + r.Text("descriptor_type") + " x " +
              r.Text("descriptor_dim") + ")");
  return info;
}

void CheckReadable(const fs::path& path) {
  RequireReadableFile(path, "map");
}

} // namespace

std::string CurrentUtcTimestamp() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char buffer[32];
  std::strftime(buffer, sizeof(buffer), "%Y-%m-%dT%H:%M:%SZ", &utc);
  return buffer;
}

void SaveMap(const fs::path& path, const PtzMap& map, const MapSaveOptions& options) {
  Require(map.camera.width > 0 && map.camera.height > 0,
          "map " + path.string() + ": camera size must be positive");
  Require(map.panorama.empty() ||
              (map.panorama.type() == CV_8UC4 && map.panorama.cols == 2 * map.panorama.rows),
          "map " + path.string() + ": the panorama must be 8-bit BGRA and twice as wide as high");
  Require(options.png_compression >= 0 && options.png_compression <= 9,
          "map: png_compression must be in 0..9");
  Require(map.keyrays.empty() || map.keyrays.descriptors().rows == static_cast<int>(map.keyrays.size()),
          "map: key-ray descriptors do not match the key-rays");
  const std::string created = map.created_utc.empty() ? CurrentUtcTimestamp() : map.created_utc;
  const std::string version = map.ptzmr_version.empty() ? std::string(VersionString()) : map.ptzmr_version;
  AtomicWrite(path, [&](const fs::path& temp) { WriteMap(temp, path, map, options, created, version); });
}

MapInfo ReadMapInfo(const fs::path& path) {
  CheckReadable(path);
  const Database db(path, SQLITE_OPEN_READONLY, path.string());
  OpenAndCheckVersion(db);
  return InfoFromMeta(ReadMeta(db), path.string());
}

PtzMap LoadMap(const fs::path& path, const MapLoadOptions& options) {
  CheckReadable(path);
  const std::string label = path.string();
  const Database db(path, SQLITE_OPEN_READONLY, label);
  OpenAndCheckVersion(db);
  if (options.verify) {
    Statement q(db, "PRAGMA quick_check");
    std::string result;
    while (q.Step())
      result += (result.empty() ? "" : "; ") + q.Text(0);
    if (result != "ok")
      throw Error(label + " is corrupt or truncated (SQLite: " + result.substr(0, 200) + ")");
  }
  const std::map<std::string, std::string> meta = ReadMeta(db);
  const MapInfo info = InfoFromMeta(meta, label);
  const double cell_size_rad = MetaReader(meta, label).Double("keyray_cell_size_rad");
  Fnv1a64 hash;
  HashMeta(meta, &hash);

  PtzMap map;
  map.camera = info.camera;
  map.created_utc = info.created_utc;
  map.ptzmr_version = info.ptzmr_version;
  {
    Statement q(db, "SELECT name, pan_rad, tilt_rad, focal_px, num_frames FROM views ORDER BY id");
    while (q.Step()) {
      MapView v;
      v.name = q.Text(0);
      v.pose.pan_rad = q.Double(1);
      v.pose.tilt_rad = q.Double(2);
      v.pose.focal_px = q.Double(3);
      v.num_frames = static_cast<int>(q.Int(4));
      HashView(v, &hash);
      map.views.push_back(std::move(v));
    }
  }
  Require(static_cast<int>(map.views.size()) == info.num_views,
          label + " is corrupt: " + std::to_string(map.views.size()) + " views, meta says " +
              std::to_string(info.num_views));
  std::vector<KeyRay> key_rays(static_cast<std::size_t>(info.num_keyrays));
  cv::Mat descriptors(info.num_keyrays, kDim, CV_8U);
  {
    Statement q(db,
                "SELECT x, y, z, scale_rad, orientation_deg, response, num_views, descriptor FROM keyrays "
                "ORDER BY id");
    std::size_t i = 0;
    while (q.Step()) {
      Require(i < key_rays.size(), label + " is corrupt: more key-rays than its meta table says");
      KeyRay& k = key_rays[i];
      k.ray_in_mount = Eigen::Vector3f(static_cast<float>(q.Double(0)), static_cast<float>(q.Double(1)),
                                       static_cast<float>(q.Double(2)));
      k.scale_rad = static_cast<float>(q.Double(3));
      k.orientation_deg = static_cast<float>(q.Double(4));
      k.response = static_cast<float>(q.Double(5));
      k.num_views = static_cast<std::uint16_t>(q.Int(6));
      Require(q.Bytes(7) == static_cast<std::size_t>(kDim),
              label + " is corrupt: a descriptor is not 128 bytes");
      std::uint8_t* d = descriptors.ptr<std::uint8_t>(static_cast<int>(i));
      std::memcpy(d, q.Blob(7), kDim);
      HashKeyRay(k, d, &hash);
      ++i;
    }
    Require(i == key_rays.size(), label + " is corrupt: " + std::to_string(i) + " key-rays, meta says " +
                                      std::to_string(key_rays.size()));
  }
  if (info.panorama_width > 0) {
    Statement q(db, "SELECT format, width, height, data FROM panorama ORDER BY id LIMIT 1");
    Require(q.Step(), label + " is corrupt: the panorama is missing");
    Require(q.Text(0) == "png" && q.Int(1) == info.panorama_width && q.Int(2) == info.panorama_height,
            label + " is corrupt: the panorama does not match its meta data");
    const auto* data = static_cast<const uchar*>(q.Blob(3));
    const std::size_t bytes = q.Bytes(3);
    if (options.verify)
      hash.Add(data, bytes);
    if (options.panorama) {
      const cv::Mat encoded(1, static_cast<int>(bytes), CV_8U, const_cast<uchar*>(data));
      map.panorama = cv::imdecode(encoded, cv::IMREAD_UNCHANGED);
      Require(map.panorama.type() == CV_8UC4 && map.panorama.cols == info.panorama_width &&
                  map.panorama.rows == info.panorama_height,
              label + " is corrupt: its panorama does not decode to " + std::to_string(info.panorama_width) +
                  "x" + std::to_string(info.panorama_height) + " BGRA");
    }
  }
  if (options.verify && hash.Hex() != MetaReader(meta, label).Text("checksum")) {
    throw Error(label + " is corrupt: checksum mismatch (the file was modified or damaged)");
  }
  map.keyrays = KeyRayMap(std::move(key_rays), descriptors, cell_size_rad);
  return map;
}

} // namespace ptzmr
