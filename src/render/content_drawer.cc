#include "content_drawer.h"

#include <Eigen/LU>

namespace ptzmr::render::internal {

namespace {

template <typename T> GLuint Upload(const GlApi& gl, GLenum target, const std::vector<T>& data) {
  GLuint buffer = 0;
  gl.GenBuffers(1, &buffer);
  gl.BindBuffer(target, buffer);
  gl.BufferData(target, static_cast<GLsizeiptr>(data.size() * sizeof(T)), data.data(), GL_STATIC_DRAW);
  return buffer;
}

GLuint UploadTexture(const GlApi& gl, const cv::Mat& bgra) {
  GLuint texture = 0;
  gl.GenTextures(1, &texture);
  gl.BindTexture(GL_TEXTURE_2D, texture);
  gl.PixelStorei(GL_UNPACK_ALIGNMENT, 1);
  const cv::Mat image = bgra.isContinuous() ? bgra : bgra.clone();
  gl.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, image.cols, image.rows, 0, GL_BGRA, GL_UNSIGNED_BYTE, image.data);
  gl.GenerateMipmap(GL_TEXTURE_2D);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT);
  return texture;
}

} // namespace

ContentDrawer::ContentDrawer(const GlApi& gl)
    : gl_(gl), program_(gl, "content.vert.glsl", "", "content.frag.glsl") {}

ContentDrawer::~ContentDrawer() {
  Clear();
}

void ContentDrawer::Add(const PlacedContent& placed) {
  placed.placement.Check();
  Item item;
  item.mount_from_content = placed.placement.MountFromContent();
  item.materials = placed.content.materials;
  for (const cv::Mat& image : placed.content.images)
    item.textures.push_back(UploadTexture(gl_, image));
  for (const GltfMesh& mesh : placed.content.meshes) {
    GpuMesh gpu;
    gl_.GenVertexArrays(1, &gpu.vao);
    gl_.BindVertexArray(gpu.vao);
    gpu.buffers[0] = Upload(gl_, GL_ARRAY_BUFFER, mesh.positions);
    gl_.VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 0, nullptr);
    gl_.EnableVertexAttribArray(0);
    gpu.buffers[1] = Upload(gl_, GL_ARRAY_BUFFER, mesh.normals);
    gl_.VertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 0, nullptr);
    gl_.EnableVertexAttribArray(1);
    gpu.buffers[2] = Upload(gl_, GL_ARRAY_BUFFER, mesh.uvs);
    gl_.VertexAttribPointer(2, 2, GL_FLOAT, GL_FALSE, 0, nullptr);
    gl_.EnableVertexAttribArray(2);
    gpu.buffers[3] = Upload(gl_, GL_ELEMENT_ARRAY_BUFFER, mesh.indices);
    gpu.index_count = static_cast<GLsizei>(mesh.indices.size());
    gpu.material = mesh.material;
    gl_.BindVertexArray(0);
    item.meshes.push_back(gpu);
  }
  gl_.CheckError("uploading glTF content");
  items_.push_back(std::move(item));
}

void ContentDrawer::Release(Item& item) {
  for (GpuMesh& mesh : item.meshes) {
    gl_.DeleteBuffers(4, mesh.buffers);
    gl_.DeleteVertexArrays(1, &mesh.vao);
  }
  if (!item.textures.empty())
    gl_.DeleteTextures(static_cast<GLsizei>(item.textures.size()), item.textures.data());
  item.meshes.clear();
  item.textures.clear();
}

void ContentDrawer::Clear() {
  for (Item& item : items_)
    Release(item);
  items_.clear();
}

void ContentDrawer::Draw(const ViewCamera& view, const Eigen::Vector3f& light_in_mount) {
  program_.Use();
  program_.Set("u_clip_from_mount", view.ClipFromMount());
  program_.Set("u_eye_in_mount", Eigen::Vector3f(view.eye_in_mount.cast<float>()));
  program_.Set("u_light_in_mount", light_in_mount);
  program_.Set("u_texture", 0);
  gl_.ActiveTexture(GL_TEXTURE0);
  for (const Item& item : items_) {
    program_.Set("u_mount_from_content", Eigen::Matrix4f(item.mount_from_content.cast<float>()));
    // Normals transform by the inverse transpose (placement scales uniformly, but stay general).
    const Eigen::Matrix3d normal = item.mount_from_content.topLeftCorner<3, 3>().inverse().transpose();
    program_.Set("u_normal_mount_from_content", Eigen::Matrix3f(normal.cast<float>()));
    for (const GpuMesh& mesh : item.meshes) {
      GltfMaterial material;
      if (mesh.material >= 0 && mesh.material < static_cast<int>(item.materials.size())) {
        material = item.materials[static_cast<std::size_t>(mesh.material)];
      }
      const bool textured = material.image >= 0 && material.image < static_cast<int>(item.textures.size());
      program_.Set("u_base_color", material.base_color);
      program_.Set("u_has_texture", textured ? 1 : 0);
      program_.Set("u_unlit", material.unlit ? 1 : 0);
      program_.Set("u_alpha_cutoff", material.alpha_cutoff);
      if (textured)
        gl_.BindTexture(GL_TEXTURE_2D, item.textures[static_cast<std::size_t>(material.image)]);
      gl_.BindVertexArray(mesh.vao);
      gl_.DrawElements(GL_TRIANGLES, mesh.index_count, GL_UNSIGNED_INT, nullptr);
    }
  }
  gl_.BindVertexArray(0);
}

} // namespace ptzmr::render::internal
