#pragma once
// The end-of-episode pictures of a headless run: the rendered view (current white/grey,
// goal red, grasp blue) and the episode plots, as the console's snapshot key writes them.
#include <string>

#include "tissueguard/config/app_config.h"

namespace tissueguard::loop {
class Session;
}  // namespace tissueguard::loop
namespace tissueguard::run {

/// Writes DIR/final.png (view with caption) and DIR/plots.png; returns the view's path.
std::string write_final_snapshot(const loop::Session& session, const config::AppConfig& cfg,
                                 const std::string& dir);

}  // namespace tissueguard::run
