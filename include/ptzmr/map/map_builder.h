// The map builder (`ptzmr map`): background views → poses → seamless panorama → key-ray map.
//
//   stage 1  one background per view from its frames (background.h, MedianBackground)
//   stage 2  SIFT on every background, pairwise rotations, global bundle adjustment (view_graph.h);
//            views left out of it (too few features, no verified pair) but with readings are then
//            aligned photometrically against the posed views (photometric_align.h)
//   stage 2b backgrounds by consensus with the neighbouring views (consensus.h), for the panorama
//   stage 3  the equirectangular panorama at the poses (panorama.h, ComposePanorama)
//   stage 4  the key-ray map of all features at the poses (keyray_map.h, KeyRayMap::Build)
//
// Views that cannot be posed (featureless, no overlap, another connected group) are left out and
// listed with the reason; unreadable or missing files named in views.csv are errors.
#pragma once

#include "ptzmr/features/sift.h"
#include "ptzmr/map/background.h"
#include "ptzmr/map/consensus.h"
#include "ptzmr/map/keyray_map.h"
#include "ptzmr/map/map_file.h"
#include "ptzmr/map/panorama.h"
#include "ptzmr/map/photometric_align.h"
#include "ptzmr/map/view_graph.h"

#include <filesystem>
#include <string>
#include <vector>

namespace ptzmr {

struct MapBuildOptions {
  MedianBackgroundOptions background;
  SiftOptions sift;
  ViewPosesOptions poses;
  PanoramaOptions panorama;
  KeyRayBuildOptions keyrays;
  ConsensusOptions consensus;
  PhotometricAlignOptions photometric;
  bool photometric_posing = true;    // stage 2: left-out views with readings by direct alignment
  bool consensus_backgrounds = true; // stage 2b (frames are read a second time)
  bool make_panorama = true;         // stage 3 (the map is usable for tracking without it)
  bool quiet = true;                 // no progress output
  // Stage 2 detects on the backgrounds resized by pose_detection_scale, but never below
  // pose_detection_min_width pixels across: its matches are refined at full resolution by patch
  // alignment (match_refine.h), so the poses keep their accuracy at a quarter of SIFT's cost. Stage 4
  // (key-rays) detects at full resolution with `sift` (the tracker matches against those).
  double pose_detection_scale = 0.5;
  int pose_detection_min_width = 320;
  int num_threads = 0; // SIFT over views in parallel; 0 = hardware concurrency

  // SIFT of the map: low-texture views are detected again at a lower contrast threshold (sift.h),
  // so that views of sky over a thin band of land still verify their pairs.
  MapBuildOptions() { sift.low_texture_features = 500; }
  void Check() const;
};

struct MapBuildTimings {
  double load_s = 0.0;          // reading the frames
  double background_s = 0.0;    // stage 1
  double features_s = 0.0;      // SIFT of stage 2 and of stage 4 (full resolution)
  double pose_features_s = 0.0; // of which stage 2
  double pairwise_s = 0.0;      // stage 2: matching and pairwise rotations
  double refine_s = 0.0;        // stage 2: match refinement
  double bundle_s = 0.0;        // stage 2: bundle adjustment
  double photometric_s = 0.0;   // stage 2: photometric posing of left-out views
  double consensus_s = 0.0;     // stage 2b
  double panorama_s = 0.0;      // stage 3
  double keyrays_s = 0.0;       // stage 4
  double total_s = 0.0;
};

struct MapBuildReport {
  PtzMap map;                             // the posed views only
  std::vector<std::string> dropped_views; // "name: reason", in views.csv order
  std::vector<std::string> view_names;    // every view of views.csv, in order of first appearance
  ViewPosesReport poses;                  // indexed like view_names
  PhotometricPosingReport photometric;    // views posed by direct alignment (part of poses.kept)
  KeyRayBuildStats keyray_stats;
  int num_frames = 0;
  MapBuildTimings timings;
};

// The SIFT options of stage 2 for views `image_width` pixels across (options.sift at the pose
// detection scale; see MapBuildOptions).
SiftOptions PoseSiftOptions(const MapBuildOptions& options, int image_width);

// Builds the map from DATASET/background (views.csv and its frames). Throws Error on bad input (a
// missing or unreadable views.csv or frame, frames of different sizes, fewer than two poseable views).
MapBuildReport BuildMap(const std::filesystem::path& views_dir, const MapBuildOptions& options);

} // namespace ptzmr
