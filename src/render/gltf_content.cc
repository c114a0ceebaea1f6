#include "ptzmr/render/gltf_content.h"

#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/util/error.h"

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <tiny_gltf.h>

namespace ptzmr::render {

std::size_t GltfContent::TriangleCount() const {
  std::size_t n = 0;
  for (const GltfMesh& mesh : meshes)
    n += mesh.indices.size() / 3;
  return n;
}

void ContentPlacement::Check() const {
  Require(position_in_mount_m.allFinite(), "content position must be finite");
  Require(std::isfinite(pan_deg), "content pan must be finite");
  Require(std::isfinite(scale) && scale > 0.0, "content scale must be positive");
}

Eigen::Matrix4d ContentPlacement::MountFromContent() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = scale * RotationY(DegToRad(pan_deg));
  m.topRightCorner<3, 1>() = position_in_mount_m;
  return m;
}

namespace {

// p_content = diag(1, −1, −1) · p_gltf (see the header).
const Eigen::Matrix4d& ContentFromGltf() {
  static const Eigen::Matrix4d m = Eigen::Vector4d(1.0, -1.0, -1.0, 1.0).asDiagonal();
  return m;
}

Eigen::Matrix4d NodeTransform(const tinygltf::Node& node) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  if (node.matrix.size() == 16) {
    for (int i = 0; i < 16; ++i)
      m(i % 4, i / 4) = node.matrix[static_cast<std::size_t>(i)]; // column-major
    return m;
  }
  Eigen::Matrix4d t = Eigen::Matrix4d::Identity(), r = Eigen::Matrix4d::Identity(),
                  s = Eigen::Matrix4d::Identity();
  if (node.translation.size() == 3)
    t.topRightCorner<3, 1>() = Eigen::Vector3d(node.translation[0], node.translation[1], node.translation[2]);
  if (node.rotation.size() == 4) { // glTF quaternions are (x, y, z, w)
    const Eigen::Quaterniond q(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);
    r.topLeftCorner<3, 3>() = q.normalized().toRotationMatrix();
  }
  if (node.scale.size() == 3)
    s.diagonal().head<3>() = Eigen::Vector3d(node.scale[0], node.scale[1], node.scale[2]);
  return t * r * s;
}

// Reads accessor element i component c as a double (normalized integers mapped to [0, 1] / [−1, 1]).
class AccessorReader {
public:
  AccessorReader(const tinygltf::Model& model, int index, const std::string& file, const char* what) {
    Require(index >= 0 && index < static_cast<int>(model.accessors.size()),
            file + ": " + what + " refers to a missing accessor");
    accessor_ = &model.accessors[static_cast<std::size_t>(index)];
    Require(!accessor_->sparse.isSparse, file + ": sparse accessors are not supported");
    Require(accessor_->bufferView >= 0 && accessor_->bufferView < static_cast<int>(model.bufferViews.size()),
            file + ": accessor without a buffer view");
    const tinygltf::BufferView& view = model.bufferViews[static_cast<std::size_t>(accessor_->bufferView)];
    Require(view.buffer >= 0 && view.buffer < static_cast<int>(model.buffers.size()),
            file + ": buffer view without a buffer");
    const std::vector<unsigned char>& buffer = model.buffers[static_cast<std::size_t>(view.buffer)].data;
    components_ = tinygltf::GetNumComponentsInType(static_cast<std::uint32_t>(accessor_->type));
    component_size_ = tinygltf::GetComponentSizeInBytes(static_cast<std::uint32_t>(accessor_->componentType));
    Require(components_ > 0 && component_size_ > 0, file + ": accessor of unknown type");
    stride_ = accessor_->ByteStride(view);
    Require(stride_ > 0, file + ": bad accessor stride");
    const std::size_t start = view.byteOffset + accessor_->byteOffset;
    const std::size_t needed = accessor_->count == 0
                                   ? 0
                                   : start + (accessor_->count - 1) * static_cast<std::size_t>(stride_) +
                                         static_cast<std::size_t>(components_ * component_size_);
    Require(needed <= buffer.size() && view.byteOffset + view.byteLength <= buffer.size(),
            file + ": " + what + " reads past the end of its buffer");
    data_ = buffer.data() + start;
  }
  std::size_t count() const { return accessor_->count; }
  int components() const { return components_; }
  double Get(std::size_t i, int c) const {
    const unsigned char* p =
        data_ + i * static_cast<std::size_t>(stride_) + static_cast<std::size_t>(c * component_size_);
    const bool norm = accessor_->normalized;
    switch (accessor_->componentType) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return Load<float>(p);
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return Load<std::uint8_t>(p) / (norm ? 255.0 : 1.0);
    case TINYGLTF_COMPONENT_TYPE_BYTE:
      return norm ? std::max(Load<std::int8_t>(p) / 127.0, -1.0) : Load<std::int8_t>(p);
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return Load<std::uint16_t>(p) / (norm ? 65535.0 : 1.0);
    case TINYGLTF_COMPONENT_TYPE_SHORT:
      return norm ? std::max(Load<std::int16_t>(p) / 32767.0, -1.0) : Load<std::int16_t>(p);
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
      return Load<std::uint32_t>(p);
    default:
      return 0.0;
    }
  }

private:
  template <typename T> static double Load(const unsigned char* p) {
    T value;
    std::memcpy(&value, p, sizeof(T));
    return static_cast<double>(value);
  }
  const tinygltf::Accessor* accessor_ = nullptr;
  const unsigned char* data_ = nullptr;
  int components_ = 0, component_size_ = 0, stride_ = 0;
};

void AddPrimitive(const tinygltf::Model& model, const tinygltf::Primitive& primitive,
                  const Eigen::Matrix4d& content_from_mesh, const std::string& name, const std::string& file,
                  GltfContent* out) {
  const auto position = primitive.attributes.find("POSITION");
  Require(position != primitive.attributes.end(),
          file + ": primitive of mesh '" + name + "' has no POSITION");
  const AccessorReader positions(model, position->second, file, "POSITION");
  Require(positions.components() == 3, file + ": POSITION must be VEC3");
  GltfMesh mesh;
  mesh.name = name;
  mesh.material = primitive.material;
  const Eigen::Matrix3d linear = content_from_mesh.topLeftCorner<3, 3>();
  const Eigen::Matrix3d normal_matrix = linear.inverse().transpose();
  for (std::size_t i = 0; i < positions.count(); ++i) {
    const Eigen::Vector4d p(positions.Get(i, 0), positions.Get(i, 1), positions.Get(i, 2), 1.0);
    mesh.positions.push_back((content_from_mesh * p).head<3>().cast<float>());
  }
  const std::size_t n = mesh.positions.size();
  if (primitive.indices >= 0) {
    const AccessorReader indices(model, primitive.indices, file, "indices");
    for (std::size_t i = 0; i < indices.count(); ++i) {
      const double index = indices.Get(i, 0);
      Require(index >= 0.0 && index < static_cast<double>(n),
              file + ": mesh '" + name + "' has an index out of range");
      mesh.indices.push_back(static_cast<std::uint32_t>(index));
    }
  } else {
    for (std::size_t i = 0; i < n; ++i)
      mesh.indices.push_back(static_cast<std::uint32_t>(i));
  }
  mesh.indices.resize(mesh.indices.size() / 3 * 3);
  const auto normal = primitive.attributes.find("NORMAL");
  if (normal != primitive.attributes.end()) {
    const AccessorReader normals(model, normal->second, file, "NORMAL");
    Require(normals.components() == 3 && normals.count() == n,
            file + ": NORMAL must be VEC3, one per vertex");
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d v(normals.Get(i, 0), normals.Get(i, 1), normals.Get(i, 2));
      mesh.normals.push_back((normal_matrix * v).normalized().cast<float>());
    }
  } else {
    // Flat-ish normals: each vertex takes the last face it belongs to (files without normals are rare).
    mesh.normals.assign(n, Eigen::Vector3f::UnitZ());
    for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
      const Eigen::Vector3f& a = mesh.positions[mesh.indices[t]];
      const Eigen::Vector3f face =
          (mesh.positions[mesh.indices[t + 1]] - a).cross(mesh.positions[mesh.indices[t + 2]] - a);
      for (int k = 0; k < 3; ++k)
        mesh.normals[mesh.indices[t + static_cast<std::size_t>(k)]] = face.normalized();
    }
  }
  const auto uv = primitive.attributes.find("TEXCOORD_0");
  if (uv != primitive.attributes.end()) {
    const AccessorReader uvs(model, uv->second, file, "TEXCOORD_0");
    Require(uvs.components() == 2 && uvs.count() == n, file + ": TEXCOORD_0 must be VEC2, one per vertex");
    for (std::size_t i = 0; i < n; ++i)
      mesh.uvs.emplace_back(static_cast<float>(uvs.Get(i, 0)), static_cast<float>(uvs.Get(i, 1)));
  } else {
    mesh.uvs.assign(n, Eigen::Vector2f::Zero());
  }
  out->meshes.push_back(std::move(mesh));
}

void AddNode(const tinygltf::Model& model, int index, const Eigen::Matrix4d& parent, int depth,
             const std::string& file, GltfContent* out) {
  Require(index >= 0 && index < static_cast<int>(model.nodes.size()),
          file + ": scene refers to a missing node");
  Require(depth < 64, file + ": node hierarchy deeper than 64 (a cycle?)");
  const tinygltf::Node& node = model.nodes[static_cast<std::size_t>(index)];
  const Eigen::Matrix4d transform = parent * NodeTransform(node);
  if (node.mesh >= 0) {
    Require(node.mesh < static_cast<int>(model.meshes.size()), file + ": node refers to a missing mesh");
    const tinygltf::Mesh& mesh = model.meshes[static_cast<std::size_t>(node.mesh)];
    for (const tinygltf::Primitive& primitive : mesh.primitives) {
      if (primitive.mode != TINYGLTF_MODE_TRIANGLES && primitive.mode != -1)
        continue; // points, lines: not drawn
      AddPrimitive(model, primitive, ContentFromGltf() * transform, mesh.name, file, out);
    }
  }
  for (int child : node.children)
    AddNode(model, child, transform, depth + 1, file, out);
}

cv::Mat ImageToBgra(const tinygltf::Image& image, const std::string& file) {
  Require(!image.image.empty() && image.width > 0 && image.height > 0,
          file + ": image '" + (image.uri.empty() ? image.name : image.uri) +
              "' is missing or cannot be decoded");
  Require(image.bits == 8, file + ": only 8-bit images are supported");
  const int type = CV_8UC(image.component);
  const cv::Mat raw(image.height, image.width, type, const_cast<unsigned char*>(image.image.data()));
  cv::Mat bgra;
  switch (image.component) {
  case 1:
    cv::cvtColor(raw, bgra, cv::COLOR_GRAY2BGRA);
    break;
  case 2: {
    std::vector<cv::Mat> ga;
    cv::split(raw, ga);
    cv::merge(std::vector<cv::Mat>{ga[0], ga[0], ga[0], ga[1]}, bgra);
    break;
  }
  case 3:
    cv::cvtColor(raw, bgra, cv::COLOR_RGB2BGRA);
    break;
  case 4:
    cv::cvtColor(raw, bgra, cv::COLOR_RGBA2BGRA);
    break;
  default:
    throw Error(file + ": image with " + std::to_string(image.component) + " channels");
  }
  return bgra;
}

} // namespace

GltfContent LoadGltf(const std::filesystem::path& path) {
  const std::string file = path.string();
  Require(std::filesystem::is_regular_file(path), file + ": no such glTF file");
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string error, warning;
  const std::string ext = path.extension().string();
  bool ok = false;
  if (ext == ".glb" || ext == ".GLB") {
    ok = loader.LoadBinaryFromFile(&model, &error, &warning, file);
  } else {
    ok = loader.LoadASCIIFromFile(&model, &error, &warning, file);
  }
  const auto one_line = [](std::string text) {
    for (char& c : text) {
      if (c == '\n' || c == '\r')
        c = ' ';
    }
    while (!text.empty() && text.back() == ' ')
      text.pop_back();
    return text;
  };
  if (!ok)
    throw Error(file + ": cannot load glTF: " + one_line(error.empty() ? warning : error));

  GltfContent content;
  for (const tinygltf::Material& m : model.materials) {
    GltfMaterial material;
    material.name = m.name;
    const auto& factor = m.pbrMetallicRoughness.baseColorFactor;
    if (factor.size() == 4)
      material.base_color = Eigen::Vector4d(factor[0], factor[1], factor[2], factor[3]).cast<float>();
    const int texture = m.pbrMetallicRoughness.baseColorTexture.index;
    if (texture >= 0) {
      Require(texture < static_cast<int>(model.textures.size()),
              file + ": material '" + m.name + "' refers to a missing texture");
      material.image = model.textures[static_cast<std::size_t>(texture)].source;
      Require(material.image >= 0 && material.image < static_cast<int>(model.images.size()),
              file + ": texture refers to a missing image");
    }
    material.unlit = m.extensions.count("KHR_materials_unlit") > 0;
    material.double_sided = m.doubleSided;
    if (m.alphaMode == "MASK")
      material.alpha_cutoff = static_cast<float>(m.alphaCutoff);
    content.materials.push_back(material);
  }
  for (const tinygltf::Image& image : model.images)
    content.images.push_back(ImageToBgra(image, file));
  const int scene = model.defaultScene >= 0 ? model.defaultScene : 0;
  if (!model.scenes.empty()) {
    Require(scene < static_cast<int>(model.scenes.size()), file + ": default scene does not exist");
    for (int node : model.scenes[static_cast<std::size_t>(scene)].nodes) {
      AddNode(model, node, Eigen::Matrix4d::Identity(), 0, file, &content);
    }
  } else {
    for (std::size_t i = 0; i < model.nodes.size(); ++i)
      AddNode(model, static_cast<int>(i), Eigen::Matrix4d::Identity(), 0, file, &content);
  }
  for (const GltfMesh& mesh : content.meshes) {
    Require(mesh.material < static_cast<int>(content.materials.size()),
            file + ": mesh '" + mesh.name + "' refers to a missing material");
  }
  Require(!content.meshes.empty(), file + ": no triangle meshes in the scene");
  return content;
}

} // namespace ptzmr::render
