#pragma once
// `tissueguard datagen`: fills one shard of a dataset directory with validated samples,
// resumable after interruption, deterministic in (scenario, seed, shard count). Shard I of N
// runs motion groups I, I+N, I+2N, ... and takes the first ceil-or-floor(count/N) samples;
// progress (next group, samples written, rejects by reason) is kept beside the shard in
// shard-IIII-of-NNNN.progress.yaml so that a restarted run continues exactly where the last
// complete group ended.
#include <cstdint>
#include <functional>
#include <map>
#include <string>

#include "tissueguard/hw/scenario.h"
#include "tissueguard/hw/sim_settings.h"
#include "tissueguard/hw/sim/sample_generator.h"

namespace tissueguard::hw::sim {

struct DatagenOptions {
  std::string out_dir;
  std::string scenario_arg;  ///< as given (recorded in dataset.yaml)
  std::size_t count{0};      ///< samples over all shards
  int shard{0};
  int shards{1};
  std::uint64_t seed{1};
  GeneratorOptions generator;
};

struct DatagenProgress {
  std::size_t target{0};     ///< samples this shard writes
  std::size_t written{0};    ///< samples in the shard now
  std::size_t resumed_from{0};
  std::uint64_t groups{0};   ///< groups run in this shard (all runs)
  std::map<std::string, std::size_t> rejects;  ///< rejected groups by reason
  double elapsed_s{0};       ///< this run, wall clock [s]
  double cpu_s{0};           ///< this run, CPU time of this process [s]
  std::size_t written_this_run{0};
  double fem_s{0}, render_s{0}, sample_s{0};
  long fem_steps{0};
  std::size_t rejected() const;
};

/// Samples shard `shard` of `shards` must hold out of `count`.
std::size_t shard_quota(std::size_t count, int shard, int shards);

/// Runs (or resumes) the shard; `on_progress` is called after every group.
DatagenProgress run_datagen(const hw::Scenario& sc, const hw::SimSettings& sim,
                            const DatagenOptions& opt,
                            const std::function<void(const DatagenProgress&)>& on_progress = {});

}  // namespace tissueguard::hw::sim
