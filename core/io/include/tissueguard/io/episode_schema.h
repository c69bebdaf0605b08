#pragma once
// The episode record's schema in one place (docs/episode-record.md): the header line, the
// step line and the summary (the record's last line and summary.json), typed, with the one
// to_json that writes each and the one from_json that reads it. The session writes them;
// headless, eval, replay, the supervision topics and the tests read them back through these.
#include <Eigen/Core>
#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "tissueguard/core/member_prediction.h"
#include "tissueguard/core/pose.h"

namespace tissueguard::io {

inline constexpr const char* kEpisodeFormat = "tissueguard-episode/1";

struct EpisodeHeader {
  std::string config_file;
  std::string backend;  ///< sim | dvrk | replay
  std::string backend_description;
  std::string scenario;  ///< sim: the scenario file; empty elsewhere
  std::uint64_t trial_seed{0};
  std::string policy;  ///< the policy's own description
  int points{0}, members{0};
  std::string meta_requests{"thresholds"};  ///< thresholds | never (the policy alone) | always
  std::string meta_mode;                    ///< position | rotation | both | either
  std::string meta_steps{"first"};          ///< first | every | list (older records: first)
  std::vector<int> meta_step_list;          ///< the steps checked when meta_steps is list
  double position_threshold_mm2{0}, rotation_threshold_rad{0};
  bool completion_check{false};        ///< the completion check is on
  double completion_threshold_mm2{0};  ///< its threshold on Var_p [mm^2]
  bool progress_check{false};          ///< the progress check is on
  double progress_min_ratio{0};        ///< its least share of the first move [-]
  bool view_check{false};              ///< the view check is on (older records: off)
  double view_min_ratio{0};            ///< its least progress ratio [-]
  double view_min_distance_mm{0};      ///< its least view-goal distance at t = 0 [mm]
  int view_last_step{0};               ///< judged at t = 1 .. this step
  /// The calibration file the configuration took its thresholds from (empty: its own
  /// values); the fields above are what ran, after any headless script's changes.
  std::string thresholds_file;
  double max_translation_m{0}, max_rotation_rad{0};
  int max_steps{0};
  double termination_mm{0}, success_chamfer_mm{0};
  double step_gain{1};           ///< share of p-hat commanded per step (older records: 1)
  int input_draws{1};            ///< samples of each view averaged per member (older records: 1)
  std::string goal_file;         ///< the goal cloud given or captured (empty in simulation)
  std::string goal_captured_at;  ///< a captured goal: when [UTC]
  /// What the files above held when the session opened: "crc32 xxxxxxxx" of the config, the
  /// scenario and the thresholds file ("" where there is none; absent in older records).
  /// The ensemble's identity is in `policy` (its manifest's CRC).
  std::string config_crc32, scenario_crc32, thresholds_crc32;
};

/// One supervisor transition as the summary lists it.
struct HandoverRecord {
  int step{0};
  std::string from, to, event, reason;
  double time_s{0};
};

struct EpisodeSummary {
  std::string scenario;
  int steps{0};
  std::optional<int> requested_at_step;
  std::vector<HandoverRecord> handover;
  std::optional<bool> success;  ///< unknown when no final view was judged
  double success_chamfer_mm{0};
  double final_distance_mm{NAN};          ///< full resolution: what success is judged on
  double final_distance_sampled_mm{NAN};  ///< the same views sampled to the network's points
  double final_node_distance_mm{NAN};     ///< sim ground truth; NaN elsewhere
  long final_frame_index{-1};             ///< frames.bin index of the judged view; -1 none
  double camera_floor_mm{NAN}, camera_floor_sampled_mm{NAN};  ///< sim: two captures of the goal
  double final_reference_distance_m{NAN};
  std::string final_state;
  bool tissue_torn{false};
  /// Sim: when the tear was first seen, the step and the supervisor's state then (who was
  /// driving: AUTONOMOUS is the policy, TELEOP the surgeon); absent when it did not tear.
  std::optional<int> tissue_torn_at_step;
  std::string tissue_torn_while;
  std::string record;  ///< the episode record's path
  /// The first autonomous segment's uncertainty, for detection: Var(0) and u(1) (NaN when
  /// the episode did not get that far).
  double var0_p_mm2{NAN}, var0_r_rad{NAN}, u1_p_mm2{NAN}, u1_r_rad{NAN};
  /// Var_p at that segment's last decided step (where the completion check looks) [mm^2].
  double var_final_p_mm2{NAN};
  /// That segment's first-step progress: how far |p-hat| fell over how far the tool moved
  /// from t = 0 to t = 1, as a ratio (where the progress check looks; NaN when the episode
  /// did not get that far or the tool moved too little to judge) [-].
  double progress1{NAN};
  /// That segment's view progress (where the view check looks): the view-goal distance at
  /// t = 0 [mm] and the ratio at t = 1 and t = 2 (NaN where not reached or not judgeable;
  /// absent in older records) [-].
  double view_distance0_mm{NAN}, view_progress1{NAN}, view_progress2{NAN};
  std::optional<std::string> interrupted;  ///< the reason an unfinished episode ended
  /// The loop stopped on the paper's rule (|p-hat| below termination_mm).
  bool converged() const;
  /// The loop ran out of steps (the step-limit event ended the autonomous run).
  bool step_limited() const;
};

/// What the arm was told at one step.
struct StepCommand {
  std::string kind{"none"};  ///< none (converged) | hold | servo | move
  std::string why;           ///< none: why nothing was sent (converged)
  std::optional<Pose> goal;  ///< servo | move: the goal [m, base frame]
  std::string note;          ///< servo | move: what the step limits clamped
};

/// One autonomous step: the "step" line, written before its command is sent.
struct StepRecord {
  double time_s{0};  ///< when the frame was read [s, session clock]
  int step{0};       ///< servo steps taken before this one
  int t{0};          ///< u(t)'s index within the autonomous segment
  std::string state;
  double frame_age_s{0};
  long frame_sequence{0}, frame_index{-1};
  double frame_stamp_s{0};
  struct Points {
    int input{0}, finite{0}, cropped{0}, table_removed{0}, outliers_removed{0}, kept{0};
  } points;
  MemberPredictions members;  ///< [mm], rotation matrices
  Eigen::Vector3d p_hat_mm{Eigen::Vector3d::Zero()};
  Eigen::Matrix3d r_hat{Eigen::Matrix3d::Identity()};
  double var_p_mm2{0}, var_r_rad{0};
  std::optional<double> u_p_mm2, u_r_rad;  ///< none at t = 0
  /// The full-resolution distance between this step's filtered view and the goal's (mean
  /// symmetric Chamfer), what the view check reads [mm]; none in older records.
  std::optional<double> view_distance_mm;
  /// Sim ground truth, never used to act: the surface nodes' mean distance to the goal
  /// state when the frame was taken [mm]; none on other backends and in older records.
  std::optional<double> node_distance_mm;
  bool checked{false}, request{false};
  std::string reason;
  struct Timings {
    double preprocess{0}, geometry{0}, encoder{0}, head{0}, policy_total{0}, decision{0};
  } timings_ms;
  Pose measured;                          ///< the arm when the frame was decided on
  std::vector<Eigen::Vector3d> grasps_m;  ///< grasp points the input was made with [m]
  StepCommand command;
};

nlohmann::json to_json(const EpisodeHeader& h);
nlohmann::json to_json(const StepRecord& s);
/// @throw FormatError naming `where` and the field.
StepRecord step_from_json(const nlohmann::json& j, const std::string& where);
/// A line's "kind" ("header", "step", ...), or "" when it has none or it is not text.
std::string kind_of(const nlohmann::json& line);
nlohmann::json to_json(const Pose& p);
/// @throw FormatError naming `where` when the pose is missing or malformed.
Pose pose_from_json(const nlohmann::json& j, const std::string& where);
nlohmann::json to_json(const EpisodeSummary& s);
/// @throw FormatError naming `where` and the field when a required field is missing or
/// has the wrong type.
EpisodeHeader header_from_json(const nlohmann::json& j, const std::string& where);
EpisodeSummary summary_from_json(const nlohmann::json& j, const std::string& where);

}  // namespace tissueguard::io
