#include "testing/testing.h"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <gtest/gtest.h>
#include <map>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

namespace fs = std::filesystem;

namespace ptzmr::testing {

namespace {
std::string EnvOr(const char* name, const char* fallback) {
  const char* env = std::getenv(name);
  return env && *env ? env : fallback;
}
} // namespace

fs::path SourceDir() {
  return EnvOr("PTZMR_SOURCE_DIR", PTZMR_DEFAULT_SOURCE_DIR);
}
fs::path PtzmrBinary() {
  return EnvOr("PTZMR_BIN", PTZMR_DEFAULT_BIN);
}

fs::path SharedData(const std::string& relative) {
  const fs::path root = EnvOr("PTZMR_SHARED_DATA", PTZMR_DEFAULT_SHARED_DATA);
  const fs::path path = root / relative;
  if (!fs::exists(path))
    ADD_FAILURE() << "shared data missing: " << path << " (set PTZMR_SHARED_DATA)";
  return path;
}

const cv::Mat& SharedPanorama(const std::string& file) {
  static std::mutex mutex;
  static std::map<std::string, cv::Mat> images; // read once: the panoramas are 4096 px or more wide
  const std::lock_guard<std::mutex> lock(mutex);
  auto it = images.find(file);
  if (it == images.end())
    it = images.emplace(file, cv::imread(SharedData("panoramas/" + file).string(), cv::IMREAD_COLOR)).first;
  return it->second;
}

TempDir::TempDir() {
  const fs::path root = EnvOr("PTZMR_TEST_TMP", PTZMR_DEFAULT_TEST_TMP);
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "test";
  for (char& c : name)
    if (c == '/')
      c = '_';
  std::random_device rd;
  path_ = root / (name + "-" + std::to_string(::getpid()) + "-" + std::to_string(rd() % 100000));
  fs::remove_all(path_);
  fs::create_directories(path_);
}

TempDir::~TempDir() {
  if (!std::getenv("PTZMR_KEEP_TEST_TMP")) {
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
}

namespace {
std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}
std::string Quote(const std::string& s) {
  std::string q(1, '\'');
  for (char c : s) {
    if (c == '\'') {
      q.append("'\\''");
    } else {
      q.push_back(c);
    }
  }
  q.push_back('\'');
  return q;
}
} // namespace

RunResult RunPtzmr(const std::vector<std::string>& args, double timeout_s) {
  TempDir scratch;
  std::string cmd = "timeout " + std::to_string(static_cast<int>(std::ceil(timeout_s))) + " " +
                    Quote(PtzmrBinary().string());
  for (const auto& a : args)
    cmd += " " + Quote(a);
  cmd += " </dev/null >" + Quote((scratch / "out").string()) + " 2>" + Quote((scratch / "err").string());
  const int status = std::system(cmd.c_str());
  RunResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = Slurp(scratch / "out");
  r.err = Slurp(scratch / "err");
  return r;
}

double Psnr(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  CV_Assert(a.size() == b.size() && a.type() == b.type() && a.depth() == CV_8U);
  cv::Mat da, db, diff;
  a.convertTo(da, CV_64F);
  b.convertTo(db, CV_64F);
  cv::absdiff(da, db, diff);
  diff = diff.mul(diff);
  const int channels = a.channels();
  double sum = 0.0, count = 0.0;
  for (int y = 0; y < a.rows; ++y) {
    const double* row = diff.ptr<double>(y);
    for (int x = 0; x < a.cols; ++x) {
      if (!mask.empty() && mask.at<unsigned char>(y, x) == 0)
        continue;
      for (int c = 0; c < channels; ++c)
        sum += row[x * channels + c];
      count += channels;
    }
  }
  if (count == 0)
    return 0.0;
  const double mse = sum / count;
  return mse <= 1e-12 ? 99.0 : 10.0 * std::log10(255.0 * 255.0 / mse);
}

} // namespace ptzmr::testing
