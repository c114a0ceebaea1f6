#include "hugin_runner.h"

#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/util/error.h"

#include <Eigen/Core>
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <sstream>
#include <sys/resource.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

namespace ptzmr::bench {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// Sign of Hugin's roll about the camera's optical axis (OpenCV camera axes, y down). Checked on the
// 10-view set with multirow positions anchored at image 0 (rolls up to 4.7° in that tilted gauge): +1
// gives 0.008° median pan error after the global rotation, -1 gives 0.29° and 2.4° in tilt.
constexpr double kHuginRollSign = 1.0;

double Seconds(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

double ChildrenCpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_CHILDREN, &usage);
  const auto sec = [](const timeval& t) {
    return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec);
  };
  return sec(usage.ru_utime) + sec(usage.ru_stime);
}

fs::path FindOnPath(const std::string& tool) {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "/usr/bin:/bin");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    const fs::path candidate = fs::path(dir.empty() ? "." : dir) / tool;
    if (access(candidate.c_str(), X_OK) == 0)
      return candidate;
  }
  return {};
}

// A fresh folder under the system's temporary directory, removed with everything in it on scope exit.
class TempDir {
public:
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "ptzmr_hugin_XXXXXX").string();
    Require(mkdtemp(pattern.data()) != nullptr, "cannot create a temporary folder for Hugin");
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const fs::path& path() const { return path_; }

private:
  fs::path path_;
};

struct ToolRun {
  bool ok = false;
  std::string failure; // "cpfind exited with status 1 (see its log)" etc.
  double seconds = 0.0;
};

// Runs `exe args...` in `dir` with stdout and stderr into dir/<tool>.log, in a process group of its own
// so a timeout kills it with all its children. Everything the child does before exec is prepared here
// (fork in a threaded program: only async-signal-safe calls in the child).
ToolRun RunTool(const fs::path& exe, const std::vector<std::string>& args, const fs::path& dir,
                double timeout_s) {
  ToolRun run;
  const std::string tool = exe.filename().string();
  const std::string log = (dir / (tool + ".log")).string();
  std::vector<std::string> storage{exe.string()};
  storage.insert(storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& s : storage)
    argv.push_back(s.data());
  argv.push_back(nullptr);
  const auto start = Clock::now();
  const pid_t pid = fork();
  if (pid < 0) {
    run.failure = tool + ": cannot fork";
    return run;
  }
  if (pid == 0) {
    setpgid(0, 0);
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd < 0 || chdir(dir.c_str()) != 0)
      _exit(127);
    dup2(fd, STDOUT_FILENO);
    dup2(fd, STDERR_FILENO);
    close(fd);
    const int null_fd = open("/dev/null", O_RDONLY);
    if (null_fd >= 0)
      dup2(null_fd, STDIN_FILENO);
    execv(argv[0], argv.data());
    _exit(127);
  }
  setpgid(pid, pid); // also here, so the group exists before a timeout could kill it
  int status = 0;
  for (;;) {
    const pid_t done = waitpid(pid, &status, WNOHANG);
    if (done == pid)
      break;
    if (done < 0 && errno != EINTR) {
      run.failure = tool + ": lost its process";
      return run;
    }
    if (Seconds(start) > timeout_s) {
      kill(-pid, SIGKILL);
      waitpid(pid, &status, 0);
      run.seconds = Seconds(start);
      char text[160];
      std::snprintf(text, sizeof text, "%s timed out after %.0f s (killed)", tool.c_str(), timeout_s);
      run.failure = text;
      return run;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  run.seconds = Seconds(start);
  run.ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
  if (!run.ok)
    run.failure = tool + (WIFEXITED(status) ? " exited with status " + std::to_string(WEXITSTATUS(status))
                                            : std::string(" was killed by a signal"));
  return run;
}

// --- The .pto project file (Hugin's PTScript dialect) ---------------------------------------------
// Image lines: `i w640 h360 f0 v56.1 Ra0 ... r0.01 p-4.7 y-47.0 ... n"img_0003.png"`: space-separated
// tokens, each a variable name (letters) directly followed by its value; a value `=K` links the
// variable to image K's (pto_gen links v of all images of one lens). y, p, r are yaw (positive to the
// right), pitch (positive up) and roll in degrees; v the horizontal field of view in degrees of an f0
// (rectilinear) image of width w. Control point lines: `c n0 N1 x12.3 y45.6 X78.9 Y10.1 t0`: a point
// of image n matched to one of image N.
struct PtoImage {
  int width = 0;
  double yaw_deg = 0.0, pitch_deg = 0.0, roll_deg = 0.0, hfov_deg = 0.0;
  int hfov_link = -1; // v=K
  std::string file;
};

struct PtoProject {
  std::vector<PtoImage> images;
  std::vector<std::pair<int, int>> control_point_pairs;
};

// Token `name value` of a .pto line → value for the exact name, or empty.
std::optional<std::string> PtoValue(const std::string& line, const std::string& name) {
  std::istringstream tokens(line);
  std::string token;
  tokens >> token; // line type
  while (tokens >> token) {
    if (token.rfind("n\"", 0) == 0) // the file name (quoted, may hold spaces) ends the useful part
      break;
    std::size_t letters = 0;
    while (letters < token.size() && std::isalpha(static_cast<unsigned char>(token[letters])))
      ++letters;
    if (token.compare(0, letters, name) == 0 && letters == name.size())
      return token.substr(letters);
  }
  return std::nullopt;
}

double PtoNumber(const std::string& line, const std::string& name) {
  const auto value = PtoValue(line, name);
  Require(value && !value->empty() && (*value)[0] != '=',
          "Hugin project: no value of " + name + " in: " + line);
  return std::stod(*value);
}

PtoProject ReadPto(const fs::path& file) {
  std::ifstream in(file);
  Require(in.good(), file.string() + ": cannot read Hugin's project");
  PtoProject project;
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("i ", 0) == 0) {
      PtoImage image;
      image.width = static_cast<int>(PtoNumber(line, "w"));
      image.yaw_deg = PtoNumber(line, "y");
      image.pitch_deg = PtoNumber(line, "p");
      image.roll_deg = PtoNumber(line, "r");
      const auto v = PtoValue(line, "v");
      Require(v && !v->empty(), "Hugin project: an image without hfov: " + line);
      if ((*v)[0] == '=')
        image.hfov_link = std::stoi(v->substr(1));
      else
        image.hfov_deg = std::stod(*v);
      const std::size_t quote = line.find("n\"");
      Require(quote != std::string::npos, "Hugin project: an image without file name: " + line);
      image.file = line.substr(quote + 2, line.find('"', quote + 2) - quote - 2);
      project.images.push_back(image);
    } else if (line.rfind("c ", 0) == 0) {
      project.control_point_pairs.emplace_back(static_cast<int>(PtoNumber(line, "n")),
                                               static_cast<int>(PtoNumber(line, "N")));
    }
  }
  for (auto& image : project.images) {
    if (image.hfov_link >= 0) {
      Require(image.hfov_link < static_cast<int>(project.images.size()) &&
                  project.images[static_cast<std::size_t>(image.hfov_link)].hfov_link < 0,
              "Hugin project: a bad hfov link");
      image.hfov_deg = project.images[static_cast<std::size_t>(image.hfov_link)].hfov_deg;
    }
  }
  return project;
}

// Largest set of images connected by control points (union-find); empty without control points.
std::vector<int> BiggestComponent(int num_images, const std::vector<std::pair<int, int>>& pairs) {
  std::vector<int> parent(static_cast<std::size_t>(num_images));
  std::iota(parent.begin(), parent.end(), 0);
  const auto root = [&](int i) {
    while (parent[static_cast<std::size_t>(i)] != i)
      i = parent[static_cast<std::size_t>(i)] =
          parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(i)])];
    return i;
  };
  std::vector<bool> linked(static_cast<std::size_t>(num_images), false);
  for (const auto& [a, b] : pairs) {
    if (a < 0 || b < 0 || a >= num_images || b >= num_images || a == b)
      continue;
    linked[static_cast<std::size_t>(a)] = linked[static_cast<std::size_t>(b)] = true;
    parent[static_cast<std::size_t>(root(a))] = root(b);
  }
  std::vector<int> size(static_cast<std::size_t>(num_images), 0);
  for (int i = 0; i < num_images; ++i)
    if (linked[static_cast<std::size_t>(i)])
      ++size[static_cast<std::size_t>(root(i))];
  const int best = static_cast<int>(std::max_element(size.begin(), size.end()) - size.begin());
  std::vector<int> members;
  for (int i = 0; i < num_images; ++i)
    if (linked[static_cast<std::size_t>(i)] && root(i) == best)
      members.push_back(i);
  return members;
}

// Hugin's yaw/pitch/roll → camera→world rotation in OpenCV's camera axes. Yaw and pitch have the
// signs of CONVENTIONS §1's pan and tilt (checked on synthetic views against truth.csv), and roll
// turns the image about the optical axis first: R = R_y(yaw)·R_x(pitch)·R_z(roll).
cv::detail::CameraParams CameraFromHugin(const PtoImage& image) {
  const double roll = kHuginRollSign * DegToRad(image.roll_deg);
  Eigen::Matrix3d roll_matrix;
  roll_matrix << std::cos(roll), -std::sin(roll), 0, std::sin(roll), std::cos(roll), 0, 0, 0, 1;
  const Eigen::Matrix3d r = MountFromCam(DegToRad(image.yaw_deg), DegToRad(image.pitch_deg)) * roll_matrix;
  cv::detail::CameraParams camera;
  // Rectilinear hfov of an image w pixels wide: f = (w / 2) / tan(v / 2).
  camera.focal = 0.5 * image.width / std::tan(0.5 * DegToRad(image.hfov_deg));
  camera.R = cv::Mat(3, 3, CV_32F);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      camera.R.at<float>(i, j) = static_cast<float>(r(i, j));
  return camera;
}

// Writes `project` plus the control points of `source` between the images `members` (indices into
// `source`, ascending), renumbered to their positions in `members` → `out`.
void KeepControlPoints(const fs::path& source, const std::vector<int>& members, const fs::path& project,
                       const fs::path& out) {
  std::vector<int> position(members.empty() ? 0 : static_cast<std::size_t>(members.back()) + 1, -1);
  for (std::size_t k = 0; k < members.size(); ++k)
    position[static_cast<std::size_t>(members[k])] = static_cast<int>(k);
  const auto renumber = [&](int image) {
    return image >= 0 && image < static_cast<int>(position.size()) ? position[static_cast<std::size_t>(image)]
                                                                   : -1;
  };
  std::ifstream head(project), points(source);
  std::ofstream result(out);
  result << head.rdbuf() << "\n";
  std::string line;
  while (std::getline(points, line)) {
    if (line.rfind("c ", 0) != 0)
      continue;
    const int a = renumber(static_cast<int>(PtoNumber(line, "n")));
    const int b = renumber(static_cast<int>(PtoNumber(line, "N")));
    if (a < 0 || b < 0)
      continue;
    std::istringstream tokens(line);
    std::string token, rewritten;
    while (tokens >> token) {
      if (token.size() > 1 && (token[0] == 'n' || token[0] == 'N') &&
          std::isdigit(static_cast<unsigned char>(token[1])))
        token = token.substr(0, 1) + std::to_string(token[0] == 'n' ? a : b);
      rewritten += (rewritten.empty() ? "" : " ") + token;
    }
    result << rewritten << "\n";
  }
  Require(result.good(), out.string() + ": cannot write");
}

std::string ImageFile(std::size_t index) {
  char name[32];
  std::snprintf(name, sizeof name, "img_%04zu.png", index);
  return name;
}

double HfovDeg(int width, double focal_px) {
  return RadToDeg(2.0 * std::atan(0.5 * width / focal_px));
}

} // namespace

void HuginOptions::Check() const {
  Require(timeout_s > 0.0, "Hugin: the timeout must be positive");
}

HuginReport RunHugin(const std::vector<cv::Mat>& images, const std::vector<std::string>& names,
                     const std::vector<ViewRow>& readings, const HuginOptions& options) {
  options.Check();
  Require(images.size() == names.size() && images.size() == readings.size() && !images.empty(),
          "Hugin: one name and one reading per image");
  HuginReport report;
  std::map<std::string, fs::path> exe;
  for (const char* tool : {"pto_gen", "pto_var", "cpfind", "cpclean", "autooptimiser"}) {
    exe[tool] = FindOnPath(tool);
    if (exe[tool].empty()) {
      report.note = std::string("hugin-tools not installed (no ") + tool + " on PATH)";
      return report;
    }
  }
  report.available = true;

  const TempDir dir;
  const std::size_t n = images.size();
  for (std::size_t i = 0; i < n; ++i)
    Require(cv::imwrite((dir.path() / ImageFile(i)).string(), images[i], {cv::IMWRITE_PNG_COMPRESSION, 1}),
            "Hugin: cannot write " + ImageFile(i));

  bool all_positions = true;
  std::vector<double> focals;
  for (const auto& r : readings) {
    all_positions = all_positions && r.pan_deg && r.tilt_deg;
    if (r.focal_px)
      focals.push_back(*r.focal_px);
  }
  const bool prealigned = options.matching == HuginOptions::Matching::kPrealigned ||
                          (options.matching == HuginOptions::Matching::kAuto && all_positions);
  Require(!prealigned || all_positions, "Hugin: --prealigned needs pan and tilt readings of every view");
  std::sort(focals.begin(), focals.end());
  const int width = images[0].cols;
  // Without any focal reading, 50° (pto_gen's own fallback for images without EXIF data).
  const double common_hfov = focals.empty() ? 50.0 : HfovDeg(width, focals[focals.size() / 2]);
  report.note = prealigned ? "cpfind --prealigned (positions from the readings)" : "cpfind --multirow";

  const auto start = Clock::now();
  const double cpu_start = ChildrenCpuSeconds();
  std::ostringstream stages;
  const auto step = [&](const std::string& tool, const std::vector<std::string>& args) {
    const ToolRun run = RunTool(exe.at(tool), args, dir.path(), options.timeout_s);
    char text[64];
    std::snprintf(text, sizeof text, "%s%s %.3f s", stages.tellp() > 0 ? ", " : "", tool.c_str(),
                  run.seconds);
    stages << text;
    if (!run.ok)
      report.note = run.failure;
    return run.ok;
  };
  const auto finish = [&]() {
    report.seconds = Seconds(start);
    report.cpu_seconds = ChildrenCpuSeconds() - cpu_start;
    report.stages = stages.str();
    return report;
  };

  // pto_gen + pto_var for the views `subset` (input indices) → var<tag>.pto, image k = view subset[k].
  // One starting hfov for all (the median reading, as pto_gen takes one from EXIF), optimised per image
  // when unlinked: Hugin's optimiser stops at a start-dependent point along the weakly determined
  // common focal scale, and from the readings' per-view focal lengths (3 % noise) it ended farther
  // from the truth on the 10-view set (0.034° vs 0.021° median pan error, same control points).
  const auto make_project = [&](const std::vector<std::size_t>& subset, const std::string& tag) {
    std::vector<std::string> gen_args{"-o", "gen" + tag + ".pto", "-f", std::to_string(common_hfov)};
    for (const std::size_t i : subset)
      gen_args.push_back(ImageFile(i));
    if (!step("pto_gen", gen_args))
      return false;
    std::ostringstream set, unlink;
    set.precision(12);
    for (std::size_t k = 0; k < subset.size(); ++k) {
      const auto& r = readings[subset[k]];
      if (prealigned)
        set << (k > 0 ? "," : "") << "y" << k << "=" << *r.pan_deg << ",p" << k << "=" << *r.tilt_deg;
      if (options.per_image_fov && k > 0)
        unlink << (k > 1 ? "," : "") << "v" << k;
    }
    // Optimiser variables y, p, r, v of every image (pto_var leaves the anchor image's position out).
    std::vector<std::string> var_args{"-o", "var" + tag + ".pto", "--opt=y,p,r,v"};
    if (unlink.tellp() > 0)
      var_args.push_back("--unlink=" + unlink.str());
    if (set.tellp() > 0)
      var_args.push_back("--set=" + set.str());
    var_args.push_back("gen" + tag + ".pto");
    return step("pto_var", var_args);
  };

  std::vector<std::size_t> all(n);
  std::iota(all.begin(), all.end(), std::size_t{0});
  std::vector<std::string> cpfind_args{prealigned ? "--prealigned" : "--multirow", "-o", "cp.pto", "var.pto"};
  if (options.full_scale)
    cpfind_args.insert(cpfind_args.begin(), "--fullscale");
  if (!make_project(all, "") || !step("cpfind", cpfind_args))
    return finish();
  const std::vector<int> found =
      BiggestComponent(static_cast<int>(n), ReadPto(dir.path() / "cp.pto").control_point_pairs);
  if (found.empty()) {
    report.note = "cpfind found no control points";
    return finish();
  }
  std::string to_clean = "cp.pto";
  std::vector<std::size_t> subset(found.begin(), found.end());
  if (subset.size() < n) {
    // cpclean skips its whole-panorama check when some image is unconnected, and a Hugin user
    // removes such images: a project of the connected views with cpfind's points between them.
    if (!make_project(subset, "_connected"))
      return finish();
    KeepControlPoints(dir.path() / "cp.pto", found, dir.path() / "var_connected.pto",
                      dir.path() / "cp_connected.pto");
    to_clean = "cp_connected.pto";
  }
  if (!step("cpclean", {"-o", "clean.pto", to_clean}))
    return finish();
  std::string to_optimise = "clean.pto";
  if (!prealigned) { // all positions are 0: pairwise initial yaw/pitch/roll first
    if (!step("autooptimiser", {"-p", "-o", "pairwise.pto", "clean.pto"}))
      return finish();
    to_optimise = "pairwise.pto";
  }
  if (!step("autooptimiser", {"-n", "-o", "optimised.pto", to_optimise}))
    return finish();
  finish();

  const PtoProject project = ReadPto(dir.path() / "optimised.pto");
  Require(project.images.size() == subset.size(), "Hugin: the optimised project lost images");
  report.control_points = static_cast<int>(project.control_point_pairs.size());
  const std::vector<int> members =
      BiggestComponent(static_cast<int>(subset.size()), project.control_point_pairs);
  std::vector<bool> kept(n, false);
  for (const int k : members) {
    const PtoImage& image = project.images[static_cast<std::size_t>(k)];
    // pto_gen keeps the command line's order, but the file names say it for sure.
    std::size_t input = n;
    for (std::size_t i = 0; i < n && input == n; ++i)
      if (image.file == ImageFile(i))
        input = i;
    Require(input < n, "Hugin: an unknown image in its project: " + image.file);
    report.cameras.push_back(CameraFromHugin(image));
    report.indices.push_back(static_cast<int>(input));
    kept[input] = true;
  }
  for (std::size_t i = 0; i < n; ++i)
    if (!kept[i])
      report.unconnected.push_back(names[i]);
  report.ok = true;
  return report;
}

} // namespace ptzmr::bench
