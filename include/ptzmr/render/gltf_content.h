// Virtual content from glTF 2.0 files (.gltf with its buffers and images, or .glb), flattened for
// drawing: every triangle primitive of the default scene becomes one mesh in the content frame.
//
// Frames: glTF is right-handed with +Y up and an asset's front facing +Z; the mount frame of
// CONVENTIONS §1 has +Y down. The content frame is glTF's turned by 180° about X:
//   p_content = diag(1, −1, −1) · p_gltf
// so "up" in the asset is up in the scene and an asset placed in front of the camera faces it.
// A ContentPlacement then puts the content frame into the mount frame (metres).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace ptzmr::render {

struct GltfMaterial {
  std::string name;
  Eigen::Vector4f base_color = Eigen::Vector4f::Ones(); // RGBA factor
  int image = -1;                                       // base colour texture (index into images)
  bool unlit = false;                                   // KHR_materials_unlit
  bool double_sided = false;
  float alpha_cutoff = -1.0f; // alphaMode MASK: cutoff; otherwise < 0 (opaque; BLEND drawn opaque)
};

struct GltfMesh {
  std::string name;
  std::vector<Eigen::Vector3f> positions; // content frame, metres
  std::vector<Eigen::Vector3f> normals;   // content frame (flat normals where the file has none)
  std::vector<Eigen::Vector2f> uvs;       // TEXCOORD_0 (zeros where absent)
  std::vector<std::uint32_t> indices;     // triangles
  int material = -1;
};

struct GltfContent {
  std::vector<GltfMesh> meshes;
  std::vector<GltfMaterial> materials;
  std::vector<cv::Mat> images; // 8-bit BGRA, row 0 = texture coordinate v = 0
  std::size_t TriangleCount() const;
};

// Loads a .gltf or .glb file. Throws Error (naming the file) if it does not parse, references a
// buffer or image that is missing or unreadable, or uses what the loader does not support (sparse
// accessors, non-triangle primitives only).
GltfContent LoadGltf(const std::filesystem::path& path);

// Where content goes in the mount frame: scaled about its origin, turned by pan_deg about the
// mount's vertical axis (positive right, as a camera pans), then moved to position_in_mount_m.
struct ContentPlacement {
  Eigen::Vector3d position_in_mount_m = Eigen::Vector3d::Zero();
  double pan_deg = 0.0;
  double scale = 1.0;

  void Check() const; // throws Error
  Eigen::Matrix4d MountFromContent() const;
};

// Content and its placement, as the renderer and the exporter take them.
struct PlacedContent {
  GltfContent content;
  ContentPlacement placement;
};

} // namespace ptzmr::render
