#include "tissueguard/run/open_session.h"

#include <filesystem>

#include "tissueguard/core/error.h"
#include "tissueguard/io/output.h"
#include "tissueguard/run/oracle_policy.h"
#ifdef HAVE_TG_POLICY
#include "tissueguard/policy/ensemble.h"
#endif

namespace tissueguard::run {

using loop::Backend;
using loop::Session;
using loop::SessionOptions;

std::string resolve_path(const std::string& path) { return config::resolve_named_path("", path); }

std::string resolve_beside(const std::string& file, const std::string& path) {
  return config::resolve_named_path(file, path);
}

std::unique_ptr<Policy> load_configured_policy(const config::AppConfig& config,
                                               const Backend* backend) {
  if (config.policy.kind == "oracle") {
    if (!backend || !backend->sim || !backend->probe_knows_goal || !backend->arm ||
        backend->sim->goal_waypoints().empty())
      throw ConfigError(config.source_file +
                        ": policy.kind: oracle runs only on the simulated backend (it needs the "
                        "scenario's goal waypoints)");
    // 256 points: the sampled measure beside the full-resolution one uses the shipped
    // network's input size.
    return std::make_unique<OraclePolicy>(
        backend->arm, backend->sim->goal_waypoints(),
        OracleNoise{config.policy.oracle_noise_translation_mm,
                    config.policy.oracle_noise_rotation_deg, config.policy.oracle_translation_only},
        static_cast<std::uint64_t>(config.policy.seed), 256, backend->second_arm ? 5 : 4);
  }
#ifdef HAVE_TG_POLICY
  const std::string dir = resolve_path(config.policy.ensemble_dir);
  if (!std::filesystem::exists(dir))
    throw ModelError(config.policy.ensemble_dir +
                     ": no trained ensemble here (policy.ensemble_dir). Train one with "
                     "`tissueguard datagen` and `tissueguard train` (see docs/training.md), or "
                     "point policy.ensemble_dir at an existing ensemble directory.");
  policy::EnsembleOptions o;
  o.threads = config.policy.threads;
  o.device = config.policy.device;
  o.seed = config.policy.seed;
  o.batched = config.policy.batched;
  if (config.policy.kind == "mc_dropout")
    return policy::load_mc_dropout(dir, config.policy.mc_dropout_rate, config.policy.mc_samples,
                                   config.policy.seed, o);
  return policy::load_ensemble(dir, o);
#else
  (void)config;
  throw ModelError("this build has no policy library (LibTorch was not found)");
#endif
}

std::unique_ptr<Session> open_session(const config::AppConfig& cfg, Backend be,
                                      const SessionOptions& so) {
  auto policy = load_configured_policy(cfg, &be);
  loop::SessionOptions options = so;
  if (options.config_file.empty()) options.config_file = cfg.source_file;
  // The record names what ran by content, not only by path.
  options.config_crc32 = io::file_crc32(options.config_file);
  if (!options.scenario_name.empty())
    options.scenario_crc32 = io::file_crc32(resolve_path(options.scenario_name));
  options.thresholds_crc32 = io::file_crc32(cfg.servo.thresholds_file);
  return std::make_unique<Session>(cfg.servo, std::move(be), std::move(policy), options);
}

std::unique_ptr<Session> open_session(const config::AppConfig& cfg, const SessionOptions& so) {
  return open_session(cfg, make_backend(cfg, so.backend), so);
}

}  // namespace tissueguard::run
