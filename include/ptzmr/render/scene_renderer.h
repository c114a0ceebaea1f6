// The scene of the seed paper's Sec. V-C (Figs. 6–7): the panorama on a (half-)sphere centred on the
// mount, the live frame projected onto it exactly through the camera model, its outline, and glTF
// content drawn with depth. One renderer for every back end: it draws into its own framebuffer
// object, read back (Render) or copied to a window (PresentToWindow), so headless and on-screen
// output are the same pixels.
#pragma once

#include "ptzmr/geometry/camera.h"
#include "ptzmr/render/context.h"
#include "ptzmr/render/gltf_content.h"
#include "ptzmr/render/layers.h"
#include "ptzmr/render/panorama_tiles.h"
#include "ptzmr/render/sphere_mesh.h"
#include "ptzmr/render/view_camera.h"

#include <cstddef>
#include <memory>
#include <opencv2/core.hpp>

namespace ptzmr::render {

struct RendererOptions {
  SphereOptions sphere;
  // Largest texture side used for the panorama; 0 = the driver's GL_MAX_TEXTURE_SIZE. Smaller values
  // force tiling (tests).
  int max_texture_size = 0;
  int tile_margin_px = 16;
  // Refuse panoramas whose textures (with mipmaps) would need more than this.
  std::size_t max_texture_bytes = std::size_t{2} << 30;
  // Live frame: opacity, and a linear fade over this many frame pixels at its edge (0 = none).
  double frame_opacity = 1.0;
  double edge_fade_px = 0.0;
  // Outline: width in output pixels, colour (BGR), samples per side of the frame.
  double outline_width_px = 3.0;
  cv::Scalar outline_bgr = cv::Scalar(0, 0, 255);
  int outline_samples_per_side = 32;
  // Direction towards the light for lit content, in the mount frame (default: from above, ahead).
  Eigen::Vector3d light_in_mount = Eigen::Vector3d(0.3, -1.0, -0.4);

  void Check() const; // throws Error
};

class SceneRenderer {
public:
  // Compiles the shaders in `context` (made current); the context must outlive the renderer.
  explicit SceneRenderer(GlContext& context, const RendererOptions& options = {});
  ~SceneRenderer();
  SceneRenderer(const SceneRenderer&) = delete;
  SceneRenderer& operator=(const SceneRenderer&) = delete;

  // An 8-bit BGR or BGRA equirectangular panorama (width = 2 · height; alpha 0 where not covered).
  // Uploaded as mipmapped tiles (tiling()). Throws Error on a bad image or one too large.
  void SetPanorama(const cv::Mat& panorama);
  bool has_panorama() const;
  const PanoramaTiling& tiling() const;

  // The live frame (8-bit BGR, BGRA or grey) at its tracked pose.
  void SetFrame(const cv::Mat& frame, const PtzPose& pose, const CameraIntrinsics& intrinsics);
  void ClearFrame();
  bool has_frame() const;

  void AddContent(const PlacedContent& content);
  void ClearContent();

  // Draws the layers seen by `view` and reads the result back: CV_8UC4 BGRA, alpha 0 where nothing
  // was drawn.
  cv::Mat Render(const ViewCamera& view, const Layers& layers = {});
  // Draws without reading back (for windows and benchmarks: call PresentToWindow or Render).
  void Draw(const ViewCamera& view, const Layers& layers = {});
  // Copies the last Draw to the context's default framebuffer (a window), scaled to fit.
  void PresentToWindow(int window_width, int window_height);

  const RendererOptions& options() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

} // namespace ptzmr::render
