// A 3D view of calibration board poses and cameras as an SVG picture (orthographic projection seen
// from above, behind and to the left of the cameras; painter's order), with the camera frame's axes,
// a scale bar and a legend.
#pragma once

#include "ptzmr/calib/chessboard.h"
#include "ptzmr/calib/pinhole.h"

#include <string>
#include <vector>

namespace ptzmr::calib {

struct BoardView3dCamera {
  Rigid3d world_from_cam = Rigid3d::Identity(); // world = the first camera's frame
  PinholeCamera camera;                         // for the frustum's shape
  std::string name;
};

// Boards given as cam_from_board of the first camera (= world_from_board).
std::string RenderBoardPoses3d(const std::vector<BoardView3dCamera>& cameras,
                               const std::vector<Rigid3d>& world_from_boards, const ChessboardSpec& board,
                               int width_px = 640, int height_px = 480);

} // namespace ptzmr::calib
