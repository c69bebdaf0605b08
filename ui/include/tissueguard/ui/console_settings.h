#pragma once
// The console's own settings: its view's size and style, snapshots, bell, refresh and jog
// steps. The application fills them from the configuration's `console:` section; the console
// never reads the configuration.
#include <string>

#include "tissueguard/render/scene.h"

namespace tissueguard::ui {

struct ConsoleSettings {
  int render_width{640};                  ///< off-screen view width [px]
  int render_height{480};                 ///< off-screen view height [px]
  render::SceneStyle style;               ///< point sizes and colours of the view
  std::string snapshot_dir{"snapshots"};  ///< where snapshots go
  bool bell{true};                        ///< terminal bell on an intervention request
  double refresh_hz{15.0};                ///< screen refresh rate [Hz]
  double jog_step_mm{2.0};                ///< keyboard jog step in TELEOP [mm]
  double jog_step_deg{5.0};               ///< keyboard jog rotation step [deg]
};

}  // namespace tissueguard::ui
