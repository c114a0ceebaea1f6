// `ptzmr synth`: a synthetic PTZ data set with ground truth (CONVENTIONS §3) from a panorama or the
// built-in scene.
#include "command.h"
#include "ptzmr/io/atomic_file.h"
#include "ptzmr/io/dataset.h"
#include "ptzmr/synth/builtin_scene.h"
#include "ptzmr/synth/dataset_synth.h"
#include "ptzmr/util/error.h"

#include <cstdio>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <string>

namespace {

struct SynthCliOptions {
  std::string panorama = "builtin";
  int builtin_width = 4096;
  std::string out;
  bool commanded = false;
  bool no_background = false;
  bool no_live = false;
  ptzmr::SynthOptions synth;
};

cv::Mat LoadPanorama(const SynthCliOptions& o) {
  if (o.panorama.empty() || o.panorama == "builtin") {
    return ptzmr::MakeBuiltinPanorama(o.builtin_width, o.synth.seed);
  }
  ptzmr::RequireReadableFile(o.panorama, "panorama");
  cv::Mat pano;
  try {
    pano = cv::imread(o.panorama, cv::IMREAD_COLOR);
  } catch (const cv::Exception&) {
    pano.release();
  }
  ptzmr::Require(!pano.empty(), "cannot decode the panorama " + o.panorama + " (not an image OpenCV reads)");
  ptzmr::Require(pano.cols == 2 * pano.rows, "the panorama " + o.panorama + " is " +
                                                 std::to_string(pano.cols) + "x" + std::to_string(pano.rows) +
                                                 "; an equirectangular panorama is twice as wide as high");
  return pano;
}

void Run(SynthCliOptions o) {
  ptzmr::Require(!(o.commanded && !o.synth.live.trajectory_csv.empty()),
                 "--commanded and --trajectory exclude each other");
  ptzmr::Require(o.builtin_width >= 256 && o.builtin_width % 2 == 0,
                 "--builtin-width must be even and at least 256");
  o.synth.make_background = !o.no_background;
  o.synth.make_live = !o.no_live;
  o.synth.panorama_name = o.panorama.empty() ? "builtin" : o.panorama;
  o.synth.Check(); // before the (slow) panorama
  if (o.synth.make_live && !o.synth.live.trajectory_csv.empty()) {
    ptzmr::ReadTrajectory(o.synth.live.trajectory_csv); // bad rows fail here, before the slow part
  }
  const cv::Mat pano = LoadPanorama(o);
  ptzmr::SynthesizeDataset(pano, o.out, o.synth);
  std::printf("wrote %s\n", o.out.c_str());
}

void AddSynthCommand(CLI::App& app) {
  auto opts = std::make_shared<SynthCliOptions>();
  ptzmr::SynthOptions& s = opts->synth;
  CLI::App* sub = app.add_subcommand("synth", "Render a synthetic data set with exact ground truth from a panorama");
  sub->footer("Render a synthetic data set with exact ground truth (CONVENTIONS §3) from an equirectangular "
      "panorama:\n"
      "background/ (a grid of views with moving people and cars, noisy readings, truth.csv) and live/\n"
      "(video.avi, frames.csv, truth.csv and, for commanded moves, commands.csv), plus scene.json.\n"
      "Angles in degrees, focal lengths in pixels of the image they belong to.");
  sub->add_option(
         "--panorama", opts->panorama,
         "Equirectangular panorama (2:1, pan -180..180 left to right), or `builtin` for the procedural "
         "scene")
      ->capture_default_str();
  sub->add_option("--builtin-width", opts->builtin_width, "Width in pixels of the built-in panorama")
      ->capture_default_str();
  sub->add_option("--out", opts->out, "Output data set folder (written atomically; replaced if it exists)")
      ->required();
  sub->add_option("--seed", s.seed, "Random seed (scene, poses, occluders, noise)")->capture_default_str();

  // Background.
  auto& b = s.background;
  const std::string bg = "Background";
  sub->add_option("--bg-width", b.width, "Background view width, px")->capture_default_str()->group(bg);
  sub->add_option("--bg-height", b.height, "Background view height, px")->capture_default_str()->group(bg);
  sub->add_option("--bg-focal", b.focal_px, "Background focal length, px")->capture_default_str()->group(bg);
  sub->add_option("--pan-min", b.pan_min_deg, "Left edge of the region the grid covers, deg")
      ->capture_default_str()
      ->group(bg);
  sub->add_option("--pan-max", b.pan_max_deg, "Right edge of the region (a range >= 360 wraps), deg")
      ->capture_default_str()
      ->group(bg);
  sub->add_option("--tilt-min", b.tilt_min_deg, "Bottom edge of the region, deg")
      ->capture_default_str()
      ->group(bg);
  sub->add_option("--tilt-max", b.tilt_max_deg, "Top edge of the region, deg")
      ->capture_default_str()
      ->group(bg);
  sub->add_option("--overlap", b.overlap,
                  "Overlap of neighbouring views, fraction of the field of view (0..0.9)")
      ->capture_default_str()
      ->group(bg);
  sub->add_option("--frames-per-view", b.frames_per_view,
                  "Frames per camera position (occluders move between them)")
      ->capture_default_str()
      ->group(bg);
  sub->add_option("--pan-noise", b.pan_noise_deg, "Std. dev. of the pan readings in views.csv, deg")
      ->capture_default_str()
      ->group(bg);
  sub->add_option("--tilt-noise", b.tilt_noise_deg, "Std. dev. of the tilt readings, deg")
      ->capture_default_str()
      ->group(bg);
  sub->add_option("--focal-noise", b.focal_noise_rel, "Relative std. dev. of the focal readings (0.03 = 3 %)")
      ->capture_default_str()
      ->group(bg);
  sub->add_option("--empty-readings", b.empty_reading_fraction,
                  "Probability that a reading (pan, tilt or focal) of a view is left empty")
      ->capture_default_str()
      ->group(bg);
  sub->add_flag("--png", b.png, "Write background frames as PNG (lossless) instead of JPEG")->group(bg);
  sub->add_option("--jpeg-quality", b.jpeg_quality, "JPEG quality of background frames, 1..100")
      ->capture_default_str()
      ->group(bg);
  sub->add_flag("--no-background", opts->no_background, "Make no background/ folder")->group(bg);

  // Live.
  auto& l = s.live;
  auto& c = l.commanded;
  const std::string live = "Live sequence";
  sub->add_option(
         "--trajectory", l.trajectory_csv,
         "Drive the live camera by a CSV frame,pan_deg,tilt_deg,focal_px (sparse rows are interpolated)")
      ->group(live);
  sub->add_flag("--commanded", opts->commanded,
                "Drive it by random continuous-move commands (the default without --trajectory), written to "
                "commands.csv")
      ->group(live);
  sub->add_option("--trajectory-fps", l.trajectory_fps, "Frame rate the trajectory's frame numbers count, Hz")
      ->capture_default_str()
      ->group(live);
  sub->add_option("--trajectory-width", l.trajectory_width,
                  "Image width the trajectory's focal lengths refer to, px (scaled to --live-width)")
      ->capture_default_str()
      ->group(live);
  sub->add_option("--frames", l.frames, "Live frames (with --trajectory: at most this many, 0 = all)")
      ->capture_default_str()
      ->group(live);
  sub->add_option("--fps", l.fps, "Live frame rate, Hz")->capture_default_str()->group(live);
  sub->add_option("--live-width", l.width, "Live frame width, px")->capture_default_str()->group(live);
  sub->add_option("--live-height", l.height, "Live frame height, px")->capture_default_str()->group(live);
  sub->add_option("--video-quality", l.video_quality, "MJPG quality of video.avi, 1..100")
      ->capture_default_str()
      ->group(live);
  sub->add_flag("--no-live", opts->no_live, "Make no live/ folder")->group(live);

  const std::string cmd =
      "Commanded moves (law: velocity ramps at constant acceleration to speed * max speed)";
  sub->add_option("--latency", c.latency_s, "Delay from a command to its effect, s")
      ->capture_default_str()
      ->group(cmd);
  sub->add_option("--pan-speed", c.pan_max_speed_deg_s, "Pan speed at command 1, deg/s")
      ->capture_default_str()
      ->group(cmd);
  sub->add_option("--pan-accel", c.pan_accel_deg_s2, "Pan acceleration, deg/s^2")
      ->capture_default_str()
      ->group(cmd);
  sub->add_option("--tilt-speed", c.tilt_max_speed_deg_s, "Tilt speed at command 1, deg/s")
      ->capture_default_str()
      ->group(cmd);
  sub->add_option("--tilt-accel", c.tilt_accel_deg_s2, "Tilt acceleration, deg/s^2")
      ->capture_default_str()
      ->group(cmd);
  sub->add_option("--zoom-speed", c.zoom_max_speed_log_s, "Zoom speed at command 1, d(ln focal)/dt in 1/s")
      ->capture_default_str()
      ->group(cmd);
  sub->add_option("--zoom-accel", c.zoom_accel_log_s2, "Zoom acceleration, 1/s^2 on ln focal")
      ->capture_default_str()
      ->group(cmd);
  sub->add_option("--start-pan", c.start_pan_deg, "Start pan, deg")->capture_default_str()->group(cmd);
  sub->add_option("--start-tilt", c.start_tilt_deg, "Start tilt, deg")->capture_default_str()->group(cmd);
  sub->add_option("--start-focal", c.start_focal_px, "Start focal length, px")
      ->capture_default_str()
      ->group(cmd);
  sub->add_option("--move-pan-min", c.pan_min_deg, "Moves stay right of this pan, deg")
      ->capture_default_str()
      ->group(cmd);
  sub->add_option("--move-pan-max", c.pan_max_deg, "Moves stay left of this pan, deg")
      ->capture_default_str()
      ->group(cmd);
  sub->add_option("--move-tilt-min", c.tilt_min_deg, "Lowest tilt, deg")->capture_default_str()->group(cmd);
  sub->add_option("--move-tilt-max", c.tilt_max_deg, "Highest tilt, deg")->capture_default_str()->group(cmd);
  sub->add_option("--focal-min", c.focal_min_px, "Widest zoom, focal px")->capture_default_str()->group(cmd);
  sub->add_option("--focal-max", c.focal_max_px, "Longest zoom, focal px")->capture_default_str()->group(cmd);

  // Occluders.
  auto& occ = s.occluders;
  const std::string oc = "Occluders";
  sub->add_option("--people", occ.people_per_frame, "People per background frame")
      ->capture_default_str()
      ->group(oc);
  sub->add_option("--cars", occ.cars_per_frame, "Cars per background frame")
      ->capture_default_str()
      ->group(oc);
  sub->add_option("--live-people", occ.live_people, "People walking through the live sequence")
      ->capture_default_str()
      ->group(oc);
  sub->add_option("--live-cars", occ.live_cars, "Cars driving through the live sequence")
      ->capture_default_str()
      ->group(oc);
  sub->add_option("--camera-height", occ.ground_height_m,
                  "Camera height above the ground the occluders stand on, m")
      ->capture_default_str()
      ->group(oc);

  // Realism.
  auto& r = s.realism;
  const std::string re = "Realism";
  sub->add_option("--exposure", r.exposure_s, "Exposure time for motion blur, s (0 = none)")
      ->capture_default_str()
      ->group(re);
  sub->add_option("--max-subframes", r.max_subframes, "Most sub-frame renders averaged per blurred frame")
      ->capture_default_str()
      ->group(re);
  sub->add_option("--read-noise", r.read_noise, "Sensor read noise, std. dev. in 8-bit levels")
      ->capture_default_str()
      ->group(re);
  sub->add_option("--shot-noise", r.shot_noise, "Signal-dependent noise: variance += this * level")
      ->capture_default_str()
      ->group(re);
  sub->add_option("--gain-drift", r.gain_drift, "Amplitude of the slow live brightness drift (0.04 = 4 %)")
      ->capture_default_str()
      ->group(re);
  sub->add_option("--k1", r.distortion.k1, "Lens distortion k1 (OpenCV model; recorded in scene.json)")
      ->capture_default_str()
      ->group(re);
  sub->add_option("--k2", r.distortion.k2, "Lens distortion k2")->capture_default_str()->group(re);
  sub->add_option("--p1", r.distortion.p1, "Lens distortion p1")->capture_default_str()->group(re);
  sub->add_option("--p2", r.distortion.p2, "Lens distortion p2")->capture_default_str()->group(re);
  sub->add_option("--k3", r.distortion.k3, "Lens distortion k3")->capture_default_str()->group(re);
  sub->add_option(
         "--supersample", r.supersample,
         "Samples per axis per pixel (0 = automatic: enough where a view is wider than the panorama's "
         "resolution)")
      ->capture_default_str()
      ->group(re);

  sub->callback([opts] { Run(*opts); });
}

} // namespace

PTZMR_REGISTER_COMMAND(AddSynthCommand, 70);
