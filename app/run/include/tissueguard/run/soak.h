#pragma once
// The soak run: N simulated episodes back to back in one process, each built and torn down
// as the headless runner does (backend, policy, session, episode record), with the resident
// set size sampled after every episode and every episode checked against a tick bound, so
// that a leak shows as a slope and a stuck state as a named episode. Used by
// `tissueguard soak` (and `tissueguard eval --soak N`).
#include <functional>
#include <string>
#include <vector>

#include "tissueguard/config/app_config.h"

namespace tissueguard::run {

struct SoakOptions {
  int tick_bound{2000};          ///< an episode not finished after this many ticks is stuck
  long first_trial_seed{1};      ///< episode i runs trial seed first_trial_seed + i
  double acknowledge_after_s{0}; ///< the simulated surgeon answers a request after this [s]
};

struct SoakEpisode {
  int index{0};
  long trial_seed{0};
  int ticks{0};
  int steps{0};
  std::string final_state;       ///< DONE, or the state it was stuck in
  std::string reason;            ///< the supervisor's last reason
  bool stuck{false};
  bool held{false};              ///< a HOLD happened (no fault is injected in a soak)
  bool requested{false};
  double wall_s{0};              ///< [s]
  long rss_kb{0};                ///< resident set size after the episode [KiB]
};

struct SoakReport {
  int episodes{0};
  int finished{0};
  int stuck{0};
  int held{0};
  int requests{0};
  long rss_first_kb{0};          ///< after the first episode (warm: libraries and caches loaded) [KiB]
  long rss_last_kb{0};           ///< after the last episode [KiB]
  long rss_max_kb{0};            ///< [KiB]
  /// Least-squares slope of RSS over episodes 2..N [KiB/episode]: a leak of one block per
  /// episode shows here long before it shows in rss_last_kb - rss_first_kb.
  double rss_slope_kb_per_episode{0};
  double wall_s{0};              ///< [s]
  std::vector<SoakEpisode> runs;
  std::string to_json() const;   ///< the whole report (every episode) as JSON
};

/// Called after every episode with the report so far.
using SoakProgress = std::function<void(const SoakReport&)>;

/// Resident set size of this process now, from /proc/self/statm [KiB].
long resident_set_kb();

/// Runs `episodes` simulated episodes of cfg (backend must be sim) back to back, each
/// writing its record to OUT_DIR/episode/ (overwritten), and OUT_DIR/soak.json at the end.
/// Throws ConfigError / ModelError on bad input before the first episode.
SoakReport run_soak(const config::AppConfig& cfg, int episodes, const std::string& out_dir,
                    const SoakProgress& progress = {}, const SoakOptions& options = {});

}  // namespace tissueguard::run
