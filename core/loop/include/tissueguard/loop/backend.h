#pragma once
// What a session runs on: the arms, the camera, the human's teleoperation source, the
// clock, and (simulation only) the goal, grasp points and fault injection. Every backend
// (sim, dvrk, replay) is wired into this one bundle by run::make_backend(); the loop sees
// only the interfaces.
#include <Eigen/Geometry>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "tissueguard/core/arm.h"
#include "tissueguard/core/console_inputs.h"
#include "tissueguard/core/depth_camera.h"
#include "tissueguard/core/point_cloud.h"
#include "tissueguard/core/supervision_sink.h"
#include "tissueguard/core/teleop.h"

namespace tissueguard::loop {

struct Backend {
  std::string kind;         ///< sim | dvrk | replay
  std::string description;  ///< for the header line and the screen
  bool simulated{false};    ///< keyboard jog and the simulated surgeon exist
  bool fast{false};         ///< fast mode: the clock advances only through advance()
  bool steps_as_moves{
      false};             ///< dvrk with ros.command_topic move_cp: autonomous steps go as move_cp
  hw::Arm* arm{nullptr};  ///< the autonomous (right) arm
  hw::Arm* second_arm{nullptr};  ///< bimanual: the always-teleoperated left arm
  hw::DepthCamera* camera{nullptr};
  hw::Teleop* surgeon{nullptr};       ///< the human (or simulated surgeon) for the right arm
  hw::Teleop* left_surgeon{nullptr};  ///< bimanual: drives the left arm throughout
  hw::ConsoleInputs* console_inputs{nullptr};  ///< dvrk: foot pedals and head sensor
  hw::SupervisionSink* supervision{nullptr};   ///< dvrk: the supervision topics
  std::function<double()> now_s;               ///< the session clock [s]
  std::function<void(double)> advance;         ///< fast mode: run the world for dt [s]
  std::function<void(double)>
      settle;  ///< fast mode: after a command, run until the tissue rests (max [s])
  std::function<void(const std::string&, double)> inject;  ///< fault injection (sim)
  CameraFrame goal;                                        ///< the goal as a camera frame
  bool goal_preprocessed{false};          ///< goal holds the pre-processed view (a captured goal)
  std::string goal_file;                  ///< where the goal came from (dvrk, captured goals)
  std::string goal_captured_at;           ///< a captured goal: when [UTC]
  std::vector<Eigen::Vector3d> grasps_m;  ///< grasp point per autonomous arm, base frame [m]
  std::function<std::vector<Eigen::Vector3d>()> live_grasps_m;  ///< grasps as they move (sim)
  std::function<bool()> tissue_torn;  ///< sim: the FEM broke down (ground truth, never used to act)
  /// Sim ground truth, never used to act: the mean distance between corresponding surface
  /// nodes of the tissue now and of the goal state [mm].
  std::function<double()> node_distance_mm;
  /// Sim: a second capture of the settled goal state (the camera's noise floor).
  std::function<CameraFrame()> goal_frame_again;
  /// Sim: the right arm's goal waypoints [base]; only the oracle policy reads them.
  std::vector<Eigen::Isometry3d> goal_waypoints;
  /// Replay: how many commands differed from the record so far, and the size of a torn
  /// tail of its frames.bin [bytes]; null elsewhere.
  std::function<std::size_t()> replay_divergences;
  std::size_t replay_torn_frame_bytes{0};
  std::shared_ptr<void> owner;  ///< keeps the backend objects alive
};

struct BackendOptions {
  std::uint64_t trial_seed{1};
  std::string replay_file;   ///< replay backend: the episode record to feed back
  std::string goal_file;     ///< dvrk: the goal cloud (PCD/PLY, base frame; a captured goal)
  bool capture_goal{false};  ///< dvrk: no goal yet; the setup state captures one (GoalCapture)
  std::vector<Eigen::Vector3d>
      grasps_m;  ///< dvrk: grasp point(s), base frame [m]; default: the goal file's
};

}  // namespace tissueguard::loop
