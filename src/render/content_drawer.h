// GPU side of glTF content: vertex arrays and textures per mesh, drawn with the content shaders.
#pragma once

#include "gl_api.h"
#include "gl_program.h"
#include "ptzmr/render/gltf_content.h"
#include "ptzmr/render/view_camera.h"

#include <memory>
#include <vector>

namespace ptzmr::render::internal {

class ContentDrawer {
public:
  explicit ContentDrawer(const GlApi& gl);
  ~ContentDrawer();
  ContentDrawer(const ContentDrawer&) = delete;
  ContentDrawer& operator=(const ContentDrawer&) = delete;

  void Add(const PlacedContent& content);
  void Clear();
  bool empty() const { return items_.empty(); }
  void Draw(const ViewCamera& view, const Eigen::Vector3f& light_in_mount);

private:
  struct GpuMesh {
    GLuint vao = 0;
    GLuint buffers[4] = {0, 0, 0, 0}; // positions, normals, uvs, indices
    GLsizei index_count = 0;
    int material = -1;
  };
  struct Item {
    std::vector<GpuMesh> meshes;
    std::vector<GltfMaterial> materials;
    std::vector<GLuint> textures;
    Eigen::Matrix4d mount_from_content;
  };
  void Release(Item& item);

  const GlApi& gl_;
  GlProgram program_;
  std::vector<Item> items_;
};

} // namespace ptzmr::render::internal
