#pragma once
// The configuration's `console:` section converted into the settings of the tiers that use
// it: the console's own (ui) and the view's style (render). The one conversion, for the
// console and for a headless run's final pictures; neither tier reads the configuration.
#include "tissueguard/config/console_settings.h"
#include "tissueguard/render/scene.h"
#include "tissueguard/ui/console_settings.h"

namespace tissueguard::run {

/// The view's colours and point sizes.
render::SceneStyle scene_style(const config::ConsoleSettings& c);
/// Every console setting, the view's style among them.
ui::ConsoleSettings console_settings(const config::ConsoleSettings& c);

}  // namespace tissueguard::run
