#include "tissueguard/run/soak.h"

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "tissueguard/core/error.h"
#include "tissueguard/io/output.h"
#include "tissueguard/loop/session.h"
#include "tissueguard/run/open_session.h"

namespace tissueguard::run {

// The session, its backends and goal capture are the loop's (tg_ui); run modes drive them.
using namespace loop;

long resident_set_kb() {
  std::ifstream statm("/proc/self/statm");
  long pages_total = 0, pages_resident = 0;
  if (!(statm >> pages_total >> pages_resident)) return -1;
  return pages_resident * (sysconf(_SC_PAGESIZE) / 1024);
}

namespace {

// Least squares over (i, rss_i) for the episodes after the first.
double rss_slope(const std::vector<SoakEpisode>& runs) {
  if (runs.size() < 3) return 0;
  double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t i = 1; i < runs.size(); ++i) {
    const double x = static_cast<double>(i), y = static_cast<double>(runs[i].rss_kb);
    n += 1;
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
  }
  const double den = n * sxx - sx * sx;
  return den > 0 ? (n * sxy - sx * sy) / den : 0;
}

SoakEpisode run_one(const config::AppConfig& cfg, int index, const std::string& dir,
                    const SoakOptions& o) {
  SoakEpisode e;
  e.index = index;
  e.trial_seed = o.first_trial_seed + index;
  const auto t0 = std::chrono::steady_clock::now();
  SessionOptions so;
  so.run_dir = dir;
  so.scenario_name = cfg.scenario;
  so.backend.trial_seed = static_cast<std::uint64_t>(e.trial_seed);
  so.keyboard_teleop = false;  // the simulated surgeon drives in TELEOP
  {
    auto opened = open_session(cfg, so);
    Session& session = *opened;
    SurgeonDriver surgeon({true, o.acknowledge_after_s, false, 0});
    for (e.ticks = 0; e.ticks < o.tick_bound; ++e.ticks) {
      surgeon.before_tick(session);
      if (session.state() == SupervisorState::kHold) e.held = true;
      if (!session.tick()) break;
    }
    e.requested = surgeon.requested();
    const SessionSnapshot snap = session.snapshot();
    e.steps = session.step();
    e.final_state = to_string(session.state());
    e.reason = snap.state_reason;
    e.stuck = !session.finished();
    if (session.state() == SupervisorState::kHold) e.held = true;
  }  // session, backend and policy are gone before RSS is sampled
  e.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  e.rss_kb = resident_set_kb();
  return e;
}

}  // namespace

std::string SoakReport::to_json() const {
  nlohmann::json runs_json = nlohmann::json::array();
  for (const auto& r : runs)
    runs_json.push_back({{"index", r.index},
                         {"trial_seed", r.trial_seed},
                         {"ticks", r.ticks},
                         {"steps", r.steps},
                         {"final_state", r.final_state},
                         {"reason", r.reason},
                         {"stuck", r.stuck},
                         {"held", r.held},
                         {"requested", r.requested},
                         {"wall_s", r.wall_s},
                         {"rss_kb", r.rss_kb}});
  nlohmann::json j = {{"episodes", episodes},
                      {"finished", finished},
                      {"stuck", stuck},
                      {"held", held},
                      {"requests", requests},
                      {"rss_first_kb", rss_first_kb},
                      {"rss_last_kb", rss_last_kb},
                      {"rss_max_kb", rss_max_kb},
                      {"rss_slope_kb_per_episode", rss_slope_kb_per_episode},
                      {"wall_s", wall_s},
                      {"runs", runs_json}};
  return j.dump(1);
}

SoakReport run_soak(const config::AppConfig& cfg, int episodes, const std::string& out_dir,
                    const SoakProgress& progress, const SoakOptions& options) {
  if (episodes < 1) throw ConfigError("soak: --episodes must be at least 1");
  if (cfg.backend != "sim")
    throw ConfigError(cfg.source_file + ": backend: a soak runs on the sim backend, not '" +
                      cfg.backend + "'");
  if (options.tick_bound < 1) throw ConfigError("soak: the tick bound must be at least 1");
  namespace fs = std::filesystem;
  fs::create_directories(out_dir);
  const std::string dir = (fs::path(out_dir) / "episode").string();
  SoakReport r;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < episodes; ++i) {
    SoakEpisode e = run_one(cfg, i, dir, options);
    ++r.episodes;
    if (e.stuck)
      ++r.stuck;
    else
      ++r.finished;
    if (e.held) ++r.held;
    if (e.requested) ++r.requests;
    if (i == 0) r.rss_first_kb = e.rss_kb;
    r.rss_last_kb = e.rss_kb;
    r.rss_max_kb = std::max(r.rss_max_kb, e.rss_kb);
    r.runs.push_back(std::move(e));
    r.rss_slope_kb_per_episode = rss_slope(r.runs);
    r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (progress) progress(r);
  }
  const std::string report = (fs::path(out_dir) / "soak.json").string();
  io::write_file(report, r.to_json() + "\n");
  return r;
}

}  // namespace tissueguard::run
