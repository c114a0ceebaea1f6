#include "ptzmr/render/scene_renderer.h"

#include "content_drawer.h"
#include "gl_api.h"
#include "gl_program.h"
#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/util/error.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace ptzmr::render {

using internal::GlApi;
using internal::GlProgram;

void RendererOptions::Check() const {
  sphere.Check();
  Require(max_texture_size == 0 || max_texture_size >= 64,
          "maximum texture size must be 0 (driver's) or >= 64");
  Require(tile_margin_px >= 0 && tile_margin_px <= 256, "tile margin must be in [0, 256]");
  Require(frame_opacity >= 0.0 && frame_opacity <= 1.0, "frame opacity must be in [0, 1]");
  Require(edge_fade_px >= 0.0, "edge fade must not be negative");
  Require(outline_width_px > 0.0 && outline_width_px <= 64.0, "outline width must be in (0, 64] pixels");
  Require(outline_samples_per_side >= 1 && outline_samples_per_side <= 4096,
          "outline samples per side must be in [1, 4096]");
  Require(light_in_mount.norm() > 0.0, "light direction must not be zero");
}

namespace {

// Largest normalized radius² up to which r·(1 + k1 r² + k2 r⁴ + k3 r⁶) still grows: beyond it the
// radial model folds back and one frame pixel would appear at two places on the sphere.
float MaxMonotonicRadius2(const LensDistortion& d) {
  constexpr double kLimit = 4.0; // 76° off axis: beyond any PTZ lens
  double previous = 0.0;
  for (int i = 1; i <= 4000; ++i) {
    const double r = kLimit * i / 4000.0;
    const double r2 = r * r;
    const double value = r * (1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3)));
    if (value <= previous)
      return static_cast<float>(std::pow(kLimit * (i - 1) / 4000.0, 2));
    previous = value;
  }
  return static_cast<float>(kLimit * kLimit);
}

cv::Mat ToBgra(const cv::Mat& image, const char* what) {
  Require(!image.empty(), std::string(what) + " is empty");
  Require(image.depth() == CV_8U, std::string(what) + " must be 8-bit");
  cv::Mat bgra;
  switch (image.channels()) {
  case 1:
    cv::cvtColor(image, bgra, cv::COLOR_GRAY2BGRA);
    break;
  case 3:
    cv::cvtColor(image, bgra, cv::COLOR_BGR2BGRA);
    break;
  case 4:
    bgra = image.isContinuous() ? image : image.clone();
    break;
  default:
    throw Error(std::string(what) + " must have 1, 3 or 4 channels");
  }
  return bgra;
}

} // namespace

struct SceneRenderer::Impl {
  Impl(GlContext& context_in, const RendererOptions& options_in)
      : context(context_in), gl(context_in.gl()), options(options_in),
        outline_program(gl, "outline.vert.glsl", "outline.geom.glsl", "outline.frag.glsl"), content(gl) {}

  GlContext& context;
  const GlApi& gl;
  RendererOptions options;
  // Sphere shader variants, made on first use: index (panorama ? 1 : 0) + (frame ? 2 : 0) − 1.
  std::unique_ptr<GlProgram> sphere_programs[3];
  GlProgram outline_program;
  internal::ContentDrawer content;

  GLuint sphere_vao = 0, sphere_buffers[2] = {0, 0};
  GLsizei sphere_index_count = 0;

  GLuint panorama_texture = 0;
  PanoramaTiling tiling;
  cv::Size panorama_size;

  GLuint frame_texture = 0;
  cv::Size frame_texture_size; // of its immutable storage
  bool has_frame = false;
  PtzPose frame_pose;
  CameraIntrinsics frame_intrinsics;
  float frame_max_r2 = 0.0f;
  GLuint outline_vao = 0, outline_buffer = 0;
  GLsizei outline_count = 0;

  GLuint fbo = 0, color_rb = 0, depth_rb = 0;
  cv::Size fbo_size;

  void BuildSphere();
  void EnsureFramebuffer(const cv::Size& size);
  void UploadOutline();
  void DrawSphere(const ViewCamera& view, bool panorama, bool frame);
  void DrawOutline(const ViewCamera& view);
  void Release();
};

void SceneRenderer::Impl::BuildSphere() {
  const SphereMesh mesh = MakeSphereMesh(options.sphere);
  gl.GenVertexArrays(1, &sphere_vao);
  gl.BindVertexArray(sphere_vao);
  gl.GenBuffers(2, sphere_buffers);
  gl.BindBuffer(GL_ARRAY_BUFFER, sphere_buffers[0]);
  gl.BufferData(GL_ARRAY_BUFFER,
                static_cast<GLsizeiptr>(mesh.positions_in_mount.size() * sizeof(Eigen::Vector3f)),
                mesh.positions_in_mount.data(), GL_STATIC_DRAW);
  gl.VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 0, nullptr);
  gl.EnableVertexAttribArray(0);
  gl.BindBuffer(GL_ELEMENT_ARRAY_BUFFER, sphere_buffers[1]);
  gl.BufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(mesh.indices.size() * sizeof(std::uint32_t)),
                mesh.indices.data(), GL_STATIC_DRAW);
  sphere_index_count = static_cast<GLsizei>(mesh.indices.size());
  gl.BindVertexArray(0);
}

void SceneRenderer::Impl::EnsureFramebuffer(const cv::Size& size) {
  if (fbo != 0 && size == fbo_size)
    return;
  if (fbo == 0) {
    gl.GenFramebuffers(1, &fbo);
    gl.GenRenderbuffers(1, &color_rb);
    gl.GenRenderbuffers(1, &depth_rb);
  }
  gl.BindRenderbuffer(GL_RENDERBUFFER, color_rb);
  gl.RenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, size.width, size.height);
  gl.BindRenderbuffer(GL_RENDERBUFFER, depth_rb);
  gl.RenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, size.width, size.height);
  gl.BindFramebuffer(GL_FRAMEBUFFER, fbo);
  gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, color_rb);
  gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_rb);
  Require(gl.CheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE,
          "cannot make a " + std::to_string(size.width) + "x" + std::to_string(size.height) + " framebuffer");
  gl.CheckError("creating the framebuffer");
  fbo_size = size;
}

void SceneRenderer::Impl::UploadOutline() {
  // The frame's border at its pixel edges (x = −½ … W − ½), each sample's ray put on the sphere.
  const double w = frame_intrinsics.width, h = frame_intrinsics.height;
  const int n = options.outline_samples_per_side;
  const Eigen::Vector2d corners[5] = {
      {-0.5, -0.5}, {w - 0.5, -0.5}, {w - 0.5, h - 0.5}, {-0.5, h - 0.5}, {-0.5, -0.5}};
  const double radius = 0.98 * options.sphere.radius_m;
  std::vector<Eigen::Vector3f> points;
  std::vector<Eigen::Vector3f> segments;
  for (int side = 0; side < 4; ++side) {
    for (int i = 0; i < n; ++i) {
      const double t = static_cast<double>(i) / n;
      const Eigen::Vector2d pixel = (1.0 - t) * corners[side] + t * corners[side + 1];
      const Eigen::Vector3d ray = PixelToRayInMount(pixel, frame_pose, frame_intrinsics);
      if (ray.squaredNorm() == 0.0)
        continue; // outside the invertible region of the distortion
      points.push_back((radius * ray).cast<float>());
    }
  }
  for (std::size_t i = 0; i < points.size(); ++i) {
    segments.push_back(points[i]);
    segments.push_back(points[(i + 1) % points.size()]);
  }
  if (outline_vao == 0) {
    gl.GenVertexArrays(1, &outline_vao);
    gl.GenBuffers(1, &outline_buffer);
  }
  gl.BindVertexArray(outline_vao);
  gl.BindBuffer(GL_ARRAY_BUFFER, outline_buffer);
  gl.BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(segments.size() * sizeof(Eigen::Vector3f)),
                segments.data(), GL_DYNAMIC_DRAW);
  gl.VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 0, nullptr);
  gl.EnableVertexAttribArray(0);
  gl.BindVertexArray(0);
  outline_count = static_cast<GLsizei>(segments.size());
}

void SceneRenderer::Impl::DrawSphere(const ViewCamera& view, bool panorama, bool frame) {
  std::unique_ptr<GlProgram>& variant = sphere_programs[(panorama ? 1 : 0) + (frame ? 2 : 0) - 1];
  if (!variant) {
    variant = std::make_unique<GlProgram>(gl, "sphere.vert.glsl", "", "sphere.frag.glsl",
                                          std::string("#define SHOW_PANORAMA ") + (panorama ? "1" : "0") +
                                              "\n#define SHOW_FRAME " + (frame ? "1" : "0") + "\n");
  }
  GlProgram& p = *variant;
  p.Use();
  p.Set("u_clip_from_mount", view.ClipFromMount());
  p.Set("u_eye_in_mount", Eigen::Vector3f(view.eye_in_mount.cast<float>()));
  p.Set("u_panorama", 0);
  p.Set("u_frame", 1);
  gl.ActiveTexture(GL_TEXTURE0);
  gl.BindTexture(GL_TEXTURE_2D_ARRAY, panorama_texture);
  if (panorama) {
    p.Set("u_panorama_size",
          Eigen::Vector2f(static_cast<float>(panorama_size.width), static_cast<float>(panorama_size.height)));
    p.SetInts("u_tile_grid", tiling.cols, tiling.rows);
    p.Set("u_tile_size",
          Eigen::Vector2f(static_cast<float>(tiling.tile_width), static_cast<float>(tiling.tile_height)));
    p.Set("u_tile_texture_size", Eigen::Vector2f(static_cast<float>(tiling.texture_width()),
                                                 static_cast<float>(tiling.texture_height())));
    p.Set("u_tile_margin", static_cast<float>(tiling.margin));
  }
  gl.ActiveTexture(GL_TEXTURE1);
  gl.BindTexture(GL_TEXTURE_2D, frame_texture);
  if (frame) {
    const Eigen::Matrix3d cam_from_mount = MountFromCam(frame_pose.pan_rad, frame_pose.tilt_rad).transpose();
    p.Set("u_cam_from_mount", Eigen::Matrix3f(cam_from_mount.cast<float>()));
    p.Set("u_focal_px", static_cast<float>(frame_pose.focal_px));
    p.Set("u_principal_px",
          Eigen::Vector2f(static_cast<float>(frame_intrinsics.cx), static_cast<float>(frame_intrinsics.cy)));
    p.Set("u_frame_size", Eigen::Vector2f(static_cast<float>(frame_intrinsics.width),
                                          static_cast<float>(frame_intrinsics.height)));
    const LensDistortion& d = frame_intrinsics.distortion;
    const float coefficients[5] = {static_cast<float>(d.k1), static_cast<float>(d.k2),
                                   static_cast<float>(d.p1), static_cast<float>(d.p2),
                                   static_cast<float>(d.k3)};
    p.SetArray("u_distortion", coefficients, 5);
    p.Set("u_max_r2", frame_max_r2);
    p.Set("u_edge_fade_px", static_cast<float>(options.edge_fade_px));
    p.Set("u_frame_opacity", static_cast<float>(options.frame_opacity));
  }
  // Triangles are counter-clockwise seen from inside (sphere_mesh.cc): culling back faces skips the
  // shading of most of what the fragment test below (cut-away) would discard anyway, e.g. the upper
  // half of the full sphere in the above and orbit views.
  gl.Enable(GL_CULL_FACE);
  gl.CullFace(GL_BACK);
  gl.BindVertexArray(sphere_vao);
  gl.DrawElements(GL_TRIANGLES, sphere_index_count, GL_UNSIGNED_INT, nullptr);
  gl.BindVertexArray(0);
  gl.Disable(GL_CULL_FACE);
  gl.ActiveTexture(GL_TEXTURE0);
}

void SceneRenderer::Impl::DrawOutline(const ViewCamera& view) {
  GlProgram& p = outline_program;
  p.Use();
  p.Set("u_clip_from_mount", view.ClipFromMount());
  p.Set("u_viewport_px", Eigen::Vector2f(static_cast<float>(view.width), static_cast<float>(view.height)));
  p.Set("u_width_px", static_cast<float>(options.outline_width_px));
  p.Set("u_eye_in_mount", Eigen::Vector3f(view.eye_in_mount.cast<float>()));
  p.Set("u_sphere_radius", static_cast<float>(options.sphere.radius_m));
  p.Set("u_max_sin_tilt", static_cast<float>(std::sin(DegToRad(options.sphere.MaxTiltDeg()))));
  const cv::Scalar& c = options.outline_bgr;
  p.Set("u_color", Eigen::Vector4f(static_cast<float>(c[2] / 255.0), static_cast<float>(c[1] / 255.0),
                                   static_cast<float>(c[0] / 255.0), 1.0f));
  gl.BindVertexArray(outline_vao);
  gl.DrawArrays(GL_LINES, 0, outline_count);
  gl.BindVertexArray(0);
}

void SceneRenderer::Impl::Release() {
  content.Clear();
  gl.DeleteVertexArrays(1, &sphere_vao);
  gl.DeleteBuffers(2, sphere_buffers);
  if (outline_vao != 0) {
    gl.DeleteVertexArrays(1, &outline_vao);
    gl.DeleteBuffers(1, &outline_buffer);
  }
  gl.DeleteTextures(1, &panorama_texture);
  gl.DeleteTextures(1, &frame_texture);
  if (fbo != 0) {
    gl.DeleteFramebuffers(1, &fbo);
    gl.DeleteRenderbuffers(1, &color_rb);
    gl.DeleteRenderbuffers(1, &depth_rb);
  }
}

SceneRenderer::SceneRenderer(GlContext& context, const RendererOptions& options) {
  options.Check();
  context.MakeCurrent();
  impl_ = std::make_unique<Impl>(context, options);
  impl_->BuildSphere();
  const GlApi& gl = impl_->gl;
  gl.GenTextures(1, &impl_->panorama_texture);
  gl.GenTextures(1, &impl_->frame_texture);
  gl.CheckError("creating the renderer");
}

SceneRenderer::~SceneRenderer() {
  impl_->context.MakeCurrent();
  impl_->Release();
}

const RendererOptions& SceneRenderer::options() const {
  return impl_->options;
}
bool SceneRenderer::has_panorama() const {
  return impl_->panorama_size.area() > 0;
}
const PanoramaTiling& SceneRenderer::tiling() const {
  return impl_->tiling;
}
bool SceneRenderer::has_frame() const {
  return impl_->has_frame;
}

void SceneRenderer::SetPanorama(const cv::Mat& panorama) {
  Require(!panorama.empty(), "panorama is empty");
  Require(panorama.cols == 2 * panorama.rows,
          "panorama must be equirectangular with width = 2 x height (is " + std::to_string(panorama.cols) +
              "x" + std::to_string(panorama.rows) + ")");
  Impl& s = *impl_;
  s.context.MakeCurrent();
  const GlApi& gl = s.gl;
  const int driver_max = s.context.MaxTextureSize();
  const int max_size =
      s.options.max_texture_size > 0 ? std::min(s.options.max_texture_size, driver_max) : driver_max;
  const PanoramaTiling tiling = ComputePanoramaTiling(panorama.size(), max_size, s.options.tile_margin_px);
  Require(tiling.count() <= gl.Integer(GL_MAX_ARRAY_TEXTURE_LAYERS),
          "panorama needs more tiles than the driver allows");
  // Texels of all tiles, 4 bytes each, + 1/3 for the mipmaps.
  const double bytes = 4.0 * tiling.count() * tiling.texture_width() *
                       static_cast<double>(tiling.texture_height()) * 4.0 / 3.0;
  Require(bytes <= static_cast<double>(s.options.max_texture_bytes),
          "panorama " + std::to_string(panorama.cols) + "x" + std::to_string(panorama.rows) + " needs " +
              std::to_string(static_cast<long long>(bytes / (1 << 20))) +
              " MiB of texture memory, more than the limit of " +
              std::to_string(s.options.max_texture_bytes >> 20) + " MiB");
  const std::vector<cv::Mat> tiles = CutPanoramaTiles(ToBgra(panorama, "panorama"), tiling);
  gl.BindTexture(GL_TEXTURE_2D_ARRAY, s.panorama_texture);
  gl.PixelStorei(GL_UNPACK_ALIGNMENT, 1);
  gl.TexImage3D(GL_TEXTURE_2D_ARRAY, 0, GL_RGBA8, tiling.texture_width(), tiling.texture_height(),
                tiling.count(), 0, GL_BGRA, GL_UNSIGNED_BYTE, nullptr);
  for (int layer = 0; layer < tiling.count(); ++layer) {
    const cv::Mat& tile = tiles[static_cast<std::size_t>(layer)];
    gl.TexSubImage3D(GL_TEXTURE_2D_ARRAY, 0, 0, 0, layer, tile.cols, tile.rows, 1, GL_BGRA, GL_UNSIGNED_BYTE,
                     tile.data);
  }
  gl.GenerateMipmap(GL_TEXTURE_2D_ARRAY);
  gl.TexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
  gl.TexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  gl.TexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  gl.TexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  gl.CheckError("uploading the panorama");
  s.tiling = tiling;
  s.panorama_size = panorama.size();
}

void SceneRenderer::SetFrame(const cv::Mat& frame, const PtzPose& pose, const CameraIntrinsics& intrinsics) {
  Require(frame.cols == intrinsics.width && frame.rows == intrinsics.height,
          "frame size " + std::to_string(frame.cols) + "x" + std::to_string(frame.rows) +
              " differs from the camera's " + std::to_string(intrinsics.width) + "x" +
              std::to_string(intrinsics.height));
  Require(std::isfinite(pose.focal_px) && pose.focal_px > 0.0, "frame focal length must be positive");
  Impl& s = *impl_;
  s.context.MakeCurrent();
  const GlApi& gl = s.gl;
  Require(!frame.empty() && frame.depth() == CV_8U &&
              (frame.channels() == 1 || frame.channels() == 3 || frame.channels() == 4),
          "frame must be an 8-bit grey, BGR or BGRA image");
  // Storage once per size (immutable, all mip levels); each frame only replaces level 0 in the
  // image's own layout (GL_BGR/GL_RED with byte alignment: no conversion on the CPU) and regenerates
  // the mipmaps, which above and orbit views need where the frame is minified.
  const cv::Mat pixels = frame.isContinuous() ? frame : frame.clone();
  if (s.frame_texture_size != frame.size()) {
    gl.DeleteTextures(1, &s.frame_texture);
    gl.GenTextures(1, &s.frame_texture);
    gl.BindTexture(GL_TEXTURE_2D, s.frame_texture);
    int levels = 1;
    while ((std::max(frame.cols, frame.rows) >> levels) > 0)
      ++levels;
    gl.TexStorage2D(GL_TEXTURE_2D, levels, GL_RGBA8, frame.cols, frame.rows);
    gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
    gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    s.frame_texture_size = frame.size();
  }
  gl.BindTexture(GL_TEXTURE_2D, s.frame_texture);
  gl.PixelStorei(GL_UNPACK_ALIGNMENT, 1);
  const GLenum format = frame.channels() == 4 ? GL_BGRA : frame.channels() == 3 ? GL_BGR : GL_RED;
  gl.TexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, frame.cols, frame.rows, format, GL_UNSIGNED_BYTE, pixels.data);
  if (frame.channels() == 1) {
    // Grey: red replicated into green and blue, opaque.
    const GLint swizzle[4] = {GL_RED, GL_RED, GL_RED, GL_ONE};
    for (int i = 0; i < 4; ++i)
      gl.TexParameteri(GL_TEXTURE_2D, static_cast<GLenum>(GL_TEXTURE_SWIZZLE_R + i), swizzle[i]);
  } else {
    const GLint swizzle[4] = {GL_RED, GL_GREEN, GL_BLUE, GL_ALPHA};
    for (int i = 0; i < 4; ++i)
      gl.TexParameteri(GL_TEXTURE_2D, static_cast<GLenum>(GL_TEXTURE_SWIZZLE_R + i), swizzle[i]);
  }
  gl.GenerateMipmap(GL_TEXTURE_2D);
  gl.CheckError("uploading the frame");
  s.frame_pose = pose;
  s.frame_intrinsics = intrinsics;
  s.frame_max_r2 = MaxMonotonicRadius2(intrinsics.distortion);
  s.has_frame = true;
  s.UploadOutline();
}

void SceneRenderer::ClearFrame() {
  impl_->has_frame = false;
}

void SceneRenderer::AddContent(const PlacedContent& content) {
  impl_->context.MakeCurrent();
  impl_->content.Add(content);
}

void SceneRenderer::ClearContent() {
  impl_->context.MakeCurrent();
  impl_->content.Clear();
}

void SceneRenderer::Draw(const ViewCamera& view, const Layers& layers) {
  view.Check();
  Impl& s = *impl_;
  s.context.MakeCurrent();
  const GlApi& gl = s.gl;
  s.EnsureFramebuffer(cv::Size(view.width, view.height));
  gl.BindFramebuffer(GL_FRAMEBUFFER, s.fbo);
  gl.Viewport(0, 0, view.width, view.height);
  gl.ClearColor(0.0f, 0.0f, 0.0f, 0.0f);
  gl.ClearDepth(1.0);
  gl.Clear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  gl.Disable(GL_CULL_FACE); // visibility of the sphere is decided per fragment (cut-away)
  gl.Disable(GL_BLEND);
  gl.Enable(GL_DEPTH_TEST);
  gl.DepthFunc(GL_LESS);
  const bool panorama = layers.panorama && has_panorama();
  const bool frame = layers.frame && s.has_frame;
  if (panorama || frame)
    s.DrawSphere(view, panorama, frame);
  if (layers.content && !s.content.empty()) {
    s.content.Draw(view, s.options.light_in_mount.normalized().cast<float>());
  }
  if (layers.outline && s.has_frame && s.outline_count > 0) {
    gl.Disable(GL_DEPTH_TEST); // an overlay, as Fig. 7's red box
    s.DrawOutline(view);
    gl.Enable(GL_DEPTH_TEST);
  }
  gl.CheckError("drawing the scene");
}

cv::Mat SceneRenderer::Render(const ViewCamera& view, const Layers& layers) {
  Draw(view, layers);
  const GlApi& gl = impl_->gl;
  cv::Mat bottom_up(view.height, view.width, CV_8UC4);
  gl.PixelStorei(GL_PACK_ALIGNMENT, 1);
  gl.ReadBuffer(GL_COLOR_ATTACHMENT0);
  gl.ReadPixels(0, 0, view.width, view.height, GL_BGRA, GL_UNSIGNED_BYTE, bottom_up.data);
  gl.CheckError("reading the image back");
  cv::Mat image;
  cv::flip(bottom_up, image, 0); // GL counts rows from the bottom
  return image;
}

void SceneRenderer::PresentToWindow(int window_width, int window_height) {
  Impl& s = *impl_;
  s.context.MakeCurrent();
  const GlApi& gl = s.gl;
  gl.BindFramebuffer(GL_READ_FRAMEBUFFER, s.fbo);
  gl.BindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
  gl.Viewport(0, 0, window_width, window_height);
  gl.ClearColor(0.1f, 0.1f, 0.1f, 1.0f);
  gl.Clear(GL_COLOR_BUFFER_BIT);
  // Fit the image into the window, keeping its aspect ratio.
  const double scale = std::min(static_cast<double>(window_width) / s.fbo_size.width,
                                static_cast<double>(window_height) / s.fbo_size.height);
  const int w = static_cast<int>(std::lround(s.fbo_size.width * scale));
  const int h = static_cast<int>(std::lround(s.fbo_size.height * scale));
  const int x0 = (window_width - w) / 2, y0 = (window_height - h) / 2;
  gl.BlitFramebuffer(0, 0, s.fbo_size.width, s.fbo_size.height, x0, y0, x0 + w, y0 + h, GL_COLOR_BUFFER_BIT,
                     GL_LINEAR);
  gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
  gl.CheckError("presenting to the window");
}

} // namespace ptzmr::render
