// Helpers shared by the test suite: where the real data lives, scratch folders, running the ptzmr
// program, image comparison.
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace ptzmr::testing {

// The source tree and the built ptzmr program (overridable by PTZMR_SOURCE_DIR and PTZMR_BIN).
std::filesystem::path SourceDir();
std::filesystem::path PtzmrBinary();

// A file or folder under ../shared/data (overridable by the environment variable PTZMR_SHARED_DATA).
// Fails the test (FAIL() / ADD_FAILURE) if it does not exist: these tests must not silently vanish.
std::filesystem::path SharedData(const std::string& relative);

// The colour image of a real panorama under ../shared/data/panoramas (e.g. "pannellum-examplepano.jpg"),
// read once per test program; empty (after a test failure from SharedData) if it is missing.
const cv::Mat& SharedPanorama(const std::string& file);

// A fresh, empty folder for this test (under build/test_tmp, or PTZMR_TEST_TMP), removed by the
// destructor unless PTZMR_KEEP_TEST_TMP is set.
class TempDir {
public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

private:
  std::filesystem::path path_;
};

// Result of running the ptzmr program (PTZMR_BIN) with arguments.
struct RunResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};
RunResult RunPtzmr(const std::vector<std::string>& args, double timeout_s = 600.0);

// Peak signal-to-noise ratio in dB between two 8-bit images of one size, over pixels where mask is
// non-zero (whole image when mask is empty).
double Psnr(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask = cv::Mat());

} // namespace ptzmr::testing
