// The replay backend: a recorded episode fed back as an arm and a camera (hw/replay).
#include "tissueguard/core/error.h"
#include "tissueguard/hw/replay/replay_backend.h"
#include "tissueguard/run/backend_registry.h"

namespace tissueguard::run {
namespace {

loop::Backend make_replay(const config::AppConfig&, const loop::BackendOptions& o) {
  if (o.replay_file.empty())
    throw ConfigError("the replay backend needs a recorded episode (--replay DIR/episode.jsonl)");
  std::shared_ptr<hw::replay::ReplayBackend> rp =
      std::make_shared<hw::replay::ReplayBackend>(o.replay_file);
  loop::Backend b;
  b.kind = "replay";
  b.description = "replay of " + o.replay_file;
  b.fast = true;
  b.arm = &rp->arm();
  b.camera = &rp->camera();
  b.clock = rp.get();
  b.replay = rp.get();
  b.goal = rp->goal_frame();
  b.grasps_m = rp->steps().front().grasps_m;
  hw::replay::ReplayBackend* raw = rp.get();
  b.live_grasps_m = [raw] { return raw->grasps_m(); };
  b.owner = rp;
  return b;
}

const BackendRegistration reg{"replay", make_replay};

}  // namespace
}  // namespace tissueguard::run
