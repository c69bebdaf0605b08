#include <doctest/doctest.h>

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "tissueguard/config/app_config.h"
#include "tissueguard/config/section.h"
#include "tissueguard/core/error.h"

using namespace tissueguard;

namespace {
std::string write_temp(const std::string& name, const std::string& text) {
  std::string path = "/tmp/tg_config_test_" + name + ".yaml";
  std::ofstream(path) << text;
  return path;
}
std::string error_of(const std::string& path) {
  try {
    config::load_app_config(path);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("the shipped default configuration loads") {
  auto c = config::load_app_config(std::string(TG_SOURCE_DIR) + "/config/default.yaml");
  CHECK(c.backend == "sim");
  CHECK(c.servo.max_steps > 0);
}

TEST_CASE("a good file sets the values it names and keeps the other defaults") {
  auto p = write_temp("good", "servo:\n  max_steps: 7\n  meta_policy:\n    mode: either\n");
  auto c = config::load_app_config(p);
  CHECK(c.servo.max_steps == 7);
  CHECK(c.servo.meta.mode == ThresholdMode::kEither);
  CHECK(c.servo.termination_mm == doctest::Approx(1.0));
}

TEST_CASE("an unknown key is an error naming file, line and key path") {
  auto p = write_temp("unknown", "servo:\n  max_steps: 7\n  max_stepz: 3\n");
  CHECK(error_of(p) == p + ":3: servo.max_stepz: unknown setting");
}

TEST_CASE("a wrong type is an error naming file, line and key path") {
  auto p = write_temp("type", "servo:\n  termination_mm: fast\n");
  CHECK(error_of(p) == p + ":2: servo.termination_mm: expected a number, got 'fast'");
}

TEST_CASE("an out-of-range value is an error with the allowed range") {
  auto p = write_temp("range", "servo:\n  limits:\n    max_translation_m: 0.5\n");
  CHECK(error_of(p) == p + ":3: servo.limits.max_translation_m: value 0.5 is out of range [1e-05, 0.05]");
}

TEST_CASE("the real-time rest wait's settings are range-checked") {
  auto neg = write_temp("settle", "servo:\n  settle_s: -0.1\n");
  CHECK(error_of(neg) == neg + ":2: servo.settle_s: value -0.1 is out of range [0, 30]");
  auto zero = write_temp("rest_timeout", "servo:\n  rest_timeout_s: 0\n");
  CHECK(error_of(zero) == zero + ":2: servo.rest_timeout_s: value 0 is out of range [0.1, 600]");
}

TEST_CASE("a bad choice lists the allowed values") {
  auto p = write_temp("choice", "backend: gazebo\n");
  CHECK(error_of(p) == p + ":1: backend: 'gazebo' is not one of: sim, dvrk, replay");
}

TEST_CASE("a YAML syntax error and a missing file are config errors") {
  auto p = write_temp("syntax", "servo:\n  max_steps: [1, 2\n");
  CHECK(error_of(p).find("YAML syntax error") != std::string::npos);
  CHECK(error_of(p).rfind(p + ":", 0) == 0);
  CHECK(error_of("/nonexistent/tg.yaml") == "/nonexistent/tg.yaml: cannot open file: No such file or directory");
}

TEST_CASE("an integer field rejects fractions and a vector field checks its length") {
  CHECK(error_of(write_temp("int", "servo:\n  max_steps: 2.5\n")).find("expected an integer") !=
        std::string::npos);
  CHECK(error_of(write_temp("vec", "servo:\n  cloud:\n    crop_min_m: [0, 0]\n"))
            .find("expected 3 numbers, got 2") != std::string::npos);
  CHECK(error_of(write_temp("section", "servo: 3\n")).find("expected a map") != std::string::npos);
}

TEST_CASE("a thresholds file from calibrate replaces the meta-policy's mode and thresholds") {
  const std::string th = write_temp("thresholds",
                                    "# from tissueguard calibrate\nmeta_policy:\n  mode: rotation\n"
                                    "  position_threshold_mm2: 2.5\n  rotation_threshold_rad: -0.125\n"
                                    "calibration:\n  report: '{}'\n");
  auto p = write_temp("with_thresholds", "servo:\n  meta_policy:\n    mode: either\n    thresholds_file: " + th + "\n");
  auto c = config::load_app_config(p);
  CHECK(c.servo.meta.mode == ThresholdMode::kRotation);
  CHECK(c.servo.meta.position_threshold_mm2 == doctest::Approx(2.5));
  CHECK(c.servo.meta.rotation_threshold_rad == doctest::Approx(-0.125));
  CHECK(c.servo.thresholds_file == th);
}

TEST_CASE("a thresholds file sets the completion check when it names it and leaves it otherwise") {
  const std::string with =
      write_temp("thresholds_completion",
                 "meta_policy:\n  mode: position\n  position_threshold_mm2: 2.5\n"
                 "  rotation_threshold_rad: -0.125\n  completion_check: true\n"
                 "  completion_threshold_mm2: 1.75\n");
  auto p =
      write_temp("with_completion", "servo:\n  meta_policy:\n    thresholds_file: " + with + "\n");
  auto c = config::load_app_config(p);
  CHECK(c.servo.meta.completion_check);
  CHECK(c.servo.meta.completion_threshold_mm2 == doctest::Approx(1.75));
  CHECK_FALSE(c.servo.meta.progress_check);  // not named: the configuration's (off)
  CHECK(c.servo.meta.steps == CheckSteps::kFirst);
  // A file may check its u(1) thresholds at every step; one that does not say leaves the
  // configuration's steps, and a value other than first, every or none is refused.
  const std::string every =
      write_temp("thresholds_every",
                 "meta_policy:\n  mode: position\n  position_threshold_mm2: 2.5\n"
                 "  rotation_threshold_rad: -0.125\n  steps: every\n");
  auto e = config::load_app_config(
      write_temp("with_every", "servo:\n  meta_policy:\n    thresholds_file: " + every + "\n"));
  CHECK(e.servo.meta.steps == CheckSteps::kEvery);
  // steps: none (a file fitted without the slope check) loads as well.
  const std::string none =
      write_temp("thresholds_none",
                 "meta_policy:\n  mode: position\n  position_threshold_mm2: 2.5\n"
                 "  rotation_threshold_rad: -0.125\n  steps: none\n  view_check: true\n");
  auto nn = config::load_app_config(
      write_temp("with_none", "servo:\n  meta_policy:\n    thresholds_file: " + none + "\n"));
  CHECK(nn.servo.meta.steps == CheckSteps::kNone);
  CHECK(nn.servo.meta.view_check);
  auto kept = config::load_app_config(
      write_temp("with_every_config",
                 "servo:\n  meta_policy:\n    steps: every\n    thresholds_file: " + with + "\n"));
  CHECK(kept.servo.meta.steps == CheckSteps::kEvery);
  const std::string listed =
      write_temp("thresholds_list",
                 "meta_policy:\n  mode: position\n  position_threshold_mm2: 2.5\n"
                 "  rotation_threshold_rad: -0.125\n  steps: list\n");
  CHECK(error_of(write_temp("with_list",
                            "servo:\n  meta_policy:\n    thresholds_file: " + listed + "\n"))
            .find("steps") != std::string::npos);
  const std::string progress =
      write_temp("thresholds_progress",
                 "meta_policy:\n  mode: position\n  position_threshold_mm2: 2.5\n"
                 "  rotation_threshold_rad: -0.125\n  progress_check: true\n"
                 "  progress_min_ratio: 0.4\n");
  auto pp = write_temp("with_progress",
                       "servo:\n  meta_policy:\n    thresholds_file: " + progress + "\n");
  auto pc = config::load_app_config(pp);
  CHECK(pc.servo.meta.progress_check);
  CHECK(pc.servo.meta.progress_min_ratio == doctest::Approx(0.4));
  CHECK_FALSE(pc.servo.meta.view_check);  // not named in the file: the configuration's (off)
  const std::string view =
      write_temp("thresholds_view",
                 "meta_policy:\n  mode: position\n  position_threshold_mm2: 2.5\n"
                 "  rotation_threshold_rad: -0.125\n  view_check: true\n"
                 "  view_min_ratio: 0.45\n  view_last_step: 3\n");
  auto vc = config::load_app_config(
      write_temp("with_view", "servo:\n  meta_policy:\n    thresholds_file: " + view + "\n"));
  CHECK(vc.servo.meta.view_check);
  CHECK(vc.servo.meta.view_min_ratio == doctest::Approx(0.45));
  CHECK(vc.servo.meta.view_last_step == 3);
  CHECK(vc.servo.meta.view_min_distance_mm == doctest::Approx(3.0));  // the configuration's
  const std::string bad_view =
      write_temp("thresholds_bad_view",
                 "meta_policy:\n  mode: position\n  position_threshold_mm2: 2.5\n"
                 "  rotation_threshold_rad: -0.125\n  view_last_step: 0\n");
  CHECK(error_of(write_temp("with_bad_view",
                            "servo:\n  meta_policy:\n    thresholds_file: " + bad_view + "\n"))
            .find("view_last_step") != std::string::npos);
  const std::string older =
      write_temp("thresholds_older",
                 "meta_policy:\n  mode: position\n  position_threshold_mm2: 2.5\n"
                 "  rotation_threshold_rad: -0.125\n");
  auto q = write_temp("with_older",
                      "servo:\n  meta_policy:\n    completion_check: true\n"
                      "    completion_threshold_mm2: 3.0\n    thresholds_file: " +
                          older + "\n");
  auto d = config::load_app_config(q);
  CHECK(d.servo.meta.completion_check);
  CHECK(d.servo.meta.completion_threshold_mm2 == doctest::Approx(3.0));
  auto bad =
      write_temp("bad_completion", "servo:\n  meta_policy:\n    completion_threshold_mm2: -1\n");
  CHECK(error_of(bad).find("completion_threshold_mm2") != std::string::npos);
}

TEST_CASE("a missing or bad thresholds file is an error naming the file and key") {
  auto missing = write_temp("missing_thresholds", "servo:\n  meta_policy:\n    thresholds_file: /nonexistent/t.yaml\n");
  const std::string e1 = error_of(missing);
  CHECK(e1.find("thresholds_file") != std::string::npos);
  CHECK(e1.find("file not found") != std::string::npos);
  const std::string bad = write_temp("bad_thresholds", "meta_policy:\n  mode: position\n  position_threshold_mm2: lots\n"
                                                       "  rotation_threshold_rad: 0.1\n");
  auto p = write_temp("with_bad_thresholds", "servo:\n  meta_policy:\n    thresholds_file: " + bad + "\n");
  const std::string e2 = error_of(p);
  CHECK(e2.find(bad) != std::string::npos);
  CHECK(e2.find("position_threshold_mm2") != std::string::npos);
  const std::string partial = write_temp("partial_thresholds", "meta_policy:\n  mode: position\n");
  auto q = write_temp("with_partial_thresholds", "servo:\n  meta_policy:\n    thresholds_file: " + partial + "\n");
  CHECK(error_of(q).find("required setting is missing") != std::string::npos);
}

TEST_CASE(
    "the built-in defaults are the values config/default.yaml gives, and it gives every setting") {
  // One source of defaults: a setting left out of a config file must mean what the shipped
  // file says it means.
  config::SettingsRecord shipped, builtin;
  config::load_app_config(std::string(TG_SOURCE_DIR) + "/config/default.yaml", &shipped);
  config::load_app_config(write_temp("all_defaults", "{}\n"), &builtin);
  REQUIRE(builtin.size() > 80);
  CHECK(builtin.count("policy.batched") == 1);
  for (const auto& [key, v] : builtin) {
    INFO("setting: " << key);
    REQUIRE(shipped.count(key) == 1);
    CHECK_MESSAGE(shipped.at(key).given, "config/default.yaml does not list it");
    // The one exception: the shipped file names the shipped calibration, while a file that
    // leaves the key out keeps the thresholds it gives itself (nothing it says is replaced).
    if (key == "servo.meta_policy.thresholds_file") {
      CHECK(v.value == "");
      CHECK(shipped.at(key).value == "config/thresholds.yaml");
      continue;
    }
    CHECK(shipped.at(key).value == v.value);
  }
  CHECK(shipped.size() == builtin.size());
}

TEST_CASE("a key given twice in one map is refused with both lines, at any depth") {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"backend: sim\nbackend: dvrk\n", ":2: backend: duplicate key (first given at line 1)"},
      {"servo:\n  max_steps: 3\n  termination_mm: 1\n  max_steps: 4\n",
       ":4: servo.max_steps: duplicate key (first given at line 2)"},
      {"servo:\n  meta_policy:\n    mode: position\n    mode: either\n",
       ":4: servo.meta_policy.mode: duplicate key"},
      {"servo: {max_steps: 3, max_steps: 4}\n", ":1: servo.max_steps: duplicate key"},
      {"servo:\n  max_steps: 3\nservo:\n  termination_mm: 1\n", ":3: servo: duplicate key"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const auto p = write_temp("dup" + std::to_string(i), cases[i].first);
    INFO(cases[i].first);
    CHECK(error_of(p).rfind(p + cases[i].second, 0) == 0);
  }
  // The same key in two different maps is fine.
  CHECK(error_of(
            write_temp("dup_ok",
                       "servo:\n  limits:\n    max_translation_m: 0.004\nros:\n  max_step_m: 0.01\n"
                       "sim:\n  seed: 2\nconsole:\n  render_width: 320\n")) == "");
}

TEST_CASE("an empty file, a null document and a second document are refused") {
  for (const std::string text : {"", "\n\n", "# only a comment\n", "~\n", "---\n"}) {
    const auto p = write_temp("empty", text);
    INFO("'" << text << "'");
    CHECK(error_of(p) == p + ": the file is empty (write {} for all defaults)");
  }
  for (const std::string text : {"servo:\n  max_steps: 3\n---\nservo:\n  max_steps: 9\n",
                                 "{}\n---\n{}\n", "---\nbackend: sim\n...\n---\nbackend: dvrk\n"}) {
    const auto p = write_temp("two_docs", text);
    INFO(text);
    CHECK(error_of(p).find("a second YAML document") != std::string::npos);
  }
  CHECK(error_of(write_temp("explicit_defaults", "{}\n")) == "");
  CHECK(error_of(write_temp("one_doc_marked", "---\nbackend: sim\n...\n")) == "");
}

TEST_CASE("a directory given as a YAML file is named") {
  CHECK(error_of("/tmp") == "/tmp: is a directory, not a YAML file");
}

TEST_CASE("a duplicate key made through an anchor and an alias, or a merge key, is refused") {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"servo:\n  &k max_steps: 3\n  *k : 1\n", ":3: servo.max_steps: duplicate key"},
      {"&b backend: sim\n*b : dvrk\n", ":2: backend: duplicate key (first given at line 1)"},
      {"base: &base {max_steps: 3}\nservo:\n  <<: *base\n  max_steps: 1\n",
       ":3: servo.<<: merge keys ('<<') are not accepted"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const auto p = write_temp("alias" + std::to_string(i), cases[i].first);
    INFO(cases[i].first);
    const std::string e = error_of(p);
    CHECK_MESSAGE(e.rfind(p + cases[i].second, 0) == 0, e);
  }
  // An alias as a value is a value like any other.
  CHECK(error_of(write_temp("alias_ok", "servo:\n  max_steps: &n 3\n  meta_policy:\n    "
                                        "position_threshold_mm2: *n\n")) == "");
}

TEST_CASE("a section or list with no entries is refused, not taken for all defaults") {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"servo:\n  # max_steps: 3\n", ":1: servo: the section is empty"},
      {"servo: ~\n", ":1: servo: the section is empty"},
      {"servo:\n  meta_policy:\n", ":2: servo.meta_policy: the section is empty"},
      {"ros:\n  max_step_m: 0.01\nsim: null\n", ":3: sim: the section is empty"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const auto p = write_temp("null_section" + std::to_string(i), cases[i].first);
    INFO(cases[i].first);
    const std::string e = error_of(p);
    CHECK_MESSAGE(e.rfind(p + cases[i].second, 0) == 0, e);
  }
  CHECK(error_of(write_temp("empty_map_ok", "servo: {}\n")) == "");
}

TEST_CASE("a configuration from a pipe is read once, and its settings are the ones used") {
  int fd[2];
  REQUIRE(::pipe(fd) == 0);
  const std::string text = "servo:\n  max_steps: 1\n";
  REQUIRE(::write(fd[1], text.data(), text.size()) == static_cast<ssize_t>(text.size()));
  ::close(fd[1]);
  const std::string path = "/dev/fd/" + std::to_string(fd[0]);
  const config::AppConfig c = config::load_app_config(path);
  ::close(fd[0]);
  CHECK(c.servo.max_steps == 1);
}

TEST_CASE("a file larger than a configuration is refused without reading it whole") {
  const std::string p = "/tmp/tg_config_test_huge.yaml";
  {
    std::ofstream out(p);
    const std::string line = "# " + std::string(1000, 'x') + "\n";
    for (int i = 0; i < 17 * 1024; ++i) out << line;
  }
  CHECK(error_of(p).find("larger than 16 MiB") != std::string::npos);
  std::remove(p.c_str());
}

TEST_CASE("a path a configuration names resolves beside it or in the source tree, never the current folder") {
  namespace fs = std::filesystem;
  const fs::path here = fs::temp_directory_path() / ("tg_config_test_cwd_" + std::to_string(::getpid()));
  fs::remove_all(here);
  fs::create_directories(here / "assets/ensemble");
  fs::create_directories(here / "config/scenarios");
  std::ofstream(here / "assets/ensemble/manifest.yaml") << "format: planted\n";
  std::ofstream(here / "config/thresholds.yaml") << "meta_policy: {mode: either}\n";
  std::ofstream(here / "config/scenarios/default.yaml") << "planted: true\n";
  const fs::path before = fs::current_path();
  fs::current_path(here);
  const std::string src = TG_SOURCE_DIR;
  const config::AppConfig shipped = config::load_app_config(src + "/config/default.yaml");
  CHECK(shipped.policy.ensemble_dir == src + "/assets/ensemble");
  CHECK(shipped.servo.thresholds_file == src + "/config/thresholds.yaml");
  CHECK(shipped.scenario == src + "/config/scenarios/default.yaml");
  // A file of the user's own names its own data, beside it.
  fs::create_directories(here / "mine/ens");
  std::ofstream(here / "mine/c.yaml") << "policy:\n  ensemble_dir: ens\n";
  const config::AppConfig mine = config::load_app_config((here / "mine/c.yaml").string());
  CHECK(mine.policy.ensemble_dir == (here / "mine/ens").string());
  fs::current_path(before);
  fs::remove_all(here);
}

TEST_CASE("an impossible path in a configuration is refused naming the file, line and key") {
  const std::string name(300, 'a');
  const auto p = write_temp("long_path", "backend: sim\nscenario: " + name + "\n");
  const std::string e = error_of(p);
  CHECK_MESSAGE(e.rfind(p + ":2: scenario: a name in the path is 300 characters long", 0) == 0, e);
  std::string deep;
  for (int i = 0; i < 500; ++i) deep += "abcdefgh/";
  const auto q = write_temp("deep_path", "policy:\n  ensemble_dir: " + deep + "\n");
  const std::string f = error_of(q);
  CHECK_MESSAGE(f.rfind(q + ":2: policy.ensemble_dir: the path is 4500 characters long", 0) == 0, f);
  const auto th = write_temp("long_thresholds",
                             "servo:\n  meta_policy:\n    thresholds_file: " + name + ".yaml\n");
  CHECK(error_of(th).rfind(th + ":3: servo.meta_policy.thresholds_file: a name in the path", 0) == 0);
}

TEST_CASE("a path no file names resolves in the source tree only, not the current folder") {
  namespace fs = std::filesystem;
  const fs::path here = fs::temp_directory_path() / ("tg_config_test_nofile_" + std::to_string(::getpid()));
  fs::remove_all(here);
  fs::create_directories(here / "assets/ensemble");
  const fs::path before = fs::current_path();
  fs::current_path(here);
  CHECK(config::resolve_named_path("", "assets/ensemble") ==
        std::string(TG_SOURCE_DIR) + "/assets/ensemble");
  CHECK(config::resolve_named_path("", "nowhere/else") == "nowhere/else");
  fs::current_path(before);
  fs::remove_all(here);
}
