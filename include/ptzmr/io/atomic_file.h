// Outputs that are complete or absent: everything is written under a temporary name in the same
// folder, then renamed over the target (rename is atomic on POSIX within a file system). A process
// killed halfway leaves at most a stray "*.tmp-*" file, never a half-written target.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

namespace ptzmr {

// Calls write(temp_path) and then renames temp_path to path (fsync'ed first). If write throws, the
// temporary is removed and the exception propagates; path is left as it was.
void AtomicWrite(const std::filesystem::path& path,
                 const std::function<void(const std::filesystem::path& temp_path)>& write);

// Writes text to path atomically.
void AtomicWriteText(const std::filesystem::path& path, const std::string& text);

// A folder built under a temporary name beside its target and renamed into place by Commit(). If the
// object is destroyed without Commit() (an exception, an error), the temporary folder is deleted.
// An existing target folder is replaced only at Commit().
class AtomicDirectory {
 public:
  explicit AtomicDirectory(std::filesystem::path target);
  ~AtomicDirectory();
  AtomicDirectory(const AtomicDirectory&) = delete;
  AtomicDirectory& operator=(const AtomicDirectory&) = delete;

  // Where to write the contents.
  const std::filesystem::path& path() const { return temp_; }
  void Commit();

 private:
  std::filesystem::path target_;
  std::filesystem::path temp_;
  bool committed_ = false;
};

// Throws Error unless a file exists and can be read; the message names the file and what it is.
void RequireReadableFile(const std::filesystem::path& path, const std::string& what);

}  // namespace ptzmr
