// Pixel checks of the OSMesa renderer on scenes whose projection is known by hand.
#include <doctest/doctest.h>

#include <chrono>
#include <cmath>
#include <random>

#include "tissueguard/render/cloud_renderer.h"

using namespace tissueguard::render;

namespace {

constexpr double kPi = 3.14159265358979323846;

// Top-down camera: at elevation 90 deg and azimuth -90 deg the screen shows +x to the right
// and +y up (see orbit_camera.h). With the target at the origin, distance d and vertical
// field of view f, a point (x, y, 0) lands at column W/2 + x / (d tan(f/2)) * H/2 and row
// H/2 - y / (d tan(f/2)) * H/2 (square pixels).
OrbitCamera top_down(double distance) {
  OrbitCamera c;
  c.target_m = {0, 0, 0};
  c.azimuth_rad = -kPi / 2;
  c.elevation_rad = kPi / 2;
  c.distance_m = distance;
  c.fov_y_deg = 90.0;  // tan(45 deg) = 1: a point at x = d maps to the image's edge
  return c;
}

Scene bare_scene() {
  Scene s;
  s.show_grid = false;
  s.style.shade_current_by_height = false;
  s.style.background = {0, 0, 0};
  s.style.goal = {1, 0, 0};
  s.style.current = {1, 1, 1};
  s.style.grasp = {0, 0, 1};
  s.style.point_size_px = 5;
  s.style.grasp_size_px = 11;
  return s;
}

Eigen::Matrix3Xf one_point(float x, float y, float z) {
  Eigen::Matrix3Xf m(3, 1);
  m << x, y, z;
  return m;
}

bool is_red(Rgba c) { return c.r > 200 && c.g < 40 && c.b < 40; }
bool is_black(Rgba c) { return c.r < 10 && c.g < 10 && c.b < 10; }

}  // namespace

TEST_CASE("a goal point at +x, +y appears red in the upper right quadrant, background elsewhere") {
  CloudRenderer r;
  Scene s = bare_scene();
  // d = 1 m, fov 90 deg, W = H = 200: (0.5, 0.5) -> column 100 + 0.5 * 100 = 150,
  // row 100 - 0.5 * 100 = 50.
  s.goal_m = one_point(0.5f, 0.5f, 0.0f);
  const Image img = r.render(s, top_down(1.0), 200, 200);
  REQUIRE(img.width == 200);
  REQUIRE(img.height == 200);
  CHECK(is_red(img.at(150, 50)));
  CHECK(is_red(img.at(149, 49)));
  // The mirrored positions (wrong orientation) must be background.
  CHECK(is_black(img.at(50, 50)));
  CHECK(is_black(img.at(150, 150)));
  CHECK(is_black(img.at(50, 150)));
  // Far from the 5 px point: background.
  int red = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      if (is_red(img.at(x, y))) {
        ++red;
        CHECK(std::abs(x - 150) <= 3);
        CHECK(std::abs(y - 50) <= 3);
      }
  CHECK(red >= 16);  // a 5x5 square point, give or take rasterisation at the edge
  CHECK(red <= 36);
}

TEST_CASE("the grasp point is drawn blue and larger than cloud points") {
  CloudRenderer r;
  Scene s = bare_scene();
  s.grasp_point_m = Eigen::Vector3d(-0.5, -0.5, 0.0);  // -> column 50, row 150
  const Image img = r.render(s, top_down(1.0), 200, 200);
  int blue = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const Rgba c = img.at(x, y);
      if (c.b > 200 && c.r < 40 && c.g < 40) ++blue;
    }
  const Rgba centre = img.at(50, 150);
  CHECK(centre.b > 200);
  CHECK(centre.r < 40);
  CHECK(blue >= 100);  // 11 x 11 = 121 pixels
  CHECK(blue <= 144);
}

TEST_CASE("the current cloud is drawn in front of the goal where they coincide") {
  CloudRenderer r;
  Scene s = bare_scene();
  s.goal_m = one_point(0.0f, 0.0f, 0.0f);
  s.current_m = one_point(0.0f, 0.0f, 0.01f);  // 1 cm nearer the camera above
  const Image img = r.render(s, top_down(1.0), 100, 100);
  const Rgba c = img.at(50, 50);
  CHECK(c.r > 200);
  CHECK(c.g > 200);  // white, not red
  CHECK(c.b > 200);
}

TEST_CASE("a non-square frame keeps square pixels and the right orientation") {
  CloudRenderer r;
  Scene s = bare_scene();
  // W = 300, H = 100: the vertical half-height is d tan(45) = 1 m over 50 px, so 1 px =
  // 0.02 m both ways; x = 1.0 m -> column 150 + 50 = 200, y = -0.5 -> row 50 + 25 = 75.
  s.goal_m = one_point(1.0f, -0.5f, 0.0f);
  const Image img = r.render(s, top_down(1.0), 300, 100);
  CHECK(is_red(img.at(200, 75)));
  CHECK(is_black(img.at(100, 75)));
  CHECK(is_black(img.at(200, 25)));
}

TEST_CASE("the table grid is drawn under the clouds and can be turned off") {
  CloudRenderer r;
  Scene s = bare_scene();
  s.goal_m = one_point(0.0f, 0.0f, 0.0f);
  s.show_grid = true;
  s.table_z_m = -0.01;
  s.style.grid = {0, 1, 0};
  const Image with = r.render(s, top_down(0.3), 120, 120);
  s.show_grid = false;
  const Image without = r.render(s, top_down(0.3), 120, 120);
  auto green = [](const Image& im) {
    int n = 0;
    for (int y = 0; y < im.height; ++y)
      for (int x = 0; x < im.width; ++x) {
        const Rgba c = im.at(x, y);
        if (c.g > 150 && c.r < 50) ++n;
      }
    return n;
  };
  CHECK(green(with) > 200);
  CHECK(green(without) == 0);
}

TEST_CASE("fit_camera centres the view on the clouds") {
  Scene s;
  s.goal_m = Eigen::Matrix3Xf(3, 2);
  s.goal_m << 0.1f, 0.3f, 0.0f, 0.2f, 0.05f, 0.05f;  // columns (0.1,0,0.05), (0.3,0.2,0.05)
  const OrbitCamera c = fit_camera(s);
  CHECK(c.target_m.x() == doctest::Approx(0.2));
  CHECK(c.target_m.y() == doctest::Approx(0.1));
  CHECK(c.target_m.z() == doctest::Approx(0.05));
  CHECK(c.distance_m > 0.1414);  // at least the bounding radius sqrt(0.02)
}

TEST_CASE("rendering 2 x 1024 points at 640 x 480 again and again gives the same image") {
  CloudRenderer r;
  Scene s;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-0.05f, 0.05f);
  s.current_m = Eigen::Matrix3Xf(3, 1024);
  s.goal_m = Eigen::Matrix3Xf(3, 1024);
  for (int i = 0; i < 1024; ++i) {
    s.current_m.col(i) << u(rng), u(rng), 0.02f + 0.2f * u(rng);
    s.goal_m.col(i) << u(rng), u(rng), 0.03f + 0.2f * u(rng);
  }
  s.grasp_point_m = Eigen::Vector3d(0, 0, 0.03);
  const OrbitCamera cam = fit_camera(s);
  // Speed is measured by `tissueguard bench`, not asserted here (tests check behaviour);
  // what must hold is that repeated frames from one context are identical.
  const auto first = r.render(s, cam, 640, 480);
  const int n = 20;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < n; ++i) CHECK(r.render(s, cam, 640, 480).rgba == first.rgba);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() / n;
  MESSAGE("render 2 x 1024 points at 640x480: " << ms << " ms");
}
