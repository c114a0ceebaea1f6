// OpenCV's sample stereo chessboard pairs (left01.jpg ... right14.jpg, 9 x 6 inner corners) from
// Debian's opencv-doc package, decompressed into a temporary folder where the package gzips them.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <gtest/gtest.h>
#include <string>
#include <vector>

namespace ptzmr::testing {

inline std::filesystem::path OpenCvSampleDataDir() {
  for (const char* dir : {"/usr/share/doc/opencv-doc/examples/data", "/usr/share/opencv4/samples/data"})
    if (std::filesystem::exists(std::filesystem::path(dir) / "left01.jpg") ||
        std::filesystem::exists(std::filesystem::path(dir) / "left01.jpg.gz"))
      return dir;
  ADD_FAILURE() << "OpenCV sample images not found: install opencv-doc (scripts/setup)";
  return {};
}

// The 13 pairs (01..09, 11..14) as readable paths; gzip'ed files are unpacked into `scratch`.
inline void OpenCvStereoSamples(const std::filesystem::path& scratch, std::vector<std::string>* left,
                                std::vector<std::string>* right) {
  const std::filesystem::path dir = OpenCvSampleDataDir();
  for (int i = 1; i <= 14; ++i) {
    for (int side = 0; side < 2; ++side) {
      char name[32];
      std::snprintf(name, sizeof name, "%s%02d.jpg", side == 0 ? "left" : "right", i);
      std::filesystem::path p = dir / name;
      if (!std::filesystem::exists(p)) {
        const std::filesystem::path gz = dir / (std::string(name) + ".gz");
        if (!std::filesystem::exists(gz))
          continue;
        p = scratch / name;
        const std::string cmd = "gzip -dc '" + gz.string() + "' > '" + p.string() + "'";
        if (std::system(cmd.c_str()) != 0)
          ADD_FAILURE() << "cannot unpack " << gz;
      }
      (side == 0 ? left : right)->push_back(p.string());
    }
  }
}

} // namespace ptzmr::testing
