// The built-in scene: a procedurally generated 360° environment, so demos and tests run on a fresh
// machine with nothing downloaded. Everything is computed from rays of the mount frame (a small ray
// caster), so the panorama has no seam at pan ±180° and no distortion at the poles:
//   - sky with a horizon haze gradient and soft fBm clouds (few features, as real skies);
//   - a ring of distant hills whose skyline and rock strata are periodic noise in pan;
//   - buildings (vertical facades at 25–160 m) with windows, doors, floors and roof lines: corners at
//     many scales;
//   - the ground plane 6 m below the camera: a paved plaza (radius 9 m) of tiles, two roads with
//     markings, grass and earth fBm, pebbles and boulders; every texture is band-limited to what a
//     panorama pixel resolves (octaves fade with the pixel's ground footprint), and distance haze
//     fades it toward the horizon, so the panorama is not aliased.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>

namespace ptzmr {

// A width × width/2 equirectangular BGR image (CV_8UC3) of the scene, deterministic from the seed
// (the same seed and width give the same pixels with the same build). width must be even and at least
// 256. About 4 s of CPU time at 4096 (spread over cv::parallel_for_ threads).
cv::Mat MakeBuiltinPanorama(int width = 4096, std::uint32_t seed = 1);

} // namespace ptzmr
