// The backends register by name as the subcommands do; make_backend makes the configured
// one, and a backend this build lacks is an error that names it.
#include "tissueguard/run/backend_registry.h"

#include <doctest/doctest.h>

#include "tissueguard/core/error.h"
#include "tissueguard/run/open_session.h"

using namespace tissueguard;

TEST_CASE("the replay backend registers itself by its name") {
  // tg_hw_replay is built wherever tg_run is: its registration is linked in with tg_run.
  CHECK(run::backend_registry().count("replay") == 1);
}

TEST_CASE("a backend this build lacks is an error naming it, an unknown one a config error") {
  auto& backends = run::backend_registry();
  config::AppConfig cfg;
  cfg.source_file = "settings.yaml";
  cfg.backend = "dvrk";
  // As a build without ROS1 has it: no "dvrk" entry.
  auto saved = backends.extract("dvrk");
  CHECK_THROWS_WITH_AS(run::make_backend(cfg, {}),
                       "settings.yaml: backend: this build has no dvrk backend (the dVRK backend "
                       "needs ROS1, not found at build time)",
                       HardwareError);
  if (!saved.empty()) backends.insert(std::move(saved));
  cfg.backend = "hovercraft";
  CHECK_THROWS_WITH_AS(run::make_backend(cfg, {}),
                       doctest::Contains("unknown backend 'hovercraft'"), ConfigError);
}

TEST_CASE("the configured backend's factory makes it") {
  auto& backends = run::backend_registry();
  config::AppConfig cfg;
  cfg.backend = "probe";
  int made = 0;
  backends["probe"] = [&made](const config::AppConfig& c, const loop::BackendOptions&) {
    ++made;
    loop::Backend b;
    b.kind = c.backend;
    return b;
  };
  const loop::Backend b = run::make_backend(cfg, {});
  backends.erase("probe");
  CHECK(made == 1);
  CHECK(b.kind == "probe");
}
