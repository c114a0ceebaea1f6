#include "ptzmr/io/atomic_file.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "ptzmr/util/error.h"
#include "testing/testing.h"

namespace fs = std::filesystem;

namespace ptzmr {
namespace {

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(AtomicFile, FailedWriteLeavesThePreviousFile) {
  testing::TempDir dir;
  const fs::path target = dir / "out.txt";
  AtomicWriteText(target, "first");
  EXPECT_THROW(AtomicWrite(target,
                           [](const fs::path& temp) {
                             std::ofstream(temp) << "half";
                             throw Error("killed halfway");
                           }),
               Error);
  EXPECT_EQ(ReadAll(target), "first");
  int files = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir.path())) ++files;
  EXPECT_EQ(files, 1) << "the temporary file was left behind";
}

TEST(AtomicFile, UnwritableFolderIsAnError) {
  EXPECT_THROW(AtomicWriteText("/proc/ptzmr_cannot_write_here/x.txt", "x"), Error);
}

TEST(AtomicDirectory, CommitReplacesAndAbortRemoves) {
  testing::TempDir dir;
  const fs::path target = dir / "dataset";
  {
    AtomicDirectory d(target);
    std::ofstream(d.path() / "a.txt") << "a";
    EXPECT_FALSE(fs::exists(target));
    d.Commit();
  }
  EXPECT_TRUE(fs::exists(target / "a.txt"));
  {
    AtomicDirectory d(target);
    std::ofstream(d.path() / "b.txt") << "b";
    // destroyed without Commit: an error happened; the old folder stays as it was
  }
  EXPECT_TRUE(fs::exists(target / "a.txt"));
  EXPECT_FALSE(fs::exists(target / "b.txt"));
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir.path())) ++entries;
  EXPECT_EQ(entries, 1);
}

}  // namespace
}  // namespace ptzmr
