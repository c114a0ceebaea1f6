// `ptzmr synth`: synthetic PTZ data sets with exact ground truth in the layout of CONVENTIONS §3,
// rendered from any equirectangular panorama.
//
//   DATASET/scene.json            the options used, the intrinsics (and distortion) and the motion law
//   DATASET/background/views.csv  view,file,pan_deg,tilt_deg,focal_px   (noisy readings, maybe empty)
//   DATASET/background/truth.csv  view,pan_deg,tilt_deg,focal_px        (the poses rendered)
//   DATASET/background/*.jpg|png  frames_per_view frames per view, with moving occluders
//   DATASET/live/video.avi        MJPG
//   DATASET/live/frames.csv       frame,t_s  (t_s = middle of the frame's exposure)
//   DATASET/live/commands.csv     t_s,pan_speed,tilt_speed,zoom_speed   (commanded moves only)
//   DATASET/live/truth.csv        frame,t_s,pan_deg,tilt_deg,focal_px   (the pose at t_s)
//
// Truth is exact to the model: a frame is the panorama sampled through the camera model at the truth
// pose (averaged over the exposure when it moves), before occluders, noise and compression are added.
#pragma once

#include "ptzmr/geometry/distortion.h"
#include "ptzmr/io/dataset.h"

#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace ptzmr {

// People- and car-sized shapes standing on the ground plane (camera ground_height_m above it), drawn
// over the rendered views (without depth: keep them nearer than the scene's structures; the built-in
// scene's buildings stand 25 m and more away). In the background each frame of a view places them anew
// (they move between frames); in the live sequence they walk (5 m) or drive (12 m) back and forth.
struct OccluderOptions {
  int people_per_frame = 4; // background, per frame
  int cars_per_frame = 2;   // background, per frame
  int live_people = 3;      // live sequence, for the whole sequence
  int live_cars = 1;
  double ground_height_m = 6.0; // camera height above the ground
  double min_distance_m = 8.0;  // occluders stand between these ground distances
  double max_distance_m = 22.0;

  void Check() const;
};

struct BackgroundOptions {
  // The region the grid covers (view edges, not centres), degrees. A pan range of 360° or more wraps.
  double pan_min_deg = -90.0, pan_max_deg = 90.0;
  double tilt_min_deg = -45.0, tilt_max_deg = 25.0;
  double focal_px = 900.0;
  int width = 1280, height = 720;
  double overlap = 0.5; // fraction of a view's field of view shared with its neighbour
  int frames_per_view = 3;
  // Readings written to views.csv: truth + N(0, σ); focal reading = truth · (1 + N(0, σ_rel)).
  double pan_noise_deg = 0.5, tilt_noise_deg = 0.5, focal_noise_rel = 0.03;
  double empty_reading_fraction = 0.0; // each reading field of a view is empty with this probability
  bool png = false;                    // PNG (lossless) instead of JPEG frames
  int jpeg_quality = 92;

  void Check() const;
};

// Commanded moves (ONVIF continuous move, CONVENTIONS §3 commands.csv). The motion law, per axis
// (pan and tilt in degrees, zoom in ln focal):
//   a command u ∈ [−1, 1] sent at t takes effect at t + latency_s; from then the axis velocity v moves
//   linearly toward the target u · max_speed at the constant rate max_accel (|dv/dt| = max_accel until
//   v reaches the target), then cruises; a stop (u = 0) decelerates the same way. Position is the
//   exact integral of v (piecewise quadratic). The schedule keeps tilt and focal inside their limits;
//   positions are also clamped to them.
// So one axis has three parameters (latency, max speed, max acceleration); scene.json records them.
struct CommandedMoveOptions {
  double latency_s = 0.08;
  double pan_max_speed_deg_s = 40.0, pan_accel_deg_s2 = 80.0;
  double tilt_max_speed_deg_s = 20.0, tilt_accel_deg_s2 = 40.0;
  double zoom_max_speed_log_s = 0.6, zoom_accel_log_s2 = 1.5;                // d(ln f)/dt at |u| = 1
  double start_pan_deg = 0.0, start_tilt_deg = -8.0, start_focal_px = 850.0; // px of the live frame
  // The moves stay inside this box (commands are chosen so; the limits also clamp).
  double pan_min_deg = -50.0, pan_max_deg = 50.0;
  double tilt_min_deg = -20.0, tilt_max_deg = 3.0;
  double focal_min_px = 700.0, focal_max_px = 1650.0;
  double move_min_s = 0.6, move_max_s = 2.0;   // duration of one move
  double pause_min_s = 0.2, pause_max_s = 0.8; // stopped between moves

  void Check() const;
};

struct LiveOptions {
  int width = 960, height = 540;
  double fps = 25.0;
  int frames = 200; // commanded: number of frames; trajectory: at most this many (0 = all)
  // Trajectory mode: a CSV frame,pan_deg,tilt_deg,focal_px (like ../shared/data/trajectories/*.csv).
  // Its frame numbers count frames at trajectory_fps; rows may be sparse (every 10th frame): poses in
  // between are interpolated (Catmull-Rom on unwrapped pan, tilt and ln focal; exact at the rows).
  // Its focal lengths are pixels of an image trajectory_width wide, scaled by width / trajectory_width.
  std::filesystem::path trajectory_csv; // empty = commanded moves
  double trajectory_fps = 30.0;
  int trajectory_width = 1280;
  CommandedMoveOptions commanded;
  int video_quality = 90; // MJPG quality 1..100

  void Check() const;
};

struct RealismOptions {
  double exposure_s = 1.0 / 100.0; // motion blur: sub-frame renders averaged across the exposure
  int max_subframes = 8;           // sub-frames are chosen so consecutive ones move ≤ 1.5 px
  double read_noise = 1.5;         // Gaussian sensor noise, 8-bit levels (σ at black)
  double shot_noise = 0.04;        // signal-dependent part: σ² = read² + shot_noise · level
  double gain_drift = 0.04;        // slow relative brightness drift amplitude in the live sequence
  LensDistortion distortion;       // applied to every view (recorded in scene.json); default none
  int supersample = 0;             // ViewRenderOptions::supersample (0 = automatic)

  void Check() const;
};

struct SynthOptions {
  BackgroundOptions background;
  LiveOptions live;
  OccluderOptions occluders;
  RealismOptions realism;
  bool make_background = true;
  bool make_live = true;
  std::uint32_t seed = 1;
  bool quiet = false;                    // no progress output
  std::string panorama_name = "builtin"; // recorded in scene.json

  void Check() const;
};

// Renders the data set into out_dir, built under a temporary name and renamed into place at the end
// (AtomicDirectory): on any error nothing is left at out_dir (an existing out_dir is replaced only on
// success). Throws Error on bad options, a bad panorama or trajectory, or an unwritable folder.
void SynthesizeDataset(const cv::Mat& panorama, const std::filesystem::path& out_dir,
                       const SynthOptions& options);

// --- Pieces, public for tests and for other tools ---

// The background grid: one truth pose per view, rows from top (high tilt) to bottom, left to right.
struct GridView {
  std::string name; // "v000", "v001", ...
  double pan_deg = 0.0, tilt_deg = 0.0, focal_px = 0.0;
};
std::vector<GridView> BackgroundGrid(const BackgroundOptions& options);

// A live pose sampled at time t_s (pan wrapped to (−180°, 180°]).
struct TimedPose {
  double t_s = 0.0;
  double pan_deg = 0.0, tilt_deg = 0.0, focal_px = 0.0;
};

// Trajectory interpolation (see LiveOptions): rows sorted by frame, at least two, increasing
// frames; t_s = (frame − first frame) / fps; focal multiplied by focal_scale.
class TrajectoryInterpolator {
public:
  TrajectoryInterpolator(const std::vector<TrajectoryRow>& rows, double fps, double focal_scale);
  TimedPose At(double t_s) const; // clamped to [0, duration]
  double duration_s() const;

private:
  std::vector<double> t_s_, pan_deg_, tilt_deg_, log_focal_;
};

// The commanded-move law of CommandedMoveOptions: the pose at any time for a list of commands.
class CommandedMotion {
public:
  CommandedMotion(const CommandedMoveOptions& options, std::vector<CommandRow> commands);
  TimedPose At(double t_s) const;
  const std::vector<CommandRow>& commands() const { return commands_; }

private:
  CommandedMoveOptions options_;
  std::vector<CommandRow> commands_;
};

// A random command schedule of moves and stops over [0, duration_s] that keeps the pose inside the
// box: each move is simulated with the law and an axis that would leave the box is reversed or dropped.
std::vector<CommandRow> MakeCommandSchedule(const CommandedMoveOptions& options, double duration_s,
                                            std::uint32_t seed);

} // namespace ptzmr
