// ptzmr render: the live frames at their tracked poses in the virtual scene (panorama half-sphere,
// projected frame, outline, glTF content), as PNG frames, a video, or a window (CONVENTIONS §5).
#include "command.h"
#include "ptzmr/io/dataset.h"
#include "ptzmr/map/map_file.h"
#include "ptzmr/render/gltf_content.h"
#include "ptzmr/render/overlay_video.h"
#include "ptzmr/util/error.h"

#include <cstdio>
#include <memory>
#include <sstream>

namespace ptzmr::cli {
namespace {

struct RenderCommandOptions {
  std::string map;
  std::string poses;
  std::string video;
  std::string out;
  std::string view = "camera";
  std::string layers = "panorama,frame,outline,content";
  std::vector<std::string> content;
  double widen = 1.0;
  int width = 0;
  int height = 0;
  bool full_sphere = false;
  double radius_m = 50.0;
  double edge_fade_px = 0.0;
  double outline_px = 3.0;
  double fps = 0.0;
  long long max_frames = -1;
  bool show = false;
};

// FILE[@x,y,z[,pan_deg[,scale]]]: a glTF file placed in the mount frame (metres; X right, Y down, Z ahead).
render::PlacedContent ParseContent(const std::string& spec) {
  const std::size_t at = spec.rfind('@');
  render::PlacedContent placed;
  placed.content = render::LoadGltf(spec.substr(0, at));
  if (at != std::string::npos) {
    std::vector<double> values;
    std::stringstream stream(spec.substr(at + 1));
    std::string item;
    while (std::getline(stream, item, ',')) {
      try {
        std::size_t used = 0;
        values.push_back(std::stod(item, &used));
        Require(used == item.size(), "");
      } catch (const std::exception&) {
        throw Error("--content " + spec + ": '" + item + "' is not a number");
      }
    }
    Require(values.size() >= 3 && values.size() <= 5,
            "--content " + spec + ": give x,y,z[,pan_deg[,scale]] after '@'");
    placed.placement.position_in_mount_m = Eigen::Vector3d(values[0], values[1], values[2]);
    if (values.size() >= 4)
      placed.placement.pan_deg = values[3];
    if (values.size() >= 5)
      placed.placement.scale = values[4];
  }
  placed.placement.Check();
  return placed;
}

void RunRender(const RenderCommandOptions& o) {
  render::OverlayOptions options;
  options.view.kind = render::ParseViewKind(o.view);
  options.view.widen = o.widen;
  options.view.width = o.width;
  options.view.height = o.height;
  options.layers = render::Layers::Parse(o.layers);
  options.renderer.sphere.full_sphere = o.full_sphere;
  options.renderer.sphere.radius_m = o.radius_m;
  options.renderer.edge_fade_px = o.edge_fade_px;
  options.renderer.outline_width_px = o.outline_px;
  options.output = o.out;
  options.show = o.show;
  options.video_fps = o.fps;
  options.max_frames = o.max_frames;
  options.Check();
  for (const std::string& spec : o.content)
    options.content.push_back(ParseContent(spec));

  const std::vector<FramePoseRow> poses = ReadFramePoses(o.poses);
  MapLoadOptions load;
  load.verify = false; // the tracker checked it; rendering needs only the camera and the panorama
  const PtzMap map = LoadMap(o.map, load);
  if (map.panorama.empty() && options.layers.panorama) {
    std::fprintf(stderr, "ptzmr render: warning: %s has no panorama; drawing without it\n", o.map.c_str());
  }
  const render::OverlayReport report =
      render::RenderOverlay(map.panorama, map.camera, poses, o.video, options);
  std::printf("rendered %lld frames (%lld without the live frame: lost or unposed) in %.1f s%s%s\n",
              report.frames_written, report.frames_without_frame_layer, report.seconds, o.show ? "" : " -> ",
              o.show ? "" : report.output.c_str());
}

void AddRenderCommand(CLI::App& app) {
  auto o = std::make_shared<RenderCommandOptions>();
  CLI::App* sub = app.add_subcommand("render", "Draw the live frames at their poses into the panorama scene (OSMesa or a window)");
  sub->footer("Draw each live frame at its tracked pose into the virtual scene: the map's panorama on a half-sphere\n"
      "around the mount, the frame projected onto it through the camera model, its outline (red box) and\n"
      "glTF content. Writes PNG frames (a folder, or a pattern such as out/f_%05d.png) or a video (.avi,\n"
      ".mp4, .mkv, .mov), headless through OSMesa; --show opens a window instead (needs a display).");
  sub->add_option("--map", o->map, "Map file (ptzmr map)")->required();
  sub->add_option("--poses", o->poses, "poses.csv of ptzmr track")->required();
  sub->add_option("--video", o->video, "The live video (file or folder of frames) the poses belong to")
      ->required();
  sub->add_option("--out", o->out, "Output: folder, PNG pattern with %d, or video file by extension");
  sub->add_option("--view", o->view,
                  "camera (the virtual camera at the pose), above (looking down on the\n"
                  "half-sphere) or orbit (circling the mount)")
      ->capture_default_str();
  sub->add_option("--layers", o->layers, "Comma list of panorama,frame,outline,content")
      ->capture_default_str();
  sub->add_option("--content", o->content,
                  "glTF/glb file to place in the scene: FILE[@x,y,z[,pan_deg[,scale]]] (metres in the mount\n"
                  "frame: X right, Y down, Z ahead); repeatable");
  sub->add_option("--widen", o->widen, "camera view: divide the focal length by this to see around the frame")
      ->capture_default_str();
  sub->add_option("--width", o->width, "Output width (0 = the frame's)")->capture_default_str();
  sub->add_option("--height", o->height, "Output height (0 = the frame's)")->capture_default_str();
  sub->add_flag("--full-sphere", o->full_sphere, "The whole sphere instead of the half below the horizon");
  sub->add_option("--radius", o->radius_m, "Sphere radius in metres (scale of the content)")
      ->capture_default_str();
  sub->add_option("--edge-fade", o->edge_fade_px, "Fade the frame over this many pixels at its edge")
      ->capture_default_str();
  sub->add_option("--outline-width", o->outline_px, "Outline width in output pixels")->capture_default_str();
  sub->add_option("--fps", o->fps, "Frame rate of a video output (0 = 30)")->capture_default_str();
  sub->add_option("--max-frames", o->max_frames, "Render at most this many frames (-1 = all)")
      ->capture_default_str();
  sub->add_flag("--show", o->show,
                "Show in a window (GLFW; keys 1-4 views, space pause, n step, drag look, wheel zoom)");
  sub->callback([o] { RunRender(*o); });
}

} // namespace

PTZMR_REGISTER_COMMAND(AddRenderCommand, 50);

} // namespace ptzmr::cli
