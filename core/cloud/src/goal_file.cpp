#include "tissueguard/cloud/goal_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "tissueguard/cloud/cloud_file.h"
#include "tissueguard/core/error.h"

namespace tissueguard::cloud {

namespace {

constexpr const char* kMarker = "tissueguard-goal/1";

std::string number(double v) {
  std::ostringstream s;
  s.precision(9);
  s << v;
  return s.str();
}

std::vector<double> numbers(const std::string& path, int line, const std::string& key,
                            const std::string& text, std::size_t count) {
  std::istringstream in(text);
  std::vector<double> out;
  std::string tok;
  while (in >> tok) {
    char* end = nullptr;
    const double v = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str() || *end != '\0' || !std::isfinite(v))
      throw FormatError(path + ":" + std::to_string(line) + ": " + key + ": '" + tok.substr(0, 20) +
                        "' is not a finite number");
    out.push_back(v);
  }
  if (out.size() != count)
    throw FormatError(path + ":" + std::to_string(line) + ": " + key + ": expected " +
                      std::to_string(count) + " numbers, got " + std::to_string(out.size()));
  return out;
}

}  // namespace

void save_goal_file(const std::string& path, const GoalFile& g) {
  namespace fs = std::filesystem;
  if (path.size() < 4 || path.compare(path.size() - 4, 4, ".pcd") != 0)
    throw FormatError(path + ": a captured goal is written as .pcd");
  if (fs::exists(path)) throw FormatError(path + ": exists; a captured goal never replaces a file");
  if (g.points_m.cols() == 0) throw FormatError(path + ": the captured view has no points");
  std::ostringstream h;
  h << "# .PCD v0.7 - Point Cloud Data file format\n# " << kMarker << "\n";
  if (!g.frame.empty()) h << "# frame: " << g.frame << "\n";
  for (const auto& p : g.grasps_m)
    h << "# grasp_m: " << number(p.x()) << " " << number(p.y()) << " " << number(p.z()) << "\n";
  if (g.start_pose) {
    const Pose& s = *g.start_pose;
    h << "# start_pose: " << number(s.position_m.x()) << " " << number(s.position_m.y()) << " "
      << number(s.position_m.z()) << " " << number(s.orientation.x()) << " "
      << number(s.orientation.y()) << " " << number(s.orientation.z()) << " "
      << number(s.orientation.w()) << "\n";
  }
  if (!g.captured_at.empty()) h << "# captured_at: " << g.captured_at << "\n";
  if (!g.camera.empty()) h << "# camera: " << g.camera << "\n";
  h << "# camera_stamp_s: " << number(g.camera_stamp_s) << "\n";
  h << "# preprocessed: " << (g.preprocessed ? "true" : "false") << "\n";
  const long n = static_cast<long>(g.points_m.cols());
  h << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " << n
    << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n << "\nDATA binary\n";
  for (const std::string& s : {g.frame, g.captured_at, g.camera})
    if (s.find('\n') != std::string::npos)
      throw FormatError(path + ": goal metadata contains a line break");

  const std::string tmp = path + ".tmp" + std::to_string(::getpid());
  {
    // O_EXCL | O_NOFOLLOW: a link planted at the temporary's name is never written through.
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (fd < 0) throw FormatError(tmp + ": cannot create (" + std::strerror(errno) + ")");
    const std::string head = h.str();
    auto put = [&](const char* bytes, std::size_t left) {
      while (left > 0) {
        const ssize_t w = ::write(fd, bytes, left);
        if (w < 0 && errno == EINTR) continue;
        if (w <= 0) return false;
        bytes += w;
        left -= static_cast<std::size_t>(w);
      }
      return true;
    };
    // Matrix3Xf is column-major: x y z of each point are contiguous, as PCD's binary wants.
    const bool ok =
        put(head.data(), head.size()) &&
        put(reinterpret_cast<const char*>(g.points_m.data()),
            sizeof(float) * 3 * static_cast<std::size_t>(n)) &&
        ::fsync(fd) == 0;
    const int err = errno;
    if (::close(fd) != 0 || !ok) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw FormatError(tmp + ": write failed (" + std::strerror(ok ? errno : err) + ")");
    }
  }
  // link() + unlink(): the name appears only complete and never replaces one made meanwhile.
  if (::link(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    std::error_code ec;
    fs::remove(tmp, ec);
    throw FormatError(path + ": cannot create (" + std::strerror(err) + ")");
  }
  std::error_code ec;
  fs::remove(tmp, ec);
}

GoalFile load_goal_file(const std::string& path) {
  GoalFile g;
  const CameraFrame frame = load_cloud_file(path);  // checks the file and reads the points
  long finite = 0;
  for (Eigen::Index i = 0; i < frame.points_m.cols(); ++i)
    finite += frame.points_m.col(i).allFinite();
  g.points_m.resize(3, finite);
  long k = 0;
  for (Eigen::Index i = 0; i < frame.points_m.cols(); ++i)
    if (frame.points_m.col(i).allFinite()) g.points_m.col(k++) = frame.points_m.col(i);
  if (path.size() < 4 || path.compare(path.size() - 4, 4, ".pcd") != 0) return g;

  std::ifstream in(path, std::ios::binary);
  std::string line;
  for (int n = 1; n <= 64 && std::getline(in, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.rfind("DATA", 0) == 0) break;
    if (line.size() < 2 || line[0] != '#') continue;
    std::string body = line.substr(line.find_first_not_of("# ") == std::string::npos
                                       ? line.size()
                                       : line.find_first_not_of("# "));
    if (body == kMarker) {
      g.has_metadata = true;
      continue;
    }
    if (!g.has_metadata) continue;  // comments before the marker belong to someone else
    const auto colon = body.find(':');
    if (colon == std::string::npos) continue;
    const std::string key = body.substr(0, colon);
    std::string value = body.substr(colon + 1);
    value.erase(0, value.find_first_not_of(' '));
    if (key == "frame") {
      g.frame = value;
    } else if (key == "grasp_m") {
      const auto v = numbers(path, n, key, value, 3);
      g.grasps_m.emplace_back(v[0], v[1], v[2]);
    } else if (key == "start_pose") {
      const auto v = numbers(path, n, key, value, 7);
      Pose p;
      p.position_m = Eigen::Vector3d(v[0], v[1], v[2]);
      p.orientation = Eigen::Quaterniond(v[6], v[3], v[4], v[5]);
      if (std::abs(p.orientation.norm() - 1.0) > 1e-3)
        throw FormatError(path + ":" + std::to_string(n) +
                          ": start_pose: the quaternion is not a unit one");
      p.orientation.normalize();
      g.start_pose = p;
    } else if (key == "captured_at") {
      g.captured_at = value;
    } else if (key == "camera") {
      g.camera = value;
    } else if (key == "camera_stamp_s") {
      g.camera_stamp_s = numbers(path, n, key, value, 1)[0];
    } else if (key == "preprocessed") {
      if (value != "true" && value != "false")
        throw FormatError(path + ":" + std::to_string(n) +
                          ": preprocessed: expected true or false");
      g.preprocessed = value == "true";
    }
  }
  return g;
}

}  // namespace tissueguard::cloud
