// The scenario file schema: every key, its type, range and default (see scenario.h and the
// commented files in config/scenarios/).
#include <cstdlib>
#include <fstream>

#include "tissueguard/config/scenario.h"
#include "tissueguard/config/section.h"
#include "tissueguard/io/yaml_file.h"

#ifndef TG_SOURCE_DIR_DEFAULT
#define TG_SOURCE_DIR_DEFAULT "."
#endif

namespace tissueguard::config {

namespace {

/// `key: x` (a fixed value) or `key: [min, max]`, each within `range`, min <= max.
void interval(Section& s, const std::string& key, hw::Interval& target, Range range) {
  if (!s.has(key)) {
    s.field(key, target.min, range);  // marks the key as read
    return;
  }
  YAML::Node n = s.node()[key];
  if (n.IsSequence()) {
    std::vector<double> v;
    s.vector(key, v, 2, range);
    if (v[0] > v[1]) s.fail(key, "range [min, max] has min > max");
    target = hw::Interval(v[0], v[1]);
  } else {
    double v = 0;
    s.field(key, v, range);
    target = hw::Interval(v);
  }
}

void bind_tissue(Section& s, hw::TissueScenario& t) {
  s.choice("shape", t.shape, {"box", "tapered", "irregular", "dome"});
  interval(s, "length_m", t.length_m, {0.03, 0.30});
  interval(s, "width_m", t.width_m, {0.02, 0.25});
  interval(s, "thickness_m", t.thickness_m, {0.005, 0.10});
  interval(s, "taper", t.taper, {0.2, 5.0});
  interval(s, "irregularity", t.irregularity, {0.0, 0.4});
  s.field("rim_fraction", t.rim_fraction, {0.05, 1.0});
  s.vector("grid", t.grid, 3, {2, 64});
  for (double g : t.grid)
    if (g != static_cast<int>(g)) s.fail("grid", "node counts must be integers");
  s.choice("attachment", t.attachment, {"bottom", "edge", "none"});
  s.finish();
}

void bind_material(Section& s, hw::MaterialScenario& m) {
  s.choice("preset", m.preset, {"1kpa", "5kpa", "10kpa", "chicken", "bovine", "custom"});
  interval(s, "youngs_modulus_pa", m.youngs_modulus_pa, {50, 1e6});
  interval(s, "poisson_ratio", m.poisson_ratio, {0.0, 0.49});
  interval(s, "density_kg_m3", m.density_kg_m3, {10, 3000});
  interval(s, "mass_damping_1_s", m.mass_damping_1_s, {0, 100});
  interval(s, "heterogeneity", m.heterogeneity, {0, 1.5});
  if (m.preset == "custom" && !s.has("youngs_modulus_pa"))
    s.fail("youngs_modulus_pa", "preset 'custom' needs youngs_modulus_pa");
  s.finish();
}

void bind_solver(Section& s, hw::SolverScenario& v) {
  s.field("dt_s", v.dt_s, {0.001, 0.2});
  s.field("cg_iterations", v.cg_iterations, {1, 300});
  s.field("cg_tolerance", v.cg_tolerance, {1e-12, 1e-2});
  s.field("line_search", v.line_search);
  s.field("table_stiffness_1_s2", v.table_stiffness_1_s2, {0, 1e7});
  s.field("table_friction_1_s", v.table_friction_1_s, {0, 1e4});
  s.field("settle_speed_m_s", v.settle_speed_m_s, {1e-6, 0.1});
  s.field("max_settle_s", v.max_settle_s, {0.05, 60});
  s.field("path_step_m", v.path_step_m, {1e-4, 0.05});
  s.field("path_step_rad", v.path_step_rad, {1e-3, 0.5});
  s.field("min_path_steps", v.min_path_steps, {1, 1000});
  s.finish();
}

void bind_grasp(Section& s, hw::GraspScenario& g) {
  s.choice("mode", g.mode, {"top_region", "suboptimal"});
  interval(s, "region_x", g.region_x, {-1, 1});
  interval(s, "region_y", g.region_y, {-1, 1});
  s.field("radius_m", g.radius_m, {0.001, 0.05});
  s.field("min_nodes", g.min_nodes, {1, 64});
  s.finish();
}

void bind_motion(Section& s, hw::MotionScenario& m) {
  interval(s, "translation_x_m", m.translation_x_m, {-0.2, 0.2});
  interval(s, "translation_y_m", m.translation_y_m, {-0.2, 0.2});
  interval(s, "translation_z_m", m.translation_z_m, {-0.1, 0.2});
  interval(s, "rotation_rad", m.rotation_rad, {0, 3.14159});
  s.field("relative_to_length", m.relative_to_length);
  s.finish();
}

void bind_goal(Section& s, hw::GoalScenario& g) {
  s.choice("kind", g.kind, {"transform", "fold", "bimanual"});
  auto motion = s.child("motion");
  bind_motion(motion, g.motion);
  auto left_motion = s.child("left_motion");
  bind_motion(left_motion, g.left_motion);
  auto left_grasp = s.child("left_grasp");
  bind_grasp(left_grasp, g.left_grasp);
  if (g.kind != "bimanual" && (s.has("left_motion") || s.has("left_grasp")))
    s.fail(s.has("left_motion") ? "left_motion" : "left_grasp",
           "only a bimanual goal has a left arm");
  if (g.kind == "bimanual" && !s.has("left_grasp"))
    s.fail("left_grasp", "a bimanual goal needs left_grasp (where the left arm takes hold)");
  if (s.has("made_with_grasp")) {
    if (g.kind != "transform")
      s.fail("made_with_grasp", "only a transform goal can be made by another grasp");
    auto made_with = s.child("made_with_grasp");
    g.made_with_grasp = hw::GraspScenario{};
    bind_grasp(made_with, *g.made_with_grasp);
  }
  interval(s, "fold_lift_m", g.fold_lift_m, {0.0, 0.15});
  interval(s, "fold_carry_x_m", g.fold_carry_x_m, {-0.2, 0.2});
  interval(s, "fold_place_z_m", g.fold_place_z_m, {0.0, 0.15});
  interval(s, "fold_turn_rad", g.fold_turn_rad, {0.0, 3.14159});
  s.finish();
}

void bind_arm(Section& s, hw::ArmScenario& a) {
  s.vector("workspace_min_m", a.workspace_min_m, 3, {-1, 1});
  s.vector("workspace_max_m", a.workspace_max_m, 3, {-1, 1});
  for (int i = 0; i < 3; ++i)
    if (a.workspace_min_m[i] >= a.workspace_max_m[i])
      s.fail("workspace_max_m", "must exceed workspace_min_m in every axis");
  s.field("max_step_translation_m", a.max_step_translation_m, {1e-4, 0.5});
  s.field("max_step_rotation_rad", a.max_step_rotation_rad, {1e-3, 3.14159});
  s.field("max_speed_m_s", a.max_speed_m_s, {1e-3, 1.0});
  s.field("max_rate_rad_s", a.max_rate_rad_s, {1e-3, 10.0});
  s.finish();
}

void bind_camera(Section& s, hw::CameraScenario& c) {
  s.vector("position_m", c.position_m, 3, {-2, 2});
  s.vector("target_m", c.target_m, 3, {-2, 2});
  s.field("width_px", c.width_px, {16, 1920});
  s.field("height_px", c.height_px, {16, 1080});
  s.field("fov_y_deg", c.fov_y_deg, {5, 150});
  s.field("min_range_m", c.min_range_m, {0.0, 1.0});
  s.field("max_range_m", c.max_range_m, {0.01, 5.0});
  if (c.min_range_m >= c.max_range_m) s.fail("max_range_m", "must exceed min_range_m");
  s.choice("method", c.method, {"raycast", "osmesa"});
  double d2 = 0;
  for (int i = 0; i < 3; ++i)
    d2 += (c.position_m[i] - c.target_m[i]) * (c.position_m[i] - c.target_m[i]);
  if (d2 < 1e-6) s.fail("target_m", "camera target coincides with its position");
  s.finish();
}

}  // namespace

hw::Scenario load_scenario(const std::string& path) {
  YAML::Node root = io::load_yaml_file(path);
  Section top(root, path, "");
  hw::Scenario sc;
  sc.source_file = path;
  top.require("name");
  top.field("name", sc.name);
  if (sc.name.empty()) top.fail("name", "must not be empty");
  top.field("id", sc.id, {0, 4294967295.0});
  top.field("description", sc.description);
  auto tissue = top.child("tissue");
  bind_tissue(tissue, sc.tissue);
  auto material = top.child("material");
  bind_material(material, sc.material);
  auto solver = top.child("solver");
  bind_solver(solver, sc.solver);
  auto grasp = top.child("grasp");
  bind_grasp(grasp, sc.grasp);
  auto goal = top.child("goal");
  bind_goal(goal, sc.goal);
  auto arm = top.child("arm");
  bind_arm(arm, sc.arm);
  auto camera = top.child("camera");
  bind_camera(camera, sc.camera);
  top.finish();
  return sc;
}

std::string resolve_scenario_path(const std::string& name_or_path) {
  if (std::ifstream(name_or_path)) return name_or_path;
  std::string root = TG_SOURCE_DIR_DEFAULT;
  if (const char* env = std::getenv("TG_SOURCE_DIR")) root = env;
  std::string p = root + "/config/scenarios/" + name_or_path;
  if (p.size() < 5 || p.substr(p.size() - 5) != ".yaml") p += ".yaml";
  if (std::ifstream(p)) return p;
  return name_or_path;  // load_scenario names the missing file
}

}  // namespace tissueguard::config
