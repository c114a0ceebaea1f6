// The data set files of CONVENTIONS §3 and the poses file of §4, as typed rows. Readers check
// columns and numbers and throw Error with file:line on bad input; writers write atomically.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace ptzmr {

// background/views.csv: view,file,pan_deg,tilt_deg,focal_px (readings may be empty).
struct ViewRow {
  std::string view;
  std::string file;
  std::optional<double> pan_deg, tilt_deg, focal_px;
};
std::vector<ViewRow> ReadViews(const std::filesystem::path& views_csv);
void WriteViews(const std::filesystem::path& views_csv, const std::vector<ViewRow>& rows);

// background/truth.csv (view,pan_deg,tilt_deg,focal_px) and a map's --poses-out file of the same form.
struct ViewPoseRow {
  std::string view;
  double pan_deg = 0.0, tilt_deg = 0.0, focal_px = 0.0;
};
std::vector<ViewPoseRow> ReadViewPoses(const std::filesystem::path& csv);
void WriteViewPoses(const std::filesystem::path& csv, const std::vector<ViewPoseRow>& rows);

// live/frames.csv: frame,t_s.
struct FrameTimeRow {
  long long frame = 0;
  double t_s = 0.0;
};
std::vector<FrameTimeRow> ReadFrameTimes(const std::filesystem::path& csv);
void WriteFrameTimes(const std::filesystem::path& csv, const std::vector<FrameTimeRow>& rows);

// live/commands.csv: t_s,pan_speed,tilt_speed,zoom_speed (normalized −1..1; all zero = stop).
struct CommandRow {
  double t_s = 0.0;
  double pan_speed = 0.0, tilt_speed = 0.0, zoom_speed = 0.0;
};
std::vector<CommandRow> ReadCommands(const std::filesystem::path& csv);
void WriteCommands(const std::filesystem::path& csv, const std::vector<CommandRow>& rows);

// Frame poses: live/truth.csv (frame,t_s,pan_deg,tilt_deg,focal_px) and the tracker's poses.csv
// (the same plus inliers,status). Status is one of tracked, predicted, lost.
enum class PoseStatus { kTracked, kPredicted, kLost };
const char* PoseStatusName(PoseStatus status);
std::optional<PoseStatus> ParsePoseStatus(const std::string& name);

struct FramePoseRow {
  long long frame = 0;
  double t_s = 0.0;
  double pan_deg = 0.0, tilt_deg = 0.0, focal_px = 0.0;
  int inliers = 0;                            // poses.csv only
  PoseStatus status = PoseStatus::kTracked;  // poses.csv only (truth rows count as tracked)
};
// Reads either form; the inliers and status columns are optional (truth files lack them).
std::vector<FramePoseRow> ReadFramePoses(const std::filesystem::path& csv);
void WriteTruthPoses(const std::filesystem::path& csv, const std::vector<FramePoseRow>& rows);
void WritePoses(const std::filesystem::path& csv, const std::vector<FramePoseRow>& rows);

// A trajectory like ../shared/data/trajectories/*.csv: frame,pan_deg,tilt_deg,focal_px.
struct TrajectoryRow {
  long long frame = 0;
  double pan_deg = 0.0, tilt_deg = 0.0, focal_px = 0.0;
};
std::vector<TrajectoryRow> ReadTrajectory(const std::filesystem::path& csv);

}  // namespace ptzmr
