// glTF content and export: a hand-made .gltf (external buffer and texture) loads, lands where the
// mount frame says with the right side up, and survives export → load; exported .glb files pass the
// Khronos validator; broken files give clear errors.
#include "ptzmr/geometry/angles.h"
#include "ptzmr/render/gltf_content.h"
#include "ptzmr/render/gltf_export.h"
#include "ptzmr/render/scene_renderer.h"
#include "ptzmr/util/error.h"
#include "render_test_util.h"

#include <fstream>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

namespace ptzmr::render {
namespace {

using nlohmann::json;
using testing::Bgr;
using testing::SharedOffscreenContext;

// A 1 m × 1 m quad in glTF's xy plane facing +Z, textured with a 2 × 2 image: top-left red,
// top-right green, bottom-left blue, bottom-right white (uv (0, 0) = top-left of the image).
std::filesystem::path WriteQuadGltf(const std::filesystem::path& dir, bool with_image = true,
                                    bool with_bin = true) {
  const float positions[] = {-0.5f, 0.5f, 0.0f, 0.5f, 0.5f, 0.0f, 0.5f, -0.5f, 0.0f, -0.5f, -0.5f, 0.0f};
  const float normals[] = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
  const float uvs[] = {0, 0, 1, 0, 1, 1, 0, 1};
  const std::uint16_t indices[] = {0, 3, 2, 0, 2, 1};
  if (with_bin) {
    std::ofstream bin(dir / "quad.bin", std::ios::binary);
    bin.write(reinterpret_cast<const char*>(positions), sizeof(positions));
    bin.write(reinterpret_cast<const char*>(normals), sizeof(normals));
    bin.write(reinterpret_cast<const char*>(uvs), sizeof(uvs));
    bin.write(reinterpret_cast<const char*>(indices), sizeof(indices));
  }
  if (with_image) {
    cv::Mat texture(2, 2, CV_8UC3);
    texture.at<cv::Vec3b>(0, 0) = {0, 0, 255};
    texture.at<cv::Vec3b>(0, 1) = {0, 255, 0};
    texture.at<cv::Vec3b>(1, 0) = {255, 0, 0};
    texture.at<cv::Vec3b>(1, 1) = {255, 255, 255};
    cv::imwrite((dir / "quad.png").string(), texture);
  }
  const std::size_t total = sizeof(positions) + sizeof(normals) + sizeof(uvs) + sizeof(indices);
  const json doc = {{"asset", {{"version", "2.0"}}},
                    {"scene", 0},
                    {"scenes", {{{"nodes", {0}}}}},
                    {"nodes", {{{"mesh", 0}, {"translation", {0.0, 0.0, 0.0}}}}},
                    {"meshes",
                     {{{"name", "quad"},
                       {"primitives",
                        {{{"attributes", {{"POSITION", 0}, {"NORMAL", 1}, {"TEXCOORD_0", 2}}},
                          {"indices", 3},
                          {"material", 0}}}}}}},
                    {"materials",
                     {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}},
                       {"extensions", {{"KHR_materials_unlit", json::object()}}}}}},
                    {"extensionsUsed", {"KHR_materials_unlit"}},
                    {"textures", {{{"source", 0}, {"sampler", 0}}}},
                    {"samplers", {{{"magFilter", 9728}, {"minFilter", 9728}}}},
                    {"images", {{{"uri", "quad.png"}}}},
                    {"buffers", {{{"uri", "quad.bin"}, {"byteLength", total}}}},
                    {"bufferViews",
                     {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 48}},
                      {{"buffer", 0}, {"byteOffset", 48}, {"byteLength", 48}},
                      {{"buffer", 0}, {"byteOffset", 96}, {"byteLength", 32}},
                      {{"buffer", 0}, {"byteOffset", 128}, {"byteLength", 12}}}},
                    {"accessors",
                     {{{"bufferView", 0},
                       {"componentType", 5126},
                       {"count", 4},
                       {"type", "VEC3"},
                       {"min", {-0.5, -0.5, 0}},
                       {"max", {0.5, 0.5, 0}}},
                      {{"bufferView", 1}, {"componentType", 5126}, {"count", 4}, {"type", "VEC3"}},
                      {{"bufferView", 2}, {"componentType", 5126}, {"count", 4}, {"type", "VEC2"}},
                      {{"bufferView", 3}, {"componentType", 5123}, {"count", 6}, {"type", "SCALAR"}}}}};
  const std::filesystem::path path = dir / "quad.gltf";
  std::ofstream(path) << doc.dump(2);
  return path;
}

// Runs the validator; returns its exit status (0 = no errors) and puts its output in *report.
int Validate(const std::filesystem::path& file, std::string* report) {
  const std::string modules = PTZMR_NPM_DIR;
  if (!std::filesystem::exists(std::filesystem::path(modules) / "gltf-validator")) {
    *report =
        "gltf-validator is not installed in " + modules + " (run scripts/setup, which runs npm install)";
    return -1;
  }
  const std::string out = file.string() + ".report";
  const std::string command = "node '" + std::string(PTZMR_RENDER_TEST_DIR) + "/validate_gltf.js' '" +
                              modules + "' '" + file.string() + "' > '" + out + "' 2>&1";
  const int status = std::system(command.c_str());
  report->clear();
  if (FILE* f = std::fopen(out.c_str(), "r")) {
    char buffer[4096];
    std::size_t n = 0;
    while ((n = std::fread(buffer, 1, sizeof(buffer), f)) > 0)
      report->append(buffer, n);
    std::fclose(f);
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(Gltf, QuadLoadsAndLandsInTheMountFrame) {
  ptzmr::testing::TempDir dir;
  const GltfContent content = LoadGltf(WriteQuadGltf(dir.path()));
  ASSERT_EQ(content.meshes.size(), 1u);
  EXPECT_EQ(content.TriangleCount(), 2u);
  ASSERT_EQ(content.images.size(), 1u);
  EXPECT_TRUE(content.materials[0].unlit);
  // glTF +Y (up) is mount −Y.
  EXPECT_FLOAT_EQ(content.meshes[0].positions[0].y(), -0.5f);

  SceneRenderer renderer(SharedOffscreenContext());
  PlacedContent placed{content, {}};
  placed.placement.position_in_mount_m = Eigen::Vector3d(0.0, 0.0, 5.0); // 5 m straight ahead
  renderer.AddContent(placed);
  const CameraIntrinsics intrinsics = CameraIntrinsics::Centered(161, 121); // centre pixel (80, 60)
  const cv::Mat image =
      renderer.Render(CameraView(PtzPose::FromDegrees(0, 0, 200), intrinsics, 1.0, {161, 121}, 50.0));
  // The quad spans f · 0.5 / 5 = 20 px each side of the centre; quadrant centres at ±10 px.
  EXPECT_EQ(image.at<cv::Vec4b>(50, 70), cv::Vec4b(0, 0, 255, 255));     // top-left red
  EXPECT_EQ(image.at<cv::Vec4b>(50, 90), cv::Vec4b(0, 255, 0, 255));     // top-right green
  EXPECT_EQ(image.at<cv::Vec4b>(70, 70), cv::Vec4b(255, 0, 0, 255));     // bottom-left blue
  EXPECT_EQ(image.at<cv::Vec4b>(70, 90), cv::Vec4b(255, 255, 255, 255)); // bottom-right white
  EXPECT_EQ(image.at<cv::Vec4b>(60, 103), cv::Vec4b(0, 0, 0, 0));        // outside the quad
  EXPECT_NE(image.at<cv::Vec4b>(60, 97), cv::Vec4b(0, 0, 0, 0));
}

TEST(Gltf, ContentIsDrawnWithDepthInFrontOfThePanorama) {
  ptzmr::testing::TempDir dir;
  SceneRenderer renderer(SharedOffscreenContext());
  renderer.SetPanorama(cv::Mat(128, 256, CV_8UC3, cv::Scalar(40, 40, 40)));
  PlacedContent placed{LoadGltf(WriteQuadGltf(dir.path())), {}};
  placed.placement.position_in_mount_m = Eigen::Vector3d(0.0, 2.0, 5.0); // 2 m below the mount
  renderer.AddContent(placed);
  const PtzPose pose = PtzPose::FromDegrees(0.0, -RadToDeg(std::atan2(2.0, 5.0)), 200.0);
  const cv::Mat image =
      renderer.Render(CameraView(pose, CameraIntrinsics::Centered(161, 121), 1.0, {161, 121}, 50.0));
  const cv::Vec4b centre = image.at<cv::Vec4b>(60, 80);
  EXPECT_NE(centre, cv::Vec4b(40, 40, 40, 255)); // the quad hides the panorama
  EXPECT_EQ(image.at<cv::Vec4b>(5, 5), cv::Vec4b(40, 40, 40, 255));
}

TEST(Gltf, ExportPassesTheKhronosValidator) {
  ptzmr::testing::TempDir dir;
  cv::Mat panorama(256, 512, CV_8UC4, cv::Scalar(30, 120, 200, 255));
  panorama.rowRange(0, 64).setTo(cv::Scalar(0, 0, 0, 0)); // uncovered sky: PNG with an alpha mask
  PlacedContent placed{LoadGltf(WriteQuadGltf(dir.path())), {}};
  placed.placement.position_in_mount_m = Eigen::Vector3d(1.0, 1.5, 4.0);
  for (const bool full : {false, true}) {
    GltfExportOptions options;
    options.sphere.full_sphere = full;
    const std::filesystem::path glb = dir / (full ? "full.glb" : "half.glb");
    ExportGlb(glb, panorama, {placed}, options);
    std::string report;
    const int status = Validate(glb, &report);
    ASSERT_NE(status, -1) << report;
    EXPECT_EQ(status, 0) << report;
    EXPECT_NE(report.find("\"numErrors\":0"), std::string::npos) << report;
  }
  // An opaque panorama goes in as JPEG.
  const std::filesystem::path glb = dir / "opaque.glb";
  ExportGlb(glb, cv::Mat(256, 512, CV_8UC3, cv::Scalar(10, 200, 90)), {}, GltfExportOptions());
  std::string report;
  EXPECT_EQ(Validate(glb, &report), 0) << report;
}

TEST(Gltf, RoundTripExportLoadRender) {
  // The exported sphere, loaded back as content, renders as the panorama layer does.
  ptzmr::testing::TempDir dir;
  const cv::Mat& panorama = testing::RealPanorama("aframe-puydesancy.jpg", 1024);
  ASSERT_FALSE(panorama.empty());
  GltfExportOptions options;
  options.sphere.full_sphere = true;
  options.sphere.pan_segments = 256;
  options.sphere.tilt_segments_per_90deg = 64;
  options.jpeg_quality = 98;
  PlacedContent quad{LoadGltf(WriteQuadGltf(dir.path())), {}};
  quad.placement.position_in_mount_m = Eigen::Vector3d(0.0, 0.0, -3.0); // behind the views below
  ExportGlb(dir / "scene.glb", panorama, {quad}, options);
  const GltfContent loaded = LoadGltf(dir / "scene.glb");
  ASSERT_EQ(loaded.meshes.size(), 2u);
  EXPECT_EQ(loaded.meshes[1].indices.size(), 6u);
  EXPECT_TRUE(loaded.materials[0].unlit);

  RendererOptions renderer_options;
  renderer_options.sphere.full_sphere = true;
  SceneRenderer renderer(SharedOffscreenContext(), renderer_options);
  renderer.SetPanorama(panorama);
  renderer.AddContent({loaded, {}});
  const CameraIntrinsics intrinsics = CameraIntrinsics::Centered(240, 135);
  for (const PtzPose& pose :
       {PtzPose::FromDegrees(30.0, -10.0, 200.0), PtzPose::FromDegrees(-120.0, 20.0, 150.0)}) {
    const ViewCamera view = CameraView(pose, intrinsics, 1.0, {240, 135}, 50.0);
    const cv::Mat from_panorama = Bgr(renderer.Render(view, Layers::Parse("panorama")));
    const cv::Mat from_gltf = Bgr(renderer.Render(view, Layers::Parse("content")));
    const double psnr = ptzmr::testing::Psnr(from_panorama, from_gltf);
    std::printf("round trip pan %.0f: PSNR %.1f dB\n", pose.pan_deg(), psnr);
    EXPECT_GE(psnr, 30.0);
  }
  // The quad came back where it was placed: straight behind.
  const cv::Mat behind =
      renderer.Render(CameraView(PtzPose::FromDegrees(180.0, 0.0, 200.0),
                                 CameraIntrinsics::Centered(161, 121), 1.0, {161, 121}, 50.0),
                      Layers::Parse("content"));
  EXPECT_EQ(behind.at<cv::Vec4b>(60, 60).val[3], 255);
}

TEST(Gltf, BrokenFilesAreClearErrors) {
  ptzmr::testing::TempDir dir;
  const auto expect_error = [](const std::filesystem::path& path, const std::string& fragment) {
    try {
      LoadGltf(path);
      ADD_FAILURE() << path << " loaded";
    } catch (const Error& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(path.filename().string()), std::string::npos) << what;
      EXPECT_NE(what.find(fragment), std::string::npos) << what;
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    }
  };
  expect_error(dir / "absent.gltf", "no such");
  std::ofstream(dir / "junk.gltf") << "{ this is not json";
  expect_error(dir / "junk.gltf", "cannot load");
  std::ofstream(dir / "junk.glb") << "glTF but not really";
  expect_error(dir / "junk.glb", "cannot load");
  {
    ptzmr::testing::TempDir no_bin;
    expect_error(WriteQuadGltf(no_bin.path(), true, false), "quad.bin");
  }
  {
    ptzmr::testing::TempDir no_image;
    const std::filesystem::path path = WriteQuadGltf(no_image.path(), false, true);
    try {
      LoadGltf(path);
      ADD_FAILURE() << "loaded without its image";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("quad.png"), std::string::npos) << e.what();
    }
  }
}

} // namespace
} // namespace ptzmr::render
