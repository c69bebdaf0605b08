#pragma once
// The paper's protocol over a trial list of captured goals (docs/protocol.md): for each goal
// the arm returns to its start pose, the lab says "tissue reset, ready", the trial runs, and
// its row (eval's trial schema) is written into the run directory with run::write_run, so
// that `calibrate --trials` and `eval --report` read a robot's trials as a suite's. One
// runner for headless scripts and the console: they differ only in how an episode runs and
// how the operator answers (ProtocolHooks).
#include <Eigen/Core>
#include <csignal>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "tissueguard/core/console_inputs.h"
#include "tissueguard/loop/backend.h"
#include "tissueguard/loop/session.h"
#include "tissueguard/run/headless.h"
#include "tissueguard/run/protocol_step.h"

namespace tissueguard::config {
struct AppConfig;
}

namespace tissueguard::run {

struct ProtocolRun {
  std::string source;                     ///< the script or command line the list came from
  std::vector<std::string> goal_files;    ///< captured goals, in order (trial_goal_files)
  std::vector<Eigen::Vector3d> grasps_m;  ///< grasp override per arm; empty: the goals'
  ProtocolStep step;
};

/// How a run mode takes part in the protocol.
struct ProtocolHooks {
  /// Runs one episode on `backend` (the trial's goal applied) into `options.run_dir`; an
  /// episode that was stopped before its end sets HeadlessResult::interrupted_by.
  std::function<HeadlessResult(const config::AppConfig&, loop::Backend,
                               const loop::SessionOptions&)>
      episode;
  /// Waits for "tissue reset, ready" before trial `trial` of `trials` (the arm at its start
  /// pose, held); false: the operator stopped the list.
  std::function<bool(const std::string& goal, int trial, int trials)> ready;
  /// The operator's verdict on the label run just made ("the shape is right"), or nullopt
  /// when the protocol does not ask.
  std::function<std::optional<bool>(const std::string& goal)> verdict;
};

/// The goal files of a trial list: files, and directories' goal-*.pcd in name order
/// (relative to `source`'s folder or the source tree). @throw ConfigError for an empty
/// directory or a goal listed twice.
std::vector<std::string> trial_goal_files(const std::string& source,
                                          const std::vector<std::string>& entries);

/// Whether `out_dir` is a protocol run directory (its summary.json says `protocol` and it
/// holds trials.jsonl): a phase continues it; any other non-empty directory is refused.
bool is_protocol_run_dir(const std::string& out_dir);

/// The ready mode in force: the step's, or topic on the dvrk backend and none elsewhere.
std::string ready_mode(const ProtocolStep& step, const loop::Backend& backend);

/// Runs the phase over every goal that has no row of it in `out_dir` yet (resume), writing
/// the run directory after each trial. Every goal is read and checked before the arm moves.
/// @throw ConfigError (bad goals, a run directory of another kind), HardwareError (no
/// ready or verdict within its timeout), OutputError.
HeadlessResult run_protocol(const ProtocolRun& run, const config::AppConfig& cfg,
                            loop::Backend& backend, const loop::SessionOptions& options,
                            const std::string& out_dir, const ProtocolHooks& hooks,
                            const volatile std::sig_atomic_t* interrupt = nullptr);

/// Whether a console input says "tissue reset, ready" under `mode`: topic (the ready topic),
/// pedal (a press of the acknowledge pedal), any (either: the console, which also has keys).
bool says_ready(const hw::ConsoleInput& input, const std::string& mode);
/// The operator's verdict a console input gives under `mode`, if any: topic (the verdict
/// topic), pedal (acknowledge pressed: yes, hand-back pressed: no), any (either).
std::optional<bool> verdict_of(const hw::ConsoleInput& input, const std::string& mode);

/// The lab's "tissue reset, ready" through the backend: asks on the supervision topics
/// (trial_reset) and waits for the ready topic, the acknowledge pedal, or ready_after_s
/// (`mode`). Returns at once for mode none or on an interrupt. @throw HardwareError after
/// ready_timeout_s.
void wait_for_ready(const ProtocolStep& step, const std::string& mode, loop::Backend& backend,
                    const std::string& goal, int trial, int trials,
                    const volatile std::sig_atomic_t* interrupt);

/// The operator's verdict through the backend (step.verdict: topic or pedal), or nullopt
/// for verdict none or an interrupt. @throw HardwareError after verdict_timeout_s.
std::optional<bool> ask_verdict(const ProtocolStep& step, loop::Backend& backend,
                                const std::string& goal,
                                const volatile std::sig_atomic_t* interrupt);

}  // namespace tissueguard::run
