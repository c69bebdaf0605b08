#pragma once
// The episode record's schema in one place (docs/episode-record.md): the header line and
// the summary (the record's last line and summary.json), typed, with the one to_json that
// writes each and the one from_json that reads it. The session writes them; headless, eval,
// replay and the tests read them back through these.
#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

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
  double position_threshold_mm2{0}, rotation_threshold_rad{0};
  double max_translation_m{0}, max_rotation_rad{0};
  int max_steps{0};
  double termination_mm{0}, success_chamfer_mm{0};
  double step_gain{1};  ///< share of p-hat commanded per step (older records: 1)
  int input_draws{1};   ///< samples of each view averaged per member (older records: 1)
  std::string goal_file;         ///< the goal cloud given or captured (empty in simulation)
  std::string goal_captured_at;  ///< a captured goal: when [UTC]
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
  std::string record;  ///< the episode record's path
  /// The first autonomous segment's uncertainty, for detection: Var(0) and u(1) (NaN when
  /// the episode did not get that far).
  double var0_p_mm2{NAN}, var0_r_rad{NAN}, u1_p_mm2{NAN}, u1_r_rad{NAN};
  std::optional<std::string> interrupted;  ///< the reason an unfinished episode ended
  /// The loop stopped on the paper's rule (|p-hat| below termination_mm).
  bool converged() const;
};

nlohmann::json to_json(const EpisodeHeader& h);
nlohmann::json to_json(const EpisodeSummary& s);
/// @throw FormatError naming `where` and the field when a required field is missing or
/// has the wrong type.
EpisodeHeader header_from_json(const nlohmann::json& j, const std::string& where);
EpisodeSummary summary_from_json(const nlohmann::json& j, const std::string& where);

}  // namespace tissueguard::io
