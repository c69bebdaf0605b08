#pragma once
// Replay of a recorded episode. The camera gives, at each trigger, the next frame the
// recorded session decided on (bit-identical, from frames.bin); the clock jumps to the
// time that frame was decided at, so frame ages are as recorded; the arm reports the pose
// measured at that step. Commands are accepted and checked against the record (a replay
// whose commands differ from the recorded ones counts them as divergences).
#include <memory>
#include <string>
#include <vector>

#include "tissueguard/core/arm.h"
#include "tissueguard/core/depth_camera.h"
#include "tissueguard/core/sim_probe.h"
#include "tissueguard/core/world_clock.h"

namespace tissueguard::hw::replay {

struct RecordedStep {
  double time_s{0};
  long frame_index{-1};
  Pose measured;
  std::vector<Eigen::Vector3d> grasps_m;
  std::string command;  ///< servo | move | hold | none
  Pose goal;
  bool request{false};
};

/// A replay's world runs only when asked (fast mode); its probe says how the replay compares
/// with the record.
class ReplayBackend final : public ReplayProbe, public WorldClock {
 public:
  /// Opens DIR/episode.jsonl (or the given .jsonl) and its frames.bin and checks the record
  /// whole: steps in increasing order with non-decreasing finite times, every frame index
  /// (steps' and the final view's) in frames.bin, measured poses valid, grasp points finite
  /// and within 10 m. @throw FormatError naming the file, line and step.
  explicit ReplayBackend(const std::string& record);
  ~ReplayBackend() override;
  ReplayBackend(const ReplayBackend&) = delete;
  ReplayBackend& operator=(const ReplayBackend&) = delete;

  Arm& arm();
  DepthCamera& camera();
  CameraFrame goal_frame() const;
  std::vector<Eigen::Vector3d> grasps_m() const;  ///< of the step being replayed
  double now_s() const override;
  void advance(double dt_s) override;
  const std::vector<RecordedStep>& steps() const;
  std::size_t divergences() const override;       ///< commands that differ from the record
  std::size_t torn_frame_bytes() const override;  ///< frames.bin's torn tail (no step refers to it)
  std::string scenario() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace tissueguard::hw::replay
