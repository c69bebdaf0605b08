#pragma once
// What a session runs on: the arms, the camera, the human's teleoperation source and the
// clock, each behind core's hardware interfaces, and the goal of this episode. What only one
// kind of backend has is an optional probe: ground truth and fault injection on the
// simulator (hw::SimProbe), the record comparison on the replay (hw::ReplayProbe); both
// are null elsewhere, and nothing that drives the arm reads them. Every backend (sim, dvrk,
// replay) registers a factory by name (run::BackendRegistration); run::make_backend() makes
// the configured one, and the loop sees only the interfaces.
#include <Eigen/Geometry>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "tissueguard/core/arm.h"
#include "tissueguard/core/console_inputs.h"
#include "tissueguard/core/depth_camera.h"
#include "tissueguard/core/point_cloud.h"
#include "tissueguard/core/sim_probe.h"
#include "tissueguard/core/supervision_sink.h"
#include "tissueguard/core/teleop.h"
#include "tissueguard/core/world_clock.h"

namespace tissueguard::loop {

struct Backend {
  std::string kind;         ///< sim | dvrk | replay (the registered name)
  std::string description;  ///< for the header line and the screen
  bool simulated{false};    ///< keyboard jog and the simulated surgeon exist
  bool fast{false};         ///< fast mode: the clock advances only through clock->advance()
  bool steps_as_moves{
      false};             ///< dvrk with ros.command_topic move_cp: autonomous steps go as move_cp
  hw::Arm* arm{nullptr};  ///< the autonomous (right) arm
  hw::Arm* second_arm{nullptr};  ///< bimanual: the always-teleoperated left arm
  hw::DepthCamera* camera{nullptr};
  hw::Teleop* surgeon{nullptr};       ///< the human (or simulated surgeon) for the right arm
  hw::Teleop* left_surgeon{nullptr};  ///< bimanual: drives the left arm throughout
  hw::ConsoleInputs* console_inputs{nullptr};  ///< dvrk: foot pedals and head sensor
  hw::SupervisionSink* supervision{nullptr};   ///< dvrk: the supervision topics
  hw::WorldClock* clock{nullptr};              ///< the session clock; null: always 0
  hw::SimProbe* sim{nullptr};        ///< the simulator only: ground truth, fault injection
  hw::ReplayProbe* replay{nullptr};  ///< the replay only: divergences from the record
  /// The probe's ground truth about the goal (node distance, a second capture, waypoints)
  /// is about this goal: false once a goal of another source replaced the simulator's own.
  bool probe_knows_goal{true};
  CameraFrame goal;                       ///< the goal as a camera frame
  bool goal_preprocessed{false};          ///< goal holds the pre-processed view (a captured goal)
  std::string goal_file;                  ///< where the goal came from (dvrk, captured goals)
  std::string goal_captured_at;           ///< a captured goal: when [UTC]
  std::vector<Eigen::Vector3d> grasps_m;  ///< grasp point per autonomous arm, base frame [m]
  /// The grasp points as they move (sim and replay: the grippers; dvrk with a captured goal:
  /// with the tool); null: grasps_m throughout.
  std::function<std::vector<Eigen::Vector3d>()> live_grasps_m;
  std::shared_ptr<void> owner;  ///< keeps the backend objects alive

  double now_s() const { return clock ? clock->now_s() : 0.0; }
  std::vector<Eigen::Vector3d> current_grasps_m() const {
    return live_grasps_m ? live_grasps_m() : grasps_m;
  }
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
