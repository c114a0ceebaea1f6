#include "ptzmr/io/dataset.h"

#include "ptzmr/io/csv.h"
#include "ptzmr/util/error.h"

namespace ptzmr {
namespace {

void AddOptional(CsvWriter& w, const std::optional<double>& v) {
  if (v) {
    w.Add(*v);
  } else {
    w.AddEmpty();
  }
}

}  // namespace

std::vector<ViewRow> ReadViews(const std::filesystem::path& path) {
  const CsvTable t = CsvTable::Read(path);
  t.RequireColumns({"view", "file", "pan_deg", "tilt_deg", "focal_px"});
  std::vector<ViewRow> rows(t.rows());
  for (std::size_t i = 0; i < t.rows(); ++i) {
    rows[i].view = t.Text(i, "view");
    rows[i].file = t.Text(i, "file");
    if (rows[i].view.empty() || rows[i].file.empty())
      throw Error(t.source() + ":" + std::to_string(t.line_of_row(i)) + ": empty view or file");
    rows[i].pan_deg = t.OptionalNumber(i, "pan_deg");
    rows[i].tilt_deg = t.OptionalNumber(i, "tilt_deg");
    rows[i].focal_px = t.OptionalNumber(i, "focal_px");
  }
  return rows;
}

void WriteViews(const std::filesystem::path& path, const std::vector<ViewRow>& rows) {
  CsvWriter w({"view", "file", "pan_deg", "tilt_deg", "focal_px"});
  for (const auto& r : rows) {
    w.Add(r.view).Add(r.file);
    AddOptional(w, r.pan_deg);
    AddOptional(w, r.tilt_deg);
    AddOptional(w, r.focal_px);
    w.EndRow();
  }
  w.Write(path);
}

std::vector<ViewPoseRow> ReadViewPoses(const std::filesystem::path& path) {
  const CsvTable t = CsvTable::Read(path);
  t.RequireColumns({"view", "pan_deg", "tilt_deg", "focal_px"});
  std::vector<ViewPoseRow> rows(t.rows());
  for (std::size_t i = 0; i < t.rows(); ++i) {
    rows[i] = {t.Text(i, "view"), t.Number(i, "pan_deg"), t.Number(i, "tilt_deg"), t.Number(i, "focal_px")};
  }
  return rows;
}

void WriteViewPoses(const std::filesystem::path& path, const std::vector<ViewPoseRow>& rows) {
  CsvWriter w({"view", "pan_deg", "tilt_deg", "focal_px"});
  for (const auto& r : rows) {
    w.Add(r.view).Add(r.pan_deg).Add(r.tilt_deg).Add(r.focal_px);
    w.EndRow();
  }
  w.Write(path);
}

std::vector<FrameTimeRow> ReadFrameTimes(const std::filesystem::path& path) {
  const CsvTable t = CsvTable::Read(path);
  t.RequireColumns({"frame", "t_s"});
  std::vector<FrameTimeRow> rows(t.rows());
  for (std::size_t i = 0; i < t.rows(); ++i) rows[i] = {t.Integer(i, "frame"), t.Number(i, "t_s")};
  return rows;
}

void WriteFrameTimes(const std::filesystem::path& path, const std::vector<FrameTimeRow>& rows) {
  CsvWriter w({"frame", "t_s"});
  for (const auto& r : rows) {
    w.Add(r.frame).Add(r.t_s);
    w.EndRow();
  }
  w.Write(path);
}

std::vector<CommandRow> ReadCommands(const std::filesystem::path& path) {
  const CsvTable t = CsvTable::Read(path);
  t.RequireColumns({"t_s", "pan_speed", "tilt_speed", "zoom_speed"});
  std::vector<CommandRow> rows(t.rows());
  for (std::size_t i = 0; i < t.rows(); ++i) {
    rows[i] = {t.Number(i, "t_s"), t.Number(i, "pan_speed"), t.Number(i, "tilt_speed"),
               t.Number(i, "zoom_speed")};
    for (double s : {rows[i].pan_speed, rows[i].tilt_speed, rows[i].zoom_speed})
      if (s < -1.0 || s > 1.0)
        throw Error(t.source() + ":" + std::to_string(t.line_of_row(i)) + ": speed outside -1..1");
  }
  return rows;
}

void WriteCommands(const std::filesystem::path& path, const std::vector<CommandRow>& rows) {
  CsvWriter w({"t_s", "pan_speed", "tilt_speed", "zoom_speed"});
  for (const auto& r : rows) {
    w.Add(r.t_s).Add(r.pan_speed).Add(r.tilt_speed).Add(r.zoom_speed);
    w.EndRow();
  }
  w.Write(path);
}

const char* PoseStatusName(PoseStatus status) {
  switch (status) {
    case PoseStatus::kTracked: return "tracked";
    case PoseStatus::kPredicted: return "predicted";
    case PoseStatus::kLost: return "lost";
  }
  return "lost";
}

std::optional<PoseStatus> ParsePoseStatus(const std::string& name) {
  if (name == "tracked") return PoseStatus::kTracked;
  if (name == "predicted") return PoseStatus::kPredicted;
  if (name == "lost") return PoseStatus::kLost;
  return std::nullopt;
}

std::vector<FramePoseRow> ReadFramePoses(const std::filesystem::path& path) {
  const CsvTable t = CsvTable::Read(path);
  t.RequireColumns({"frame", "t_s", "pan_deg", "tilt_deg", "focal_px"});
  const bool has_status = t.HasColumn("status");
  std::vector<FramePoseRow> rows(t.rows());
  for (std::size_t i = 0; i < t.rows(); ++i) {
    FramePoseRow& r = rows[i];
    r.frame = t.Integer(i, "frame");
    r.t_s = t.Number(i, "t_s");
    r.pan_deg = t.Number(i, "pan_deg");
    r.tilt_deg = t.Number(i, "tilt_deg");
    r.focal_px = t.Number(i, "focal_px");
    if (t.HasColumn("inliers")) r.inliers = static_cast<int>(t.Integer(i, "inliers"));
    if (has_status) {
      const auto status = ParsePoseStatus(t.Text(i, "status"));
      if (!status)
        throw Error(t.source() + ":" + std::to_string(t.line_of_row(i)) + ": unknown status '" +
                    t.Text(i, "status") + "' (tracked, predicted or lost)");
      r.status = *status;
    }
  }
  return rows;
}

void WriteTruthPoses(const std::filesystem::path& path, const std::vector<FramePoseRow>& rows) {
  CsvWriter w({"frame", "t_s", "pan_deg", "tilt_deg", "focal_px"});
  for (const auto& r : rows) {
    w.Add(r.frame).Add(r.t_s).Add(r.pan_deg).Add(r.tilt_deg).Add(r.focal_px);
    w.EndRow();
  }
  w.Write(path);
}

void WritePoses(const std::filesystem::path& path, const std::vector<FramePoseRow>& rows) {
  CsvWriter w({"frame", "t_s", "pan_deg", "tilt_deg", "focal_px", "inliers", "status"});
  for (const auto& r : rows) {
    w.Add(r.frame).Add(r.t_s).Add(r.pan_deg).Add(r.tilt_deg).Add(r.focal_px).Add(r.inliers);
    w.Add(std::string(PoseStatusName(r.status)));
    w.EndRow();
  }
  w.Write(path);
}

std::vector<TrajectoryRow> ReadTrajectory(const std::filesystem::path& path) {
  const CsvTable t = CsvTable::Read(path);
  t.RequireColumns({"frame", "pan_deg", "tilt_deg", "focal_px"});
  std::vector<TrajectoryRow> rows(t.rows());
  for (std::size_t i = 0; i < t.rows(); ++i) {
    rows[i] = {t.Integer(i, "frame"), t.Number(i, "pan_deg"), t.Number(i, "tilt_deg"), t.Number(i, "focal_px")};
    if (i > 0 && rows[i].frame <= rows[i - 1].frame)
      throw Error(t.source() + ":" + std::to_string(t.line_of_row(i)) + ": frame numbers must increase");
    if (rows[i].focal_px <= 0.0)
      throw Error(t.source() + ":" + std::to_string(t.line_of_row(i)) + ": focal_px must be positive");
  }
  if (rows.empty()) throw Error(t.source() + ": no rows");
  return rows;
}

}  // namespace ptzmr
