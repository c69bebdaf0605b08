#pragma once
// Composition: the configured backend, the configured policy and the loop's session, made
// from the application's configuration. The console, headless, soak and eval start every
// session here; the loop itself (core/loop) never sees the configuration file.
#include <memory>
#include <string>

#include "tissueguard/config/app_config.h"
#include "tissueguard/core/policy.h"
#include "tissueguard/loop/backend.h"
#include "tissueguard/loop/session.h"

namespace tissueguard::run {

/// Builds the backend named in the config.
/// @throw ConfigError, HardwareError
loop::Backend make_backend(const config::AppConfig& config, const loop::BackendOptions& options);

/// Loads the configured policy (ensemble, MC dropout, or the sim-only oracle on `backend`).
/// @throw ModelError with a clear message when the shipped ensemble is missing; ConfigError
/// for the oracle without a simulated backend.
std::unique_ptr<Policy> load_configured_policy(const config::AppConfig& config,
                                               const loop::Backend* backend = nullptr);

/// The one way to start a session: the configured policy on `backend` (or on the backend
/// the config names, made from options.backend). options.config_file defaults to the
/// config's own file.
/// @throw ConfigError, ModelError, HardwareError as make_backend, load_configured_policy and
/// the Session constructor do.
std::unique_ptr<loop::Session> open_session(const config::AppConfig& config, loop::Backend backend,
                                            const loop::SessionOptions& options);
std::unique_ptr<loop::Session> open_session(const config::AppConfig& config,
                                            const loop::SessionOptions& options);

/// A configuration's path that names no file beside it: config::resolve_named_path with no
/// naming file (the source tree; never the current folder).
std::string resolve_path(const std::string& path);

/// A path named in `file` (a script, a suite, a trial list): config::resolve_named_path.
std::string resolve_beside(const std::string& file, const std::string& path);

}  // namespace tissueguard::run
