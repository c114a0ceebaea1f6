#include "ptzmr/render/gltf_export.h"

#include "ptzmr/io/atomic_file.h"
#include "ptzmr/util/error.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace ptzmr::render {

void GltfExportOptions::Check() const {
  sphere.Check();
  Require(max_texture_width >= 16, "maximum texture width must be at least 16");
  Require(jpeg_quality >= 1 && jpeg_quality <= 100, "JPEG quality must be in [1, 100]");
}

namespace {

using nlohmann::json;

constexpr int kArrayBuffer = 34962;
constexpr int kElementArrayBuffer = 34963;
constexpr int kFloat = 5126;
constexpr int kUnsignedInt = 5125;

// Collects the binary chunk and the JSON arrays that index into it.
class GlbBuilder {
public:
  GlbBuilder() {
    doc_["asset"] = {{"version", "2.0"}, {"generator", "ptzmr export-gltf"}};
    for (const char* key : {"buffers", "bufferViews", "accessors", "meshes", "nodes", "materials", "textures",
                            "images", "samplers"}) {
      doc_[key] = json::array();
    }
    // Repeat in pan (u), clamp at the poles (v); trilinear.
    doc_["samplers"].push_back(
        {{"magFilter", 9729}, {"minFilter", 9987}, {"wrapS", 10497}, {"wrapT", 33071}});
  }

  int AddView(const void* data, std::size_t bytes, int target) {
    while (bin_.size() % 4 != 0)
      bin_.push_back(0);
    json view = {{"buffer", 0}, {"byteOffset", bin_.size()}, {"byteLength", bytes}};
    if (target != 0)
      view["target"] = target;
    const auto* p = static_cast<const std::uint8_t*>(data);
    bin_.insert(bin_.end(), p, p + bytes);
    doc_["bufferViews"].push_back(view);
    return static_cast<int>(doc_["bufferViews"].size()) - 1;
  }

  template <typename Vec> int AddVectors(const std::vector<Vec>& values, const char* type, bool bounds) {
    const int view = AddView(values.data(), values.size() * sizeof(Vec), kArrayBuffer);
    json accessor = {
        {"bufferView", view}, {"componentType", kFloat}, {"count", values.size()}, {"type", type}};
    if (bounds && !values.empty()) {
      Vec lo = values.front(), hi = values.front();
      for (const Vec& v : values) {
        lo = lo.cwiseMin(v);
        hi = hi.cwiseMax(v);
      }
      accessor["min"] = std::vector<float>(lo.data(), lo.data() + lo.size());
      accessor["max"] = std::vector<float>(hi.data(), hi.data() + hi.size());
    }
    doc_["accessors"].push_back(accessor);
    return static_cast<int>(doc_["accessors"].size()) - 1;
  }

  int AddIndices(const std::vector<std::uint32_t>& indices) {
    const int view = AddView(indices.data(), indices.size() * sizeof(std::uint32_t), kElementArrayBuffer);
    doc_["accessors"].push_back({{"bufferView", view},
                                 {"componentType", kUnsignedInt},
                                 {"count", indices.size()},
                                 {"type", "SCALAR"}});
    return static_cast<int>(doc_["accessors"].size()) - 1;
  }

  // An image (encoded bytes) with its texture; returns the texture index.
  int AddTexture(const std::vector<std::uint8_t>& encoded, const char* mime) {
    const int view = AddView(encoded.data(), encoded.size(), 0);
    doc_["images"].push_back({{"bufferView", view}, {"mimeType", mime}});
    doc_["textures"].push_back({{"sampler", 0}, {"source", static_cast<int>(doc_["images"].size()) - 1}});
    return static_cast<int>(doc_["textures"].size()) - 1;
  }

  int AddMaterial(json material) {
    doc_["materials"].push_back(std::move(material));
    return static_cast<int>(doc_["materials"].size()) - 1;
  }

  void AddMeshNode(const std::string& name, json attributes, int indices, int material) {
    doc_["meshes"].push_back(
        {{"name", name},
         {"primitives",
          json::array(
              {{{"attributes", attributes}, {"indices", indices}, {"material", material}, {"mode", 4}}})}});
    doc_["nodes"].push_back({{"name", name}, {"mesh", static_cast<int>(doc_["meshes"].size()) - 1}});
  }

  void UseUnlit() { unlit_ = true; }

  std::vector<std::uint8_t> Finish() {
    while (bin_.size() % 4 != 0)
      bin_.push_back(0);
    doc_["buffers"].push_back({{"byteLength", bin_.size()}});
    json nodes = json::array();
    for (std::size_t i = 0; i < doc_["nodes"].size(); ++i)
      nodes.push_back(i);
    doc_["scenes"] = json::array({{{"nodes", nodes}}});
    doc_["scene"] = 0;
    if (unlit_)
      doc_["extensionsUsed"] = {"KHR_materials_unlit"};
    for (const char* key : {"textures", "images", "samplers"}) {
      if (doc_[key].empty() || (std::strcmp(key, "samplers") == 0 && doc_["textures"].empty()))
        doc_.erase(key);
    }
    std::string text = doc_.dump();
    while (text.size() % 4 != 0)
      text.push_back(' '); // JSON chunk padded with spaces
    std::vector<std::uint8_t> out;
    const auto put32 = [&out](std::uint32_t v) {
      for (int i = 0; i < 4; ++i)
        out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
    };
    const auto total = static_cast<std::uint32_t>(12 + 8 + text.size() + 8 + bin_.size());
    put32(0x46546C67u); // "glTF"
    put32(2u);
    put32(total);
    put32(static_cast<std::uint32_t>(text.size()));
    put32(0x4E4F534Au); // "JSON"
    out.insert(out.end(), text.begin(), text.end());
    put32(static_cast<std::uint32_t>(bin_.size()));
    put32(0x004E4942u); // "BIN\0"
    out.insert(out.end(), bin_.begin(), bin_.end());
    return out;
  }

private:
  json doc_;
  std::vector<std::uint8_t> bin_;
  bool unlit_ = false;
};

Eigen::Vector3f GltfFromMount(const Eigen::Vector3d& p) {
  return Eigen::Vector3d(p.x(), -p.y(), -p.z()).cast<float>();
}

void AddSphere(const cv::Mat& panorama, const GltfExportOptions& options, GlbBuilder* glb) {
  Require(!panorama.empty(), "panorama is empty");
  Require(panorama.depth() == CV_8U && (panorama.channels() == 3 || panorama.channels() == 4),
          "panorama must be 8-bit BGR or BGRA");
  Require(panorama.cols == 2 * panorama.rows, "panorama must be equirectangular with width = 2 x height");
  cv::Mat texture = panorama;
  if (texture.cols > options.max_texture_width) {
    cv::resize(panorama, texture, cv::Size(options.max_texture_width, options.max_texture_width / 2), 0, 0,
               cv::INTER_AREA);
  }
  bool transparent = false;
  if (texture.channels() == 4) {
    double min_alpha = 255.0;
    cv::Mat alpha;
    cv::extractChannel(texture, alpha, 3);
    cv::minMaxLoc(alpha, &min_alpha);
    transparent = min_alpha < 255.0;
  }
  std::vector<std::uint8_t> encoded;
  if (transparent) {
    Require(cv::imencode(".png", texture, encoded), "cannot encode the panorama as PNG");
  } else {
    cv::Mat bgr = texture;
    if (texture.channels() == 4)
      cv::cvtColor(texture, bgr, cv::COLOR_BGRA2BGR);
    Require(cv::imencode(".jpg", bgr, encoded, {cv::IMWRITE_JPEG_QUALITY, options.jpeg_quality}),
            "cannot encode the panorama as JPEG");
  }
  const SphereMesh mesh = MakeSphereMesh(options.sphere);
  std::vector<Eigen::Vector3f> positions;
  positions.reserve(mesh.positions_in_mount.size());
  for (const Eigen::Vector3f& p : mesh.positions_in_mount)
    positions.push_back(GltfFromMount(p.cast<double>()));
  const int texture_index = glb->AddTexture(encoded, transparent ? "image/png" : "image/jpeg");
  json material = {
      {"name", "panorama"},
      {"pbrMetallicRoughness",
       {{"baseColorTexture", {{"index", texture_index}}}, {"metallicFactor", 0.0}, {"roughnessFactor", 1.0}}},
      {"doubleSided", true},
      {"extensions", {{"KHR_materials_unlit", json::object()}}}};
  if (transparent) {
    material["alphaMode"] = "MASK";
    material["alphaCutoff"] = 0.5;
  }
  glb->UseUnlit();
  const int material_index = glb->AddMaterial(material);
  json attributes = {{"POSITION", glb->AddVectors(positions, "VEC3", true)},
                     {"TEXCOORD_0", glb->AddVectors(mesh.uvs, "VEC2", false)}};
  glb->AddMeshNode(options.sphere.full_sphere ? "panorama sphere" : "panorama half-sphere", attributes,
                   glb->AddIndices(mesh.indices), material_index);
}

void AddContent(const PlacedContent& placed, GlbBuilder* glb) {
  placed.placement.Check();
  const GltfContent& content = placed.content;
  std::vector<int> textures;
  for (const cv::Mat& image : content.images) {
    std::vector<std::uint8_t> encoded;
    Require(cv::imencode(".png", image, encoded), "cannot encode a content texture as PNG");
    textures.push_back(glb->AddTexture(encoded, "image/png"));
  }
  std::vector<int> materials;
  for (const GltfMaterial& m : content.materials) {
    json pbr = {{"baseColorFactor", {m.base_color[0], m.base_color[1], m.base_color[2], m.base_color[3]}},
                {"metallicFactor", 0.0}};
    if (m.image >= 0 && m.image < static_cast<int>(textures.size())) {
      pbr["baseColorTexture"] = {{"index", textures[static_cast<std::size_t>(m.image)]}};
    }
    json material = {{"name", m.name.empty() ? "content" : m.name},
                     {"pbrMetallicRoughness", pbr},
                     {"doubleSided", m.double_sided}};
    if (m.unlit) {
      material["extensions"] = {{"KHR_materials_unlit", json::object()}};
      glb->UseUnlit();
    }
    if (m.alpha_cutoff >= 0.0f) {
      material["alphaMode"] = "MASK";
      material["alphaCutoff"] = m.alpha_cutoff;
    }
    materials.push_back(glb->AddMaterial(material));
  }
  int default_material = -1;
  const Eigen::Matrix4d mount_from_content = placed.placement.MountFromContent();
  const Eigen::Matrix3d normal_matrix = mount_from_content.topLeftCorner<3, 3>().inverse().transpose();
  for (const GltfMesh& mesh : content.meshes) {
    int material = mesh.material >= 0 ? materials[static_cast<std::size_t>(mesh.material)] : -1;
    if (material < 0) {
      if (default_material < 0)
        default_material = glb->AddMaterial({{"name", "default"}});
      material = default_material;
    }
    std::vector<Eigen::Vector3f> positions, normals;
    for (const Eigen::Vector3f& p : mesh.positions) {
      positions.push_back(GltfFromMount((mount_from_content * p.cast<double>().homogeneous()).head<3>()));
    }
    for (const Eigen::Vector3f& n : mesh.normals)
      normals.push_back(GltfFromMount((normal_matrix * n.cast<double>()).normalized()));
    json attributes = {{"POSITION", glb->AddVectors(positions, "VEC3", true)},
                       {"NORMAL", glb->AddVectors(normals, "VEC3", false)},
                       {"TEXCOORD_0", glb->AddVectors(mesh.uvs, "VEC2", false)}};
    glb->AddMeshNode(mesh.name.empty() ? "content" : mesh.name, attributes, glb->AddIndices(mesh.indices),
                     material);
  }
}

} // namespace

std::vector<std::uint8_t> EncodeGlb(const cv::Mat& panorama, const std::vector<PlacedContent>& content,
                                    const GltfExportOptions& options) {
  options.Check();
  GlbBuilder glb;
  AddSphere(panorama, options, &glb);
  for (const PlacedContent& placed : content)
    AddContent(placed, &glb);
  return glb.Finish();
}

void ExportGlb(const std::filesystem::path& path, const cv::Mat& panorama,
               const std::vector<PlacedContent>& content, const GltfExportOptions& options) {
  const std::vector<std::uint8_t> bytes = EncodeGlb(panorama, content, options);
  AtomicWrite(path, [&bytes](const std::filesystem::path& temp) {
    std::ofstream out(temp, std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    Require(static_cast<bool>(out), "cannot write " + temp.string());
  });
}

} // namespace ptzmr::render
