#pragma once
#include <string>
#include <vector>

namespace tissueguard::config {

/// The ncurses console and the off-screen renderer.
struct ConsoleSettings {
  int render_width{640};          ///< off-screen view width [px]
  int render_height{480};         ///< off-screen view height [px]
  double point_size_px{3.0};      ///< cloud point size [px]
  double grasp_size_px{9.0};      ///< grasp point size [px]
  std::vector<double> current_colour{0.85, 0.85, 0.85};  ///< RGB [0..1]
  std::vector<double> goal_colour{0.9, 0.15, 0.1};
  std::vector<double> grasp_colour{0.15, 0.35, 1.0};
  std::string snapshot_dir{"snapshots"};  ///< where snapshots go
  bool bell{true};                ///< terminal bell on an intervention request
  double refresh_hz{15.0};        ///< screen refresh rate [Hz]
  double jog_step_mm{2.0};        ///< keyboard jog step in TELEOP [mm]
  double jog_step_deg{5.0};       ///< keyboard jog rotation step [deg]
};

}  // namespace tissueguard::config
