// The configuration's console section converted into the console's own settings and the
// view's style: every setting is carried over.
#include "tissueguard/run/console_settings.h"

#include <doctest/doctest.h>

TEST_CASE("every console setting of the configuration reaches the console's own settings") {
  tissueguard::config::ConsoleSettings c;
  c.render_width = 320;
  c.render_height = 200;
  c.point_size_px = 4.5;
  c.grasp_size_px = 11.0;
  c.current_colour = {0.1, 0.2, 0.3};
  c.goal_colour = {0.4, 0.5, 0.6};
  c.grasp_colour = {0.7, 0.8, 0.9};
  c.snapshot_dir = "shots";
  c.bell = false;
  c.refresh_hz = 7.5;
  c.jog_step_mm = 3.5;
  c.jog_step_deg = 9.0;
  const tissueguard::ui::ConsoleSettings s = tissueguard::run::console_settings(c);
  CHECK(s.render_width == 320);
  CHECK(s.render_height == 200);
  CHECK(s.style.point_size_px == doctest::Approx(4.5));
  CHECK(s.style.grasp_size_px == doctest::Approx(11.0));
  CHECK(s.style.current.r == doctest::Approx(0.1));
  CHECK(s.style.current.b == doctest::Approx(0.3));
  CHECK(s.style.goal.g == doctest::Approx(0.5));
  CHECK(s.style.grasp.r == doctest::Approx(0.7));
  CHECK(s.snapshot_dir == "shots");
  CHECK_FALSE(s.bell);
  CHECK(s.refresh_hz == doctest::Approx(7.5));
  CHECK(s.jog_step_mm == doctest::Approx(3.5));
  CHECK(s.jog_step_deg == doctest::Approx(9.0));
}

TEST_CASE("the default configuration gives the console's defaults") {
  const tissueguard::ui::ConsoleSettings s =
      tissueguard::run::console_settings(tissueguard::config::ConsoleSettings{});
  const tissueguard::ui::ConsoleSettings d;
  CHECK(s.render_width == d.render_width);
  CHECK(s.snapshot_dir == d.snapshot_dir);
  CHECK(s.style.current.r == doctest::Approx(d.style.current.r));
  CHECK(s.style.goal.r == doctest::Approx(d.style.goal.r));
  CHECK(s.style.grasp.b == doctest::Approx(d.style.grasp.b));
  CHECK(s.refresh_hz == doctest::Approx(d.refresh_hz));
}
