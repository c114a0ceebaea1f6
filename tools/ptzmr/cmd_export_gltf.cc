// ptzmr export-gltf: the map's panorama on its half-sphere (and any content) as a glTF 2.0 binary.
#include "command.h"
#include "ptzmr/map/map_file.h"
#include "ptzmr/render/gltf_content.h"
#include "ptzmr/render/gltf_export.h"
#include "ptzmr/util/error.h"

#include <cstdio>
#include <filesystem>
#include <memory>

namespace ptzmr::cli {
namespace {

struct ExportCommandOptions {
  std::string map;
  std::string out;
  std::vector<std::string> content;
  bool full_sphere = false;
  double radius_m = 50.0;
  int max_texture_width = 8192;
};

void RunExport(const ExportCommandOptions& o) {
  render::GltfExportOptions options;
  options.sphere.full_sphere = o.full_sphere;
  options.sphere.radius_m = o.radius_m;
  options.max_texture_width = o.max_texture_width;
  options.Check();
  const std::string ext = std::filesystem::path(o.out).extension().string();
  Require(ext == ".glb", o.out + ": the output must be a .glb file (glTF 2.0 binary)");
  std::vector<render::PlacedContent> content;
  for (const std::string& file : o.content)
    content.push_back({render::LoadGltf(file), {}});
  MapLoadOptions load;
  load.verify = false;
  const PtzMap map = LoadMap(o.map, load);
  Require(!map.panorama.empty(), o.map + ": the map has no panorama to export");
  render::ExportGlb(o.out, map.panorama, content, options);
  std::printf("wrote %s (%s, panorama %dx%d, %zu content files)\n", o.out.c_str(),
              o.full_sphere ? "sphere" : "half-sphere", map.panorama.cols, map.panorama.rows, content.size());
}

void AddExportCommand(CLI::App& app) {
  auto o = std::make_shared<ExportCommandOptions>();
  CLI::App* sub = app.add_subcommand("export-gltf", "Write the map's half-sphere scene as a glTF 2.0 binary (.glb)");
  sub->footer("The map's panorama on its half-sphere (textured from inside, unlit) as a glTF 2.0 binary\n"
              "(.glb), +Y up, metres, the mount at the origin.");
  sub->add_option("--map", o->map, "Map file (ptzmr map)")->required();
  sub->add_option("--out", o->out, "Output .glb")->required();
  sub->add_option("--content", o->content, "glTF/glb content to include (at the mount); repeatable");
  sub->add_flag("--full-sphere", o->full_sphere, "The whole sphere instead of the half below the horizon");
  sub->add_option("--radius", o->radius_m, "Sphere radius in metres")->capture_default_str();
  sub->add_option("--max-texture-width", o->max_texture_width,
                  "Downscale the panorama texture to at most this width")
      ->capture_default_str();
  sub->callback([o] { RunExport(*o); });
}

} // namespace

PTZMR_REGISTER_COMMAND(AddExportCommand, 55);

} // namespace ptzmr::cli
