#pragma once
// A goal captured at the robot (docs/dvrk.md, "Goal capture"): the pre-processed view of
// the tissue in its goal shape, with what it takes to reproduce it (the grasp point, the
// arm's start pose) in the PCD header's comment lines, so that any PCD reader still reads
// the cloud:
//   # tissueguard-goal/1
//   # frame: PSM1_base
//   # grasp_m: 0.01 -0.02 -0.13            (one line per autonomous arm)
//   # start_pose: px py pz qx qy qz qw    (metres, unit quaternion; the arm before teleop)
//   # captured_at: 2026-12-15T09:30:00Z
//   # camera: /camera/depth/color/points
//   # camera_stamp_s: 12.345
//   # preprocessed: true
// A plain PCD or PLY loads as a goal without metadata (preprocessed false).
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "tissueguard/core/pose.h"

namespace tissueguard::cloud {

struct GoalFile {
  Eigen::Matrix3Xf points_m;  ///< base frame [m]
  std::vector<Eigen::Vector3d>
      grasps_m;                    ///< measured tool position per arm at capture [m, base frame]
  std::optional<Pose> start_pose;  ///< the arm's pose before the surgeon shaped the tissue
  std::string frame;               ///< base frame name, e.g. PSM1_base
  std::string captured_at;         ///< UTC, ISO 8601
  std::string camera;              ///< the camera topic or device
  double camera_stamp_s{0};        ///< the captured frame's stamp on the session clock [s]
  bool preprocessed{false};        ///< points are the pre-processed view (no table, cropped)
  bool has_metadata{false};        ///< the file carried a tissueguard-goal header
};

/// Writes a binary PCD with the metadata; refuses to replace an existing file (FormatError
/// naming it) and writes through a temporary file, so a failed write leaves nothing behind.
void save_goal_file(const std::string& path, const GoalFile& goal);
/// Reads a PCD (with or without the metadata) or a PLY. Non-finite points are dropped.
/// Throws FormatError naming the file and line of a malformed metadata line.
GoalFile load_goal_file(const std::string& path);

}  // namespace tissueguard::cloud
