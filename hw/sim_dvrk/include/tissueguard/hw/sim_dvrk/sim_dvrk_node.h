#pragma once
// The simulated world (hw/sim: Bullet FEM tissue, simulated PSM, depth camera, simulated
// surgeon) served on the ROS interfaces of a real dVRK and a RealSense camera, so that the
// `dvrk` backend (hw/ros1) runs unchanged against a tissue that deforms.
//
// On the graph it behaves like tests/fake_dvrk: CRTK PSM topics under <ns>/<arm>/ (latched
// operating_state, starts DISABLED and not homed, ignores motion until enabled and homed,
// faults on a bad pose, a servo_cp jump beyond the tracking limit or a goal the simulated
// arm refuses), the console's teleop topics and a latched <pair>/following, a PointCloud2 in
// camera_depth_optical_frame. Unlike the fake, the arm is the simulated PSM holding the
// tissue, the cloud is the simulated camera's, and a simulated surgeon sits at the console:
// it answers tissueguard's requests on the acknowledge pedal, drives the PSM towards the
// scenario's goal while the pair follows, and taps the hand-back pedal when done. A
// simulated lab lays out a trial's tissue afresh on /sim_dvrk/lay_out and on the protocol's
// /tissueguard/protocol/reset.
//
// Clock: the world runs in real time; every tick advances it by the wall time elapsed
// (capped at max_tick_s, so a slow machine runs the world slower than real time rather than
// in large steps). roscpp must be initialised (ros::init) before the node is made.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "tissueguard/hw/scenario.h"
#include "tissueguard/hw/sim_settings.h"

namespace tissueguard::hw::sim_dvrk {

struct SimDvrkOptions {
  /// Trial seeds the lab lays out; the first at start, seeds[N-1] for a reset to goal-N.
  std::vector<std::uint64_t> seeds{1};
  std::string ros_namespace;             ///< prefix of the dVRK's topics, e.g. "dvrk" (empty: none)
  std::string arm{"PSM1"};               ///< PSM namespace
  std::string teleop_pair{"MTMR_PSM1"};  ///< console teleop pair (MTM_PSM) driving the arm
  std::string console{"console"};        ///< dVRK console component name
  double rate_hz{100.0};                 ///< arm and console loop rate [Hz]
  double tracking_limit_m{0.005};        ///< servo_cp farther than this from measured_cp faults [m]
  /// The simulated surgeon's reaction time to a request [s]; negative: never answers.
  double answer_after_s{1.0};
  double follow_delay_s{0.2};  ///< teleop enabled and selected -> following after [s]
  double homing_s{0.3};        ///< a `home` keeps the arm busy this long [s]
  double max_tick_s{0.05};     ///< the world advances at most this per tick [s]
  double pedal_tap_s{0.2};     ///< the surgeon's tap: release after this long [s]
  double ready_delay_s{0.5};   ///< protocol/ready this long after a reset's lay-out [s]
  bool start_enabled{false};   ///< start ENABLED and homed
  // Topics the dVRK and the RealSense publish under fixed names (used as written, not
  // prefixed, as the dvrk backend reads them: config ros.*_topic).
  std::string camera_topic{"/camera/depth/color/points"};
  std::string camera_frame{"camera_depth_optical_frame"};
  std::string pedal_acknowledge_topic{"/footpedals/bicoag"};
  std::string pedal_hand_back_topic{"/footpedals/cam_minus"};
  std::string operator_present_topic{"/console/operator_present"};
  std::string supervision_namespace{"/tissueguard"};  ///< state and protocol topics
  std::string lab_namespace{"/sim_dvrk"};             ///< lay_out
};

/// How the world kept up with the wall clock so far.
struct RealTimeStats {
  double sim_s{0};            ///< simulated time advanced [s]
  double wall_s{0};           ///< wall time the loop ran [s]
  double world_s{0};          ///< wall time spent advancing the world (FEM and camera) [s]
  double longest_world_s{0};  ///< the longest single advance [s]
  long ticks{0};
  long frames{0};  ///< camera clouds published
  /// Sim time over wall time: 1 keeps up with real time.
  double ratio() const { return wall_s > 0 ? sim_s / wall_s : 0.0; }
  /// The share of one core the world needs to run in real time.
  double load() const { return wall_s > 0 ? world_s / wall_s : 0.0; }
};

/// The trial seed a reset to a captured goal lays out: seeds[N-1] for a path whose file name
/// holds `goal-N` (goal-002.pcd: N = 2), the first seed when there is no such number or N is
/// beyond the list.
std::uint64_t seed_for_goal_file(const std::string& goal_path,
                                 const std::vector<std::uint64_t>& seeds);

class SimDvrkNode {
 public:
  /// Lays out seeds.front() (builds the world: seconds of FEM) and advertises every topic.
  /// Throws HardwareError when the world cannot be built, ConfigError for bad options.
  SimDvrkNode(SimDvrkOptions options, hw::Scenario scenario, hw::SimSettings sim);
  SimDvrkNode(const SimDvrkNode&) = delete;
  SimDvrkNode& operator=(const SimDvrkNode&) = delete;
  ~SimDvrkNode();

  /// Runs the loop at rate_hz until ros::ok() is false (ros::requestShutdown()).
  void run();
  /// One loop tick: callbacks, world, arm, console, surgeon, camera, lab.
  void tick();
  RealTimeStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tissueguard::hw::sim_dvrk
