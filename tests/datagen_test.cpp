// The dataset generator: same seed -> same samples, valid samples, sharding, resume.
#include "tissueguard/hw/sim/datagen.h"

#include <doctest/doctest.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <set>
#include <sstream>
#include <string>

#include "tissueguard/config/scenario.h"
#include "tissueguard/core/error.h"
#include "tissueguard/hw/sim/sample_generator.h"
#include "tissueguard/io/dataset.h"
#include "tissueguard/io/output.h"

namespace fs = std::filesystem;
using namespace tissueguard;
using namespace tissueguard::hw::sim;

namespace {
hw::Scenario scenario() {
  return config::load_scenario(std::string(TG_SOURCE_DIR) + "/config/scenarios/default.yaml");
}
GeneratorOptions small() {
  GeneratorOptions o;
  o.points = 256;  // keeps the test fast; the network uses 1024
  return o;
}
std::string bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}
fs::path fresh(const std::string& n) {
  fs::path d = fs::temp_directory_path() / ("tg_datagen_" + n + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}
// Shard 0 of 2 of the default scenario, 8 samples in all, written into d.
DatagenOptions first_of_two_shards(const fs::path& d, const hw::SimSettings& sim) {
  DatagenOptions o;
  o.count = 8;
  o.seed = 2;
  o.shards = 2;
  o.generator = small();
  o.out_dir = d.string();
  o.shard = 0;
  o.scenario_arg = "default";
  run_datagen(scenario(), sim, o);
  return o;
}
}  // namespace

TEST_CASE("the same seed gives bit-identical samples; another seed gives others") {
  const auto sc = scenario();
  hw::SimSettings sim;
  SampleGenerator a(sc, sim, small()), b(sc, sim, small());
  std::vector<io::Sample> sa, sb;
  std::string ra, rb;
  int compared = 0;
  for (std::uint64_t g = 0; g < 3; ++g) {
    const bool oka = a.group(11, g, sa, ra), okb = b.group(11, g, sb, rb);
    REQUIRE(oka == okb);
    if (!oka) continue;
    REQUIRE(sa.size() == sb.size());
    for (std::size_t i = 0; i < sa.size(); ++i) {
      CHECK(sa[i].seed == sb[i].seed);
      CHECK((sa[i].current - sb[i].current).cwiseAbs().maxCoeff() == 0.0f);
      CHECK((sa[i].goal - sb[i].goal).cwiseAbs().maxCoeff() == 0.0f);
      CHECK(sa[i].translation_m[0] == sb[i].translation_m[0]);
      ++compared;
    }
  }
  CHECK(compared > 0);
  std::vector<io::Sample> sc2;
  std::string rc;
  REQUIRE(a.group(12, 0, sc2, rc));
  REQUIRE(b.group(11, 0, sb, rb));
  CHECK((sc2[0].goal - sb[0].goal).cwiseAbs().maxCoeff() > 1e-4f);
}

TEST_CASE("samples are well-formed: finite, the manipulation channel marks the grasp, a rotation") {
  const auto sc = scenario();
  SampleGenerator gen(sc, hw::SimSettings{}, small());
  std::vector<io::Sample> s;
  std::string reason;
  int groups = 0;
  for (std::uint64_t g = 0; g < 6 && s.empty(); ++g, ++groups) gen.group(3, g, s, reason);
  REQUIRE_FALSE(s.empty());
  for (const auto& x : s) {
    CHECK(x.current.rows() == 4);
    CHECK(x.current.cols() == 256);
    CHECK(x.current.allFinite());
    CHECK(x.goal.allFinite());
    // The loop's manipulation_neighbours (50) of the 256 points flagged, and they are the
    // nearest to the grasp point: every flagged point is closer than every unflagged one.
    CHECK(x.current.row(3).sum() == static_cast<float>(small().input.manipulation_neighbours));
    float flagged_max = 0, other_min = 1e9f;
    for (int i = 0; i < 256; ++i) {
      const float d = (x.current.col(i).head<3>() - x.grasp_m[0]).norm();
      if (x.current(3, i) == 1.0f) flagged_max = std::max(flagged_max, d);
      else other_min = std::min(other_min, d);
    }
    CHECK(flagged_max <= other_min);
    CHECK(flagged_max < 0.08f);  // a fifth of the visible points of a 10-20 x 7.5-13 cm tissue
    CHECK((x.rotation[0] * x.rotation[0].transpose() - Eigen::Matrix3f::Identity()).norm() < 1e-5f);
    CHECK(x.rotation[0].determinant() == doctest::Approx(1.0).epsilon(1e-5));
  }
  // Along one motion the remaining translation shrinks towards the final state.
  CHECK(s.front().translation_m[0].norm() >= s.back().translation_m[0].norm());
}

TEST_CASE("a group is two-sided: back towards the start, both ways around the goal, and zero targets") {
  const auto sc = scenario();
  SampleGenerator gen(sc, hw::SimSettings{}, small());
  std::vector<io::Sample> s;
  std::string reason;
  for (std::uint64_t g = 0; g < 6 && s.empty(); ++g) gen.group(3, g, s, reason);
  REQUIRE_FALSE(s.empty());
  const Eigen::Vector3f forward = s.front().translation_m[0];  // the start, towards the goal
  REQUIRE(forward.norm() > 0.005f);
  int backward = 0, zero = 0, mirrored = 0;
  for (const auto& x : s) {
    const Eigen::Vector3f t = x.translation_m[0];
    if (t.dot(forward) < 0) ++backward;
    if (t.norm() == 0.0f) {
      ++zero;
      CHECK((x.rotation[0] - Eigen::Matrix3f::Identity()).norm() < 1e-6f);
      // A second capture: the same state, other sensor noise.
      CHECK((x.current.topRows(3) - x.goal).cwiseAbs().maxCoeff() > 0.0f);
    }
    for (const auto& y : s)
      if (t.norm() > 1e-4f && (t + y.translation_m[0]).norm() < 1e-6f) ++mirrored;
  }
  CHECK(backward > 0);
  CHECK(zero >= 2);  // the start and the goal at least
  CHECK(mirrored >= 2);  // an excursion paired both ways
  // The reference's one-sided pairs on request: every target points forward, none is zero.
  GeneratorOptions one = small();
  one.excursions = 0;
  one.backward_pairs = false;
  one.zero_pairs = false;
  SampleGenerator ref(sc, hw::SimSettings{}, one);
  std::vector<io::Sample> r;
  for (std::uint64_t g = 0; g < 6 && r.empty(); ++g) ref.group(3, g, r, reason);
  REQUIRE_FALSE(r.empty());
  CHECK(r.size() < s.size());
  for (const auto& x : r) CHECK(x.translation_m[0].dot(r.front().translation_m[0]) > 0);
}

TEST_CASE("a scenario whose goal another grasp makes is refused: its samples would have no label") {
  const auto sc =
      config::load_scenario(std::string(TG_SOURCE_DIR) + "/config/scenarios/misplaced_grasp.yaml");
  try {
    SampleGenerator gen(sc, hw::SimSettings{}, small());
    FAIL("no error");
  } catch (const ConfigError& e) {
    CHECK(std::string(e.what()).find("misplaced_grasp.yaml") != std::string::npos);
    CHECK(std::string(e.what()).find("goal.made_with_grasp") != std::string::npos);
  }
}

TEST_CASE("two shards together and an interrupted, resumed run give the same files") {
  const auto sc = scenario();
  hw::SimSettings sim;
  DatagenOptions o;
  o.count = 120;  // a two-sided group holds about 25 samples: several groups per shard
  o.seed = 5;
  o.shards = 2;
  o.generator = small();
  o.scenario_arg = "default";

  const fs::path a = fresh("a"), b = fresh("b");
  for (int s = 0; s < 2; ++s) {
    o.out_dir = a.string();
    o.shard = s;
    const auto p = run_datagen(sc, sim, o);
    CHECK(p.written == 60);  // 120 over 2 shards
  }
  CHECK(io::DatasetReader(a.string()).count() == 120);
  CHECK(fs::exists(a / "dataset.yaml"));

  // Shard 0 again, interrupted after its first group, with a torn record appended.
  o.out_dir = b.string();
  o.shard = 0;
  struct Stop {};
  std::size_t w = 0;
  try {
    run_datagen(sc, sim, o, [&w](const DatagenProgress& p) {
      w = p.written;
      if (p.written > 0) throw Stop{};
    });
  } catch (const Stop&) {
  }
  REQUIRE(w > 0);
  REQUIRE(w + 2 < 60);
  const fs::path shard = b / io::shard_file_name(0, 2);
  REQUIRE(fs::exists(shard));
  { std::ofstream(shard, std::ios::binary | std::ios::app) << std::string(100, 'x'); }
  // Resumed in two runs: first to a count that cuts a motion short, then to the full one.
  o.count = 2 * (w + 2);
  CHECK(run_datagen(sc, sim, o).written == w + 2);
  o.count = 120;
  const auto p = run_datagen(sc, sim, o);
  CHECK(p.written == 60);
  CHECK(p.resumed_from == w + 2);
  CHECK(bytes(shard) == bytes(a / io::shard_file_name(0, 2)));
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST_CASE("the datagen command rejects bad usage with exit status 2 and documents its flags") {
  const char* bin = std::getenv("TG_BIN");
  if (!bin || !fs::exists(bin)) return;  // run through ctest, which sets TG_BIN
  const std::string b = bin;
  const fs::path out = fresh("cli");
  auto status = [](const std::string& cmd) {
    const int rc = std::system((cmd + " >/dev/null 2>&1").c_str());
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  };
  CHECK(status(b + " datagen --help") == 0);
  CHECK(status(b + " datagen --scenario default --count 5 --out " + out.string() + " --shard 2/2") == 2);
  CHECK(status(b + " datagen --scenario default --count 0 --out " + out.string()) == 2);
  CHECK(status(b + " datagen --scenario no_such_scenario --count 5 --out " + out.string()) == 2);
  CHECK(status(b + " datagen --scenario default --count 5 --out " + out.string() + " --bogus 1") == 2);
  // A real (tiny) run: writes the shard, its progress and the identity.
  CHECK(status(b + " datagen --scenario default --count 5 --points 128 --quiet --out " + out.string()) == 0);
  CHECK(fs::exists(out / "dataset.yaml"));
  CHECK(io::DatasetReader(out.string()).count() == 5);
  fs::remove_all(out);
}

TEST_CASE("a run that disagrees with the directory's dataset.yaml is refused naming the conflict") {
  const auto sc = scenario();
  hw::SimSettings sim;
  DatagenOptions o;
  o.count = 12;
  o.seed = 3;
  o.generator = small();
  o.scenario_arg = "default";
  const fs::path d = fresh("identity");
  o.out_dir = d.string();
  REQUIRE(run_datagen(sc, sim, o).written == 12);
  const std::string identity = bytes(d / "dataset.yaml");
  auto refused = [&](DatagenOptions x) -> std::string {
    try {
      run_datagen(sc, sim, x);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  DatagenOptions x = o;
  x.shard = 0;
  x.shards = 2;  // --shard 0/2 into a finished 0/1 dataset
  CHECK(refused(x).find("another sharding") != std::string::npos);
  x = o;
  x.count = 5;  // fewer than the 12 already there: dataset.yaml would lie
  CHECK(refused(x).find("holds 12 samples already, more than --count 5") != std::string::npos);
  x = o;
  x.seed = 4;
  CHECK(refused(x).find("seed 3, this run has 4") != std::string::npos);
  x = o;
  x.generator.record_every = 3;
  CHECK(refused(x).find("record_every") != std::string::npos);
  // Nothing was changed by the refused runs.
  CHECK(bytes(d / "dataset.yaml") == identity);
  CHECK(io::DatasetReader(d.string(), nullptr).count() == 12);
  // The same flags again: nothing to do, the identity is kept as it was.
  CHECK(run_datagen(sc, sim, o).written == 12);
  CHECK(bytes(d / "dataset.yaml") == identity);
  fs::remove_all(d);
}

TEST_CASE("shards of different scenarios join one dataset and every scenario id is declared") {
  hw::SimSettings sim;
  const fs::path d = fresh("families");
  const DatagenOptions o = first_of_two_shards(d, sim);
  DatagenOptions x = o;
  x.shard = 1;
  x.scenario_arg = "train_10kpa";
  const auto other =
      config::load_scenario(std::string(TG_SOURCE_DIR) + "/config/scenarios/train_10kpa.yaml");
  run_datagen(other, sim, x);
  const std::string identity = bytes(d / "dataset.yaml");
  CHECK(identity.find("scenario_ids: [" + std::to_string(other.id) + "]") != std::string::npos);
  io::DatasetReader r(d.string(), nullptr);
  io::Sample s;
  std::set<std::uint32_t> ids;
  while (r.next(s)) ids.insert(s.scenario_id);
  CHECK(ids == std::set<std::uint32_t>{static_cast<std::uint32_t>(scenario().id),
                                       static_cast<std::uint32_t>(other.id)});
  CHECK(identity.find("scenario_pairs") == std::string::npos);  // both shards pair alike
  fs::remove_all(d);
}

TEST_CASE("a family that joins with its own pairing is recorded under its id, and kept to it") {
  hw::SimSettings sim;
  const fs::path d = fresh("pairing");
  const DatagenOptions o = first_of_two_shards(d, sim);
  // The turn family without excursions: pure turns, backward and zero pairs kept.
  const auto turn =
      config::load_scenario(std::string(TG_SOURCE_DIR) + "/config/scenarios/train_turn_near.yaml");
  DatagenOptions t = o;
  t.shard = 1;
  t.scenario_arg = "train_turn_near";
  t.generator.excursions = 0;
  run_datagen(turn, sim, t);
  const YAML::Node y = YAML::LoadFile((d / "dataset.yaml").string());
  CHECK(y["pairs"]["excursions"].as<int>() == 4);
  const YAML::Node own = y["scenario_pairs"][std::to_string(turn.id)];
  REQUIRE(own.IsMap());
  CHECK(own["excursions"].as<int>() == 0);
  CHECK(own["backward"].as<bool>());
  CHECK(!y["scenario_pairs"][std::to_string(scenario().id)]);
  // The same family again with the dataset's pairing is refused, naming the scenario.
  DatagenOptions again = t;
  again.count = 16;
  again.generator.excursions = 4;
  std::string why;
  try {
    run_datagen(turn, sim, again);
  } catch (const Error& e) {
    why = e.what();
  }
  CHECK(why.find("scenario train_turn_near was made with the pairing {excursions: 0") !=
        std::string::npos);
  // A shard of the first family with the turn family's pairing is refused too.
  DatagenOptions first = o;
  first.count = 16;
  first.generator.excursions = 0;
  why.clear();
  try {
    run_datagen(scenario(), sim, first);
  } catch (const Error& e) {
    why = e.what();
  }
  CHECK(why.find("scenario default was made with the pairing {excursions: 4") != std::string::npos);
  fs::remove_all(d);
}

TEST_CASE("a dataset whose clouds were made another way is not joined") {
  hw::SimSettings sim;
  const fs::path d = fresh("input_path");
  const DatagenOptions o = first_of_two_shards(d, sim);
  CHECK(YAML::LoadFile((d / "dataset.yaml").string())["input"]["manipulation_neighbours"].as<int>() ==
        o.generator.input.manipulation_neighbours);
  DatagenOptions other = o;
  other.shard = 1;
  auto refusal = [&](const DatagenOptions& run) {
    try {
      run_datagen(scenario(), sim, run);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  // Another channel size.
  other.generator.input.manipulation_neighbours = 13;
  CHECK(refusal(other).find("made with input.manipulation_neighbours 50, this run makes the "
                            "loop's with manipulation_neighbours 13") != std::string::npos);
  // A dataset of the earlier generator (no input: in its identity).
  YAML::Node y = YAML::LoadFile((d / "dataset.yaml").string());
  y.remove("input");
  {
    YAML::Emitter e;
    e << y;
    std::ofstream((d / "dataset.yaml").string()) << e.c_str() << "\n";
  }
  other.generator.input.manipulation_neighbours = 50;
  CHECK(refusal(other).find("an earlier input path (no input:)") != std::string::npos);
  fs::remove_all(d);
}

TEST_CASE("a shard that lost samples its progress file counts is made again, not refused forever") {
  const auto sc = scenario();
  hw::SimSettings sim;
  DatagenOptions o;
  o.seed = 7;
  o.generator = small();
  o.scenario_arg = "default";
  o.count = 40;
  const fs::path a = fresh("lost_ref");
  o.out_dir = a.string();
  run_datagen(sc, sim, o);
  const std::string reference = bytes(a / io::shard_file_name(0, 1));
  // Two ways a shard ends up shorter than its progress says: a torn header (a run stopped
  // while creating it) and the last counted record cut (a write the disk never kept).
  for (const std::string& how : {std::string("header"), std::string("record")}) {
    SUBCASE(how.c_str()) {
      const fs::path b = fresh("lost_" + how);
      o.out_dir = b.string();
      o.count = 20;
      run_datagen(sc, sim, o);
      const fs::path shard = b / io::shard_file_name(0, 1);
      fs::resize_file(shard, how == "header" ? 8 : fs::file_size(shard) - 100);
      o.count = 40;
      std::ostringstream warnings;
      auto* old = std::cerr.rdbuf(warnings.rdbuf());
      std::string error;
      try {
        run_datagen(sc, sim, o);
      } catch (const Error& e) {
        error = e.what();
      }
      std::cerr.rdbuf(old);
      CHECK(error == "");
      CHECK(warnings.str().find(shard.string()) != std::string::npos);
      CHECK(warnings.str().find("bytes") != std::string::npos);
      CHECK(bytes(shard) == reference);
      // And the run after that has nothing to say.
      warnings.str("");
      old = std::cerr.rdbuf(warnings.rdbuf());
      run_datagen(sc, sim, o);
      std::cerr.rdbuf(old);
      CHECK(warnings.str() == "");
      fs::remove_all(b);
    }
  }
  fs::remove_all(a);
}

TEST_CASE("a shard another run is writing is refused, naming it, and nothing is written") {
  const auto sc = scenario();
  hw::SimSettings sim;
  DatagenOptions o;
  o.count = 5;
  o.seed = 8;
  o.generator = small();
  o.scenario_arg = "default";
  const fs::path d = fresh("claimed");
  o.out_dir = d.string();
  fs::create_directories(d);
  const fs::path shard = d / io::shard_file_name(0, 1);
  // The other run's claim: the lock it holds on its shard for as long as it runs.
  const int other =
      ::open((d / ("." + shard.filename().string() + ".lock")).c_str(), O_CREAT | O_RDWR, 0644);
  REQUIRE(other >= 0);
  REQUIRE(::flock(other, LOCK_EX) == 0);
  std::string why;
  try {
    run_datagen(sc, sim, o);
  } catch (const io::OutputConflict& e) {
    why = e.what();
  }
  CHECK(why.find(shard.string()) != std::string::npos);
  CHECK(why.find("another running datagen") != std::string::npos);
  CHECK_FALSE(fs::exists(shard));
  ::close(other);  // that run has ended
  CHECK(run_datagen(sc, sim, o).written == 5);
  fs::remove_all(d);
}
