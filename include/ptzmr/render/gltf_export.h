// The scene as a glTF 2.0 binary (.glb): the (half-)sphere carrying the panorama (unlit, textured from
// inside) and any placed content, in glTF's frame (+Y up: p_gltf = diag(1, −1, −1) · p_mount, see
// gltf_content.h), metres.
#pragma once

#include "ptzmr/render/gltf_content.h"
#include "ptzmr/render/sphere_mesh.h"

#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <vector>

namespace ptzmr::render {

struct GltfExportOptions {
  SphereOptions sphere;
  // The panorama texture is downscaled to at most this width (many viewers stop at 8192 or 16384).
  int max_texture_width = 8192;
  // An opaque panorama goes in as JPEG at this quality; one with transparent (uncovered) parts as PNG.
  int jpeg_quality = 92;

  void Check() const; // throws Error
};

// The .glb bytes. Throws Error on a bad panorama (empty, not 8-bit BGR/BGRA, not 2:1).
std::vector<std::uint8_t> EncodeGlb(const cv::Mat& panorama, const std::vector<PlacedContent>& content,
                                    const GltfExportOptions& options);
// Writes EncodeGlb() to path atomically (complete or absent).
void ExportGlb(const std::filesystem::path& path, const cv::Mat& panorama,
               const std::vector<PlacedContent>& content, const GltfExportOptions& options);

} // namespace ptzmr::render
