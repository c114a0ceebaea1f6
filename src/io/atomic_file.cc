#include "ptzmr/io/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <fstream>
#include <random>
#include <system_error>

#include "ptzmr/util/error.h"

namespace fs = std::filesystem;

namespace ptzmr {
namespace {

std::string RandomSuffix() {
  static thread_local std::mt19937_64 rng{std::random_device{}() ^
                                          static_cast<std::uint64_t>(::getpid()) << 32};
  static const char kChars[] = "abcdefghijklmnopqrstuvwxyz0123456789";
  std::string s(8, 'x');
  for (char& c : s) c = kChars[rng() % (sizeof(kChars) - 1)];
  return s;
}

fs::path TempSibling(const fs::path& target) {
  return target.parent_path() / (target.filename().string() + ".tmp-" + RandomSuffix());
}

void FsyncPath(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

void EnsureParentWritable(const fs::path& target) {
  const fs::path parent = target.parent_path().empty() ? fs::path(".") : target.parent_path();
  std::error_code ec;
  if (!fs::is_directory(parent, ec)) {
    fs::create_directories(parent, ec);
    if (ec) throw Error("cannot create folder " + parent.string() + ": " + ec.message());
  }
  if (::access(parent.c_str(), W_OK) != 0)
    throw Error("cannot write to folder " + parent.string() + ": permission denied");
}

}  // namespace

void AtomicWrite(const fs::path& path, const std::function<void(const fs::path&)>& write) {
  EnsureParentWritable(path);
  const fs::path temp = TempSibling(path);
  try {
    write(temp);
    if (!fs::exists(temp)) throw Error("writing " + path.string() + " produced no file");
    FsyncPath(temp);
    std::error_code ec;
    fs::rename(temp, path, ec);
    if (ec) throw Error("cannot rename " + temp.string() + " to " + path.string() + ": " + ec.message());
  } catch (...) {
    std::error_code ignored;
    fs::remove_all(temp, ignored);
    throw;
  }
}

void AtomicWriteText(const fs::path& path, const std::string& text) {
  AtomicWrite(path, [&](const fs::path& temp) {
    std::ofstream out(temp, std::ios::binary);
    if (!out) throw Error("cannot open " + temp.string() + " for writing");
    out << text;
    out.close();
    if (!out) throw Error("cannot write " + path.string() + " (disk full?)");
  });
}

AtomicDirectory::AtomicDirectory(fs::path target) : target_(std::move(target)) {
  EnsureParentWritable(target_);
  temp_ = TempSibling(target_);
  std::error_code ec;
  fs::create_directories(temp_, ec);
  if (ec) throw Error("cannot create folder " + temp_.string() + ": " + ec.message());
}

AtomicDirectory::~AtomicDirectory() {
  if (!committed_) {
    std::error_code ignored;
    fs::remove_all(temp_, ignored);
  }
}

void AtomicDirectory::Commit() {
  std::error_code ec;
  if (fs::exists(target_)) {
    // Swap in two renames; the old folder is removed only after the new one is in place.
    const fs::path old = TempSibling(target_);
    fs::rename(target_, old, ec);
    if (ec) throw Error("cannot replace " + target_.string() + ": " + ec.message());
    fs::rename(temp_, target_, ec);
    if (ec) {
      fs::rename(old, target_, ec);
      throw Error("cannot rename " + temp_.string() + " to " + target_.string());
    }
    fs::remove_all(old, ec);
  } else {
    fs::rename(temp_, target_, ec);
    if (ec) throw Error("cannot rename " + temp_.string() + " to " + target_.string() + ": " + ec.message());
  }
  committed_ = true;
}

void RequireReadableFile(const fs::path& path, const std::string& what) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error(what + " not found: " + path.string());
  if (fs::is_directory(path, ec)) throw Error(what + " is a folder, not a file: " + path.string());
  if (::access(path.c_str(), R_OK) != 0) throw Error(what + " is not readable: " + path.string());
}

}  // namespace ptzmr
