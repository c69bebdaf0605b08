// DeformerNet network, geometry, ensemble batching and MC dropout.
#include <doctest/doctest.h>
#include <unistd.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <random>
#include <set>
#include <sstream>
#include <string>

#include "policy_test_support.h"
#include "tissueguard/core/error.h"
#include "tissueguard/io/dataset.h"
#include "tissueguard/policy/architecture.h"
#include "tissueguard/policy/cost.h"
#include "tissueguard/policy/ensemble.h"
#include "tissueguard/policy/geometry.h"
#include "tissueguard/policy/runtime.h"
#include "tissueguard/train/trainer.h"

using namespace tissueguard;
using namespace tissueguard::policy;
using namespace tissueguard::train;

namespace {

double max_diff(const MemberPredictions& a, const MemberPredictions& b) {
  double d = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    d = std::max(d, (a[i].translation_mm - b[i].translation_mm).cwiseAbs().maxCoeff());
    d = std::max(d, (a[i].rotation - b[i].rotation).cwiseAbs().maxCoeff());
  }
  return d;
}

}  // namespace

TEST_CASE("the reference configuration has exactly the reference state dict's names and shapes") {
  // tests/data/deformernet-state-dict.txt lists "name (d0, d1, ...)" per line, read from
  // the reference's DeformerNetSingle().state_dict().
  std::ifstream in(std::string(TG_SOURCE_DIR) + "/tests/data/deformernet-state-dict.txt");
  REQUIRE(in.good());
  std::vector<std::pair<std::string, std::vector<long>>> listed;
  for (std::string line; std::getline(in, line);) {
    if (line.empty()) continue;
    const auto sp = line.find(' ');
    std::vector<long> shape;
    std::string dims = line.substr(sp + 1);
    for (char& c : dims)
      if (c == '(' || c == ')' || c == ',') c = ' ';
    std::istringstream ds(dims);
    for (long d; ds >> d;) shape.push_back(d);
    listed.emplace_back(line.substr(0, sp), shape);
  }
  const auto specs = parameter_specs(reference_architecture());
  REQUIRE(specs.size() == listed.size());
  for (std::size_t i = 0; i < specs.size(); ++i) {
    CHECK(specs[i].name == listed[i].first);
    CHECK(specs[i].shape == listed[i].second);
  }
  // The design notes give 3.02 M parameters for the reference network.
  CHECK(parameter_count(reference_architecture()) / 10000 == 302);
}

TEST_CASE("the bimanual variant takes 5 channels and predicts 18 numbers") {
  const auto specs = parameter_specs(reference_bimanual_architecture());
  bool saw_sa1 = false, saw_fc5 = false;
  for (const auto& s : specs) {
    // sa1's first conv sees 3 offsets + 5 point channels.
    if (s.name == "sa1.mlp_convs.0.weight") saw_sa1 = s.shape == std::vector<long>{64, 8, 1, 1};
    if (s.name == "fc5.weight") saw_fc5 = s.shape == std::vector<long>{18, 64};
  }
  CHECK(saw_sa1);
  CHECK(saw_fc5);
}

TEST_CASE(
    "a resized lite network has the asked points and widths, predicts, and refuses nonsense") {
  const Architecture a = resized(lite_architecture(), 512, 2.0);
  CHECK(a.name == "lite");
  CHECK(a.points == 512);
  CHECK(a.levels[0].centres == 128);  // the centres follow the points
  CHECK(a.levels[1].centres == 32);
  CHECK(a.levels[1].neighbours == lite_architecture().levels[1].neighbours);
  CHECK(a.levels[2].group_all);
  CHECK(a.levels[0].mlp == std::vector<int>{64});
  CHECK(a.levels[2].mlp == std::vector<int>{256});
  CHECK(a.head_hidden == std::vector<int>{256, 128, 64});
  CHECK(a.weight_channels == lite_architecture().weight_channels);
  CHECK(parameter_count(a) > 3 * parameter_count(lite_architecture()));
  CHECK(resized(lite_architecture(), 256, 1.0) == lite_architecture());
  auto e = random_ensemble(a, 2, 5);
  CHECK(e->predict(test::slab_input(512, 4, 3)).members.size() == 2);
  CHECK_THROWS_AS(resized(lite_architecture(), 256, 0.0), ModelError);
  // Fewer points than a level's neighbours makes no network.
  CHECK_THROWS_AS(resized(lite_architecture(), 16, 1.0), ModelError);
}

TEST_CASE("the roofline counts the reference's first set-abstraction level by hand") {
  const auto costs = forward_costs(reference_architecture());
  REQUIRE(costs.size() == 5);
  CHECK(costs[0].name == "geometry");
  CHECK(costs[1].name == "sa1");
  CHECK(costs[4].name == "head");
  // sa1, N = 1024 points, S = 512 centres, K = 32 neighbours, 64 channels, 16 weights,
  // 2 FLOPs per multiply-add. Current tower (4 input channels):
  //   feature part of conv 0, per point   2 * 1024 * 4 * 64            =    524,288
  //   offset part, per grouped point      2 * 16384 * 3 * 64           =  6,291,456
  //   DensityNet 1 -> 16 -> 8 -> 1        2 * 16384 * (16 + 128 + 8)   =  4,980,736
  //   WeightNet 3 -> 8 -> 8 -> 16         2 * 16384 * (24 + 64 + 128)  =  7,077,888
  //   aggregation                         2 * 16384 * 64 * 16          = 33,554,432
  //   linear 1024 -> 64 per centre        2 * 512 * 1024 * 64          = 67,108,864
  // The goal tower has 3 input channels: 393,216 instead of 524,288 in the first line.
  const double current = 524288.0 + 6291456 + 4980736 + 7077888 + 33554432 + 67108864;
  CHECK(costs[1].flops == doctest::Approx(current + current - 524288 + 393216));
  // Head: 512 -> 256 -> 128 -> 64 -> 9.
  CHECK(costs[4].flops == doctest::Approx(2.0 * (512 * 256 + 256 * 128 + 128 * 64 + 64 * 9)));
  // An ensemble shares the geometry and multiplies the rest.
  double per_member = 0;
  for (std::size_t i = 1; i < costs.size(); ++i) per_member += costs[i].flops;
  CHECK(ensemble_flops(reference_architecture(), 5) ==
        doctest::Approx(costs[0].flops + 5 * per_member));
  // A few hundred MFLOP a member: the "few GFLOP" of a 5-member decision.
  CHECK(per_member > 4e8);
  CHECK(per_member < 6e8);
}

TEST_CASE("a training step counts each product three times unless its input is data") {
  const auto forward = forward_costs(reference_architecture());
  const auto training = training_costs(reference_architecture());
  REQUIRE(training.size() == 4);  // no geometry: the trainer computes it once per sample
  CHECK(training[0].name == "sa1");
  CHECK(training[3].name == "head");
  // Forward, weight gradient, input gradient: three times the forward count, less one for
  // every product whose input nothing differentiates. At sa1 (see the forward count above):
  //   feature part of conv 0 (the cloud)   524,288 (current), 393,216 (goal)
  //   offset part                        6,291,456 a tower
  //   DensityNet's 1 -> 16 (the density)   2 * 16384 * 16 =   524,288 a tower
  //   WeightNet's 3 -> 8 (the offsets)     2 * 16384 * 24 =   786,432 a tower
  const double sa1_data = 524288.0 + 393216 + 2 * (6291456.0 + 524288 + 786432);
  CHECK(training[0].flops == doctest::Approx(3 * forward[1].flops - sa1_data));
  // At sa2 the first conv's input is sa1's output, so only the geometric inputs are data
  // (8192 grouped points, 128 channels): 2 * 8192 * (3 * 128 + 16 + 24) a tower.
  CHECK(training[1].flops == doctest::Approx(3 * forward[2].flops - 2 * 2.0 * 8192 * (384 + 40)));
  CHECK(training[3].flops == doctest::Approx(3 * forward[4].flops));
  double sum = 0;
  for (const StageCost& s : training) sum += s.flops;
  CHECK(training_flops(reference_architecture()) == doctest::Approx(sum));
  // About 1.5 GFLOP a member-sample: 150 member-samples/s asks for about 225 GFLOP/s.
  CHECK(sum > 1.4e9);
  CHECK(sum < 1.6e9);
}

TEST_CASE("farthest point sampling starts at index 0 and picks the farthest point next") {
  // Points on a line at x = 0, 1, 2, 10: from 0 the farthest is 10 (index 3); then the
  // distances to the nearer chosen point are 1 for x = 1 and 2 for x = 2, so x = 2 (index 2).
  const float xyz[] = {0, 0, 0, 1, 0, 0, 2, 0, 0, 10, 0, 0};
  const auto idx = farthest_point_sample(xyz, 4, 3, 0);
  CHECK(idx == std::vector<int>{0, 3, 2});
}

TEST_CASE("kNN returns the k closest points and density is highest in a cluster") {
  // Five points: a cluster at the origin (0, 1, 2) and two far points (3, 4).
  const float xyz[] = {0, 0, 0, 0.01f, 0, 0, 0, 0.01f, 0, 1, 1, 1, -1, -1, -1};
  std::int64_t out[3];
  float scratch[5];
  const float q[] = {0, 0, 0};
  nearest_neighbours(xyz, 5, q, 3, out, scratch);
  std::set<std::int64_t> got(out, out + 3);
  CHECK(got == std::set<std::int64_t>{0, 1, 2});
  // Inverse density: a point alone sees only itself, exp(0) = 1, of 5 -> density 1/5/(2.5h);
  // clustered points see three near-1 terms, so their inverse density is about 3x smaller.
  const auto inv = inverse_density(xyz, 5, 0.1);
  const double lonely = 1.0 / (1.0 / 5.0 / (2.5 * 0.1));
  CHECK(inv[3] == doctest::Approx(lonely).epsilon(1e-3));
  CHECK(inv[0] < inv[3] / 2.5);
}

TEST_CASE("cross offsets give each point the vector to the other cloud's nearest point in cm") {
  Architecture a = lite_architecture();
  a.points = 3;
  // Current (xyz + manipulation): three points on the x axis; the goal: the same points
  // lifted by 1, 2 and 3 mm, so each point's nearest partner is its own counterpart.
  const float current[] = {0, 0, 0, 1, 0.02f, 0, 0, 0, 0.04f, 0, 0, 0};
  const float goal[] = {0, 0, 0.001f, 0.02f, 0, 0.002f, 0.04f, 0, 0.003f};
  const TowerInputs plain = tower_inputs(a, current, goal);
  CHECK(plain.current == std::vector<float>(current, current + 12));
  CHECK(plain.goal == std::vector<float>(goal, goal + 9));

  a.cross_offsets = true;
  REQUIRE(a.current_features() == 7);
  REQUIRE(a.goal_features() == 6);
  const TowerInputs t = tower_inputs(a, current, goal);
  REQUIRE(t.current.size() == 21);
  REQUIRE(t.goal.size() == 18);
  for (int j = 0; j < 3; ++j) {
    CAPTURE(j);
    // Own channels first, unchanged.
    for (int c = 0; c < 4; ++c) CHECK(t.current[7 * j + c] == current[4 * j + c]);
    for (int c = 0; c < 3; ++c) CHECK(t.goal[6 * j + c] == goal[3 * j + c]);
    // Then the offset to the other cloud: +(j + 1) mm in z, i.e. 0.1 (j + 1) cm; back down
    // from the goal.
    CHECK(t.current[7 * j + 4] == doctest::Approx(0.0));
    CHECK(t.current[7 * j + 6] == doctest::Approx(0.1 * (j + 1)));
    CHECK(t.goal[6 * j + 5] == doctest::Approx(-0.1 * (j + 1)));
  }
  // Nearest, not corresponding: a goal point far from all but one current point.
  const float far_goal[] = {0.041f, 0, 0, 0.041f, 0, 0, 0.041f, 0, 0};
  const TowerInputs f = tower_inputs(a, current, far_goal);
  CHECK(f.current[4] == doctest::Approx(4.1));              // point 0 -> (0.041, 0, 0)
  CHECK(f.goal[3] == doctest::Approx(-0.1).epsilon(1e-4));  // every goal point -> point 2
}

TEST_CASE("a network with cross offsets takes three more channels per tower, in every path") {
  const Architecture plain = lite_architecture();
  const Architecture a = with_cross_offsets(plain);
  CHECK(a != plain);
  CHECK(a.summary().find("cross offsets") != std::string::npos);
  auto first_conv = [](const Architecture& arch, const std::string& name) {
    for (const auto& s : parameter_specs(arch))
      if (s.name == name) return s.shape;
    return std::vector<long>{};
  };
  // The first convolution sees the neighbour's offset (3) and its features.
  CHECK(first_conv(plain, "sa1.mlp_convs.0.weight")[1] == 3 + 4);
  CHECK(first_conv(a, "sa1.mlp_convs.0.weight")[1] == 3 + 7);
  CHECK(first_conv(plain, "sa1_g.mlp_convs.0.weight")[1] == 3 + 3);
  CHECK(first_conv(a, "sa1_g.mlp_convs.0.weight")[1] == 3 + 6);
  CHECK(first_conv(a, "sa2.mlp_convs.0.weight") == first_conv(plain, "sa2.mlp_convs.0.weight"));
  // The policy still takes the plain clouds; the fused kernel and LibTorch agree.
  EnsembleOptions torch_path;
  torch_path.fused = false;
  auto fused = random_ensemble(a, 2, 5);
  auto reference = random_ensemble(a, 2, 5, torch_path);
  const auto in = test::slab_input(a.points, a.current_channels, 8);
  const auto f = fused->predict(in).members;
  CHECK(max_diff(f, reference->predict(in).members) < 2e-3);
  // The prediction follows the goal (fused_encoders_test shows that the offset channels
  // themselves reach the encoders).
  auto moved = in;
  moved.goal.row(2).array() += 0.002f;
  CHECK(max_diff(fused->predict(moved).members, f) > 1e-4);
}

TEST_CASE("grasp-centred inputs put the grasp at the origin of both clouds, with no new channel") {
  Architecture a = lite_architecture();
  a.points = 3;
  // The grasp marks points 1 and 2 (x = 0.02 and 0.04): its centre is x = 0.03, z = 0.01.
  const float current[] = {0, 0, 0.01f, 0, 0.02f, 0, 0.01f, 1, 0.04f, 0, 0.01f, 1};
  const float goal[] = {0, 0, 0.011f, 0.02f, 0, 0.012f, 0.04f, 0, 0.013f};
  const auto centre = grasp_centre(current, 3, 4);
  CHECK(centre[0] == doctest::Approx(0.03));
  CHECK(centre[2] == doctest::Approx(0.01));
  a.grasp_centred = true;
  CHECK(a.current_features() == 4);
  const TowerInputs t = tower_inputs(a, current, goal);
  REQUIRE(t.current.size() == 12);
  CHECK(t.current[0] == doctest::Approx(-0.03));  // x of point 0
  CHECK(t.current[3] == 0.0f);                    // the manipulation channel is kept
  CHECK(t.current[7] == 1.0f);
  CHECK(t.goal[6] == doctest::Approx(0.01));  // the goal moves by the same vector
  CHECK(t.goal[8] == doctest::Approx(0.003));
  // No point marked: the cloud's own mean.
  const float unmarked[] = {0, 0, 0, 0, 0.02f, 0, 0, 0, 0.04f, 0, 0, 0};
  CHECK(grasp_centre(unmarked, 3, 4)[0] == doctest::Approx(0.02));
}

TEST_CASE("a grasp-centred network predicts the same wherever the tissue lies") {
  const Architecture plain = with_cross_offsets(lite_architecture());
  const Architecture a = with_grasp_centring(plain);
  CHECK(a != plain);
  CHECK(a.summary().find("grasp-centred") != std::string::npos);
  EnsembleOptions torch_path;
  torch_path.fused = false;
  for (bool fused : {true, false}) {
    CAPTURE(fused);
    auto centred = fused ? random_ensemble(a, 2, 5) : random_ensemble(a, 2, 5, torch_path);
    auto absolute = fused ? random_ensemble(plain, 2, 5) : random_ensemble(plain, 2, 5, torch_path);
    const auto in = test::slab_input(a.points, a.current_channels, 8);
    auto shifted = in;  // both clouds 3 cm along x and 1 cm up
    for (auto* m : {&shifted.current, &shifted.goal}) {
      m->row(0).array() += 0.03f;
      m->row(2).array() += 0.01f;
    }
    CHECK(max_diff(centred->predict(shifted).members, centred->predict(in).members) < 1e-4);
    // Without the centring the same shift changes the prediction: the test can fail.
    CHECK(max_diff(absolute->predict(shifted).members, absolute->predict(in).members) > 1e-3);
    // The shape still matters: the goal alone moved does change it.
    auto moved = in;
    moved.goal.row(2).array() += 0.002f;
    CHECK(max_diff(centred->predict(moved).members, centred->predict(in).members) > 1e-4);
  }
}

TEST_CASE("an ensemble predicts one millimetre translation and one rotation per member") {
  const Architecture a = lite_architecture();
  auto p = random_ensemble(a, 3, 11);
  CHECK(p->points() == a.points);
  CHECK(p->current_channels() == 4);
  CHECK(p->members() == 3);
  const auto out = p->predict(test::slab_input(a.points, 4, 1));
  REQUIRE(out.members.size() == 3);
  for (const auto& m : out.members) {
    CHECK(m.translation_mm.allFinite());
    // Gram-Schmidt output: orthonormal columns with det +1.
    CHECK(
        (m.rotation.transpose() * m.rotation - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <
        1e-5);
    CHECK(m.rotation.determinant() == doctest::Approx(1.0).epsilon(1e-5));
  }
  // Different seeds give different members.
  CHECK(max_diff({out.members[0]}, {out.members[1]}) > 1e-4);
  CHECK(out.timings.total_ms >= out.timings.geometry_ms);
}

TEST_CASE("Gram-Schmidt turns random network outputs into rotations with det +1") {
  // 8 random members x 5 random clouds: each output's last 6 numbers are unconstrained, the
  // returned matrix must still be in SO(3).
  auto p = random_ensemble(lite_architecture(), 8, 100);
  for (unsigned s = 0; s < 5; ++s)
    for (const auto& m : p->predict(test::slab_input(256, 4, 50 + s)).members) {
      CHECK((m.rotation.transpose() * m.rotation - Eigen::Matrix3d::Identity())
                .cwiseAbs()
                .maxCoeff() < 1e-5);
      CHECK(m.rotation.determinant() == doctest::Approx(1.0).epsilon(1e-5));
    }
}

TEST_CASE("batched members give the same predictions as members run one by one") {
  for (const Architecture& a : {lite_architecture(), reference_architecture()}) {
    EnsembleOptions seq;
    seq.batched = false;
    auto batched = random_ensemble(a, 5, 7);
    auto sequential = random_ensemble(a, 5, 7, seq);
    const auto in = test::slab_input(a.points, 4, 3);
    const auto b = batched->predict(in).members;
    const auto s = sequential->predict(in).members;
    REQUIRE(b.size() == 5);
    REQUIRE(s.size() == 5);
    CHECK(max_diff(b, s) < 1e-5);
    // And a one-member ensemble with member 2's seed is member 2.
    auto alone = random_ensemble(a, 1, 9);
    CHECK(max_diff(alone->predict(in).members, {b[2]}) < 1e-5);
  }
}

// Both paths are float32 summing in different orders; fused_encoders_test judges both
// against float64. Here: the policy uses the kernel, and the predictions agree to what
// random networks amplify float32 noise to (measured up to 3e-4).
TEST_CASE("the fused CPU encoders give the LibTorch path's predictions") {
  for (const Architecture& a :
       {lite_architecture(), reference_architecture(), reference_bimanual_architecture()}) {
    CAPTURE(a.name);
    EnsembleOptions torch_path;
    torch_path.fused = false;
    auto fused = random_ensemble(a, 3, 11);
    auto reference = random_ensemble(a, 3, 11, torch_path);
    REQUIRE(fused->describe().find("fused") != std::string::npos);
    REQUIRE(reference->describe().find("LibTorch") != std::string::npos);
    for (unsigned seed : {3u, 4u}) {
      const auto in = test::slab_input(a.points, a.current_channels, seed);
      const auto f = fused->predict(in).members;
      const auto r = reference->predict(in).members;
      REQUIRE(f.size() == 3);
      CHECK(max_diff(f, r) < 2e-3);
      // A second call reuses the kernel's buffers and gives the same numbers.
      CHECK(max_diff(fused->predict(in).members, f) == 0.0);
    }
    EnsembleOptions seq;
    seq.batched = false;
    auto fused_seq = random_ensemble(a, 3, 11, seq);
    const auto in = test::slab_input(a.points, a.current_channels, 5);
    CHECK(max_diff(fused_seq->predict(in).members, fused->predict(in).members) == 0.0);
    CHECK(max_diff(fused_seq->predict(in).members, reference->predict(in).members) < 2e-3);
  }
}

TEST_CASE("MC dropout off gives K identical samples, on gives spread, and a seed repeats it") {
  const Architecture a = lite_architecture();
  const auto in = test::slab_input(a.points, 4, 5);
  auto off = random_mc_dropout(a, 0.0, 10, 1);
  const auto o = off->predict(in).members;
  REQUIRE(o.size() == 10);
  // Identical up to float summation order (the K rows go through one matrix product).
  for (const auto& m : o) CHECK(max_diff({m}, {o[0]}) < 1e-6);
  // Rate 0 MC dropout is the deterministic member itself.
  auto member = random_ensemble(a, 1, 1);
  CHECK(max_diff({member->predict(in).members[0]}, {o[0]}) < 1e-5);

  auto on1 = random_mc_dropout(a, 0.5, 10, 1);
  auto on2 = random_mc_dropout(a, 0.5, 10, 1);
  const auto x = on1->predict(in).members;
  const auto y = on2->predict(in).members;
  CHECK(max_diff(x, y) == 0.0);                         // same seed, same masks
  CHECK(max_diff({x[0]}, {x[1]}) > 1e-6);               // different masks per sample
  CHECK(max_diff(x, on1->predict(in).members) > 1e-6);  // the generator moves on
}

TEST_CASE("inputs of the wrong size or with NaN are refused with a CloudError") {
  auto p = random_ensemble(lite_architecture(), 2, 1);
  auto in = test::slab_input(255, 4, 1);
  CHECK_THROWS_AS(p->predict(in), CloudError);
  in = test::slab_input(256, 4, 1);
  in.goal(1, 7) = NAN;
  CHECK_THROWS_AS(p->predict(in), CloudError);
}

// ---- trainer ---------------------------------------------------------------------------

namespace {

// A learnable toy set: goal = R * current + t with t within +-1 cm and R about z within
// +-0.2 rad; labels are exactly (t, R). 300 points, so the trainer must FPS to 256.
std::string write_toy_dataset(const std::filesystem::path& dir, int count,
                              unsigned first_cloud = 1000u) {
  std::filesystem::create_directories(dir);
  const std::string shard = (dir / "shard-0000-of-0001.tgds").string();
  io::DatasetWriter w(shard, 300, 4);
  std::mt19937 rng(3);
  for (int i = 0; i < count; ++i)
    w.write(io::synthetic_rigid_sample(
        test::slab_input(300, 4, first_cloud + static_cast<unsigned>(i)).current,
        static_cast<std::uint64_t>(i), rng));
  w.flush();
  return shard;
}

// An empty directory of the test's own under the temporary directory.
std::filesystem::path fresh_directory(const std::string& prefix) {
  const auto root = std::filesystem::temp_directory_path() / (prefix + std::to_string(::getpid()));
  std::filesystem::remove_all(root);
  return root;
}

// `members` lite members for `epochs` epochs (batch 16) on `samples` toy samples in root/data,
// written to root/ensemble.
TrainOptions toy_training(const std::filesystem::path& root, int samples, int members, int epochs,
                          double validation_fraction) {
  TrainOptions o;
  o.data = write_toy_dataset(root / "data", samples);
  o.out = (root / "ensemble").string();
  o.members = members;
  o.arch = lite_architecture();
  o.hp.epochs = epochs;
  o.hp.batch = 16;
  o.hp.validation_fraction = validation_fraction;
  return o;
}

}  // namespace

TEST_CASE("the near-goal weighting counts a sample at the goal twice as much as one at the scale") {
  const std::vector<Eigen::Vector3d> truth = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(10, 0, 0)};
  const std::vector<Eigen::Vector3d> pred = {Eigen::Vector3d(3, 0, 0), Eigen::Vector3d(10, 6, 0)};
  // Squared errors per axis: 9 / 3 = 3 at the goal, 36 / 3 = 12 at |p| = 10 mm.
  CHECK(translation_loss_mm2(pred, truth, 0.0) == doctest::Approx((3.0 + 12.0) / 2));
  // S = 10 mm: weights 1 and 1/2, normalised.
  CHECK(translation_loss_mm2(pred, truth, 10.0) == doctest::Approx((1.0 * 3.0 + 0.5 * 12.0) / 1.5));
  // Far samples fade out as S shrinks; the goal sample alone is left.
  CHECK(translation_loss_mm2(pred, truth, 1e-3) == doctest::Approx(3.0).epsilon(1e-6));
  CHECK_THROWS_AS(translation_loss_mm2(pred, {truth[0]}, 10.0), ModelError);
}

TEST_CASE("the trainer writes a loadable ensemble, reports validation errors and resumes") {
  namespace fs = std::filesystem;
  const fs::path root = fresh_directory("tg_trainer_test_");
  TrainOptions o = toy_training(root, 40, 2, 4, 0.2);  // 8 of 40 samples held out
  std::vector<double> epoch_loss;
  std::vector<int> epochs_seen;
  double phases_s = 0, elapsed_s = 0, batch_s = 0;
  o.progress = [&](const TrainProgress& p) {
    if (p.epoch_done) {
      epoch_loss.push_back(p.loss);
      epochs_seen.push_back(p.epoch);
      CHECK(p.val_position_mm.size() == 2);
    } else {
      phases_s = p.batch_s + p.forward_s + p.backward_s + p.optimizer_s;
      elapsed_s = p.elapsed_s;
      batch_s = p.batch_s;
    }
  };
  const TrainReport r = train_ensemble(o);
  CHECK(r.train_samples == 32);
  CHECK(r.val_samples == 8);
  REQUIRE(r.val_position_mm.size() == 2);
  CHECK(std::isfinite(r.val_position_mm[0]));
  CHECK(r.val_rotation_deg[1] >= 0.0);
  CHECK(epochs_seen == std::vector<int>{1, 2, 3, 4});
  // The steps' phases (batch assembly, forward, backward, optimiser) are timed, within the
  // run's wall time (which adds loading, validation and checkpoints).
  CHECK(batch_s > 0.0);
  CHECK(phases_s > batch_s);
  CHECK(phases_s <= elapsed_s);
  // Adam at 1e-3 on a learnable task: the loss falls from the first to the last epoch.
  CHECK(epoch_loss.back() < epoch_loss.front());
  const Manifest m = read_manifest(o.out);
  CHECK(m.members.size() == 2);
  CHECK(m.members[1].seed == o.seed + 1);
  CHECK(m.members[0].val_position_mm == doctest::Approx(r.val_position_mm[0]));
  CHECK(m.data_identity.find("40 samples") != std::string::npos);
  auto p = load_ensemble(o.out);
  CHECK(p->predict(test::slab_input(256, 4, 9)).members.size() == 2);

  // Resume to 5 epochs: only epoch 5 runs.
  epochs_seen.clear();
  o.hp.epochs = 5;
  o.resume = true;
  const TrainReport r5 = train_ensemble(o);
  CHECK(epochs_seen == std::vector<int>{5});
  // The history goes on over the resume, one row per epoch, and is what the files hold.
  REQUIRE(r5.history.size() == 5);
  CHECK(r5.history.front().epoch == 1);
  CHECK(r5.history.back().epoch == 5);
  CHECK(r5.history.front().train_loss == doctest::Approx(epoch_loss.front()));
  CHECK(r5.history.back().member_samples_per_s > 0.0);
  const auto h = read_history((fs::path(o.out) / "history.csv").string());
  REQUIRE(h.size() == 5);
  CHECK(h[3].ensemble_position_mm == doctest::Approx(r5.history[3].ensemble_position_mm));
  CHECK(h[4].learning_rate == doctest::Approx(1e-3));
  CHECK(read_history((fs::path(o.out) / "checkpoint" / "history.csv").string()).size() == 5);
  {
    std::ofstream bad(root / "bad-history.csv");
    std::ifstream good(fs::path(o.out) / "history.csv");
    std::string line;
    std::getline(good, line);
    bad << line << "\n1,1e-3,2,3,4,5,6,7,8,9,10\n3,1e-3,2,3,4,5,6,7,8,9,10\n";
  }
  CHECK_THROWS_WITH_AS(read_history((root / "bad-history.csv").string()),
                       doctest::Contains("bad-history.csv:3"), FormatError);
  // Each row counts the samples a member has trained on, on over the resume (32 training
  // samples a epoch: 2 steps of 16).
  CHECK(h[0].member_samples == 32.0);
  CHECK(h[4].member_samples == 160.0);
  // A history from before that column is still read, its count unknown.
  {
    std::ofstream old(root / "old-history.csv");
    old << "epoch,learning_rate,train_loss,val_position_mm,val_rotation_deg,ensemble_position_mm,"
           "ensemble_rotation_deg,near_goal_position_mm,trivial_position_mm,member_samples_per_s\n"
           "1,1e-3,2,3,4,5,6,7,8,9\n";
  }
  const auto old_rows = read_history((root / "old-history.csv").string());
  REQUIRE(old_rows.size() == 1);
  CHECK(old_rows[0].val_position_mm == 3.0);
  CHECK(std::isnan(old_rows[0].member_samples));

  // The manifest carries the ensemble and the zero-motion predictor on the same samples,
  // and validate_ensemble finds the training's held-out split again.
  const Manifest m5 = read_manifest(o.out);
  REQUIRE(m5.validation.present);
  CHECK(m5.validation.samples == 8);
  CHECK(m5.validation.trivial_position_mm > 1.0);  // labels are up to 1 cm per axis
  CHECK(m5.validation.trivial_rotation_deg > 0.5);
  CHECK(std::isfinite(m5.validation.ensemble_position_mm));
  ValidateOptions vo;
  vo.data = o.data;
  vo.ensemble = o.out;
  vo.seed = o.seed;
  vo.validation_fraction = 0.2;
  const ValidateReport vr = validate_ensemble(vo);
  REQUIRE(vr.val_position_mm.size() == 2);
  CHECK(vr.val_position_mm[1] == doctest::Approx(r5.val_position_mm[1]).epsilon(1e-4));
  CHECK(vr.validation.trivial_position_mm == doctest::Approx(m5.validation.trivial_position_mm));
  CHECK(vr.validation.ensemble_rotation_deg ==
        doctest::Approx(r5.validation.ensemble_rotation_deg).epsilon(1e-4));
  // Another seed is another split: refused, not silently measured on training samples.
  vo.seed = o.seed + 7;
  CHECK_THROWS_AS(validate_ensemble(vo), ModelError);
  vo.seed = o.seed;
  vo.write = false;

  // The data's identity is its content: the same shard elsewhere is the same data, other
  // samples of the same count are not.
  CHECK(m5.data_identity.find("content crc32") != std::string::npos);
  CHECK(m5.data_identity.find(root.string()) == std::string::npos);
  const fs::path moved = root / "elsewhere" / "shard-0000-of-0001.tgds";
  fs::create_directories(moved.parent_path());
  fs::copy_file(o.data, moved);
  vo.data = moved.string();
  CHECK(validate_ensemble(vo).identity_note.empty());
  vo.data = write_toy_dataset(root / "other", 40, 5000u);
  CHECK_THROWS_WITH_AS(validate_ensemble(vo), doctest::Contains("held-out split"), ModelError);
  // As a test set, other data is measured whole, and the manifest keeps the training's block.
  vo.test_set = true;
  vo.write = true;
  const ValidateReport tr = validate_ensemble(vo);
  CHECK(tr.validation.samples == 40);
  CHECK(std::isfinite(tr.validation.ensemble_position_mm));
  CHECK(tr.validation.trivial_position_mm != doctest::Approx(m5.validation.trivial_position_mm));
  CHECK(read_manifest(o.out).validation.samples == 8);
  vo.test_set = false;
  vo.write = false;

  // A manifest from before the content identity (path, count, dataset.yaml CRC) is checked
  // by its count only, and the report says so; another count is refused.
  Manifest legacy = m5;
  legacy.data_identity = "/old/place/data, 40 samples, dataset.yaml crc32 0197ba78";
  write_manifest(o.out, legacy);
  vo.data = o.data;
  const ValidateReport lr = validate_ensemble(vo);
  CHECK(lr.identity_note.find("only the sample count (40)") != std::string::npos);
  CHECK(lr.val_position_mm[1] == doctest::Approx(vr.val_position_mm[1]));
  legacy.data_identity = "/old/place/data, 41 samples, dataset.yaml crc32 0197ba78";
  write_manifest(o.out, legacy);
  CHECK_THROWS_AS(validate_ensemble(vo), ModelError);
  fs::remove_all(root);
}

TEST_CASE("a training run at one thread keeps to one thread after writing its checkpoints") {
  // Writing a checkpoint of several members loads it back to probe it; that load must not
  // hand the run every core (a run at --threads 1 beside another job would take both).
  namespace fs = std::filesystem;
  const fs::path root = fresh_directory("tg_trainer_threads_");
  TrainOptions o = toy_training(root, 24, 2, 3, 0.2);
  o.threads = 1;
  std::vector<int> threads_seen;
  o.progress = [&](const TrainProgress& p) {
    if (!p.epoch_done) threads_seen.push_back(runtime_threads());
  };
  train_ensemble(o);
  REQUIRE(threads_seen.size() > 3);
  CHECK(std::all_of(threads_seen.begin(), threads_seen.end(), [](int t) { return t == 1; }));
  CHECK(runtime_threads() == 1);
  fs::remove_all(root);
}

TEST_CASE("with bootstrap each member trains on its own resample, without it on the whole split") {
  std::vector<std::size_t> train(400);
  std::iota(train.begin(), train.end(), std::size_t{100});
  const std::vector<long> seeds = {2022, 2023, 2024};
  const auto plain = member_training_samples(train, seeds, false);
  REQUIRE(plain.size() == 3);
  for (const auto& m : plain) CHECK(m == train);  // the default: every member, every sample
  const auto boot = member_training_samples(train, seeds, true);
  REQUIRE(boot.size() == 3);
  std::vector<std::vector<std::size_t>> sorted;
  for (const auto& m : boot) {
    REQUIRE(m.size() == train.size());
    CHECK(std::all_of(m.begin(), m.end(), [](std::size_t i) { return i >= 100 && i < 500; }));
    std::vector<std::size_t> s = m;
    std::sort(s.begin(), s.end());
    // With replacement: about 1 - 1/e = 63 % distinct (253 of 400, sd 6).
    const auto distinct = std::unique(s.begin(), s.end()) - s.begin();
    CHECK(distinct > 220);
    CHECK(distinct < 290);
    sorted.push_back(m);
    std::sort(sorted.back().begin(), sorted.back().end());
  }
  CHECK(sorted[0] != sorted[1]);
  CHECK(sorted[1] != sorted[2]);
  // A member's resample follows its seed alone (the same on a resume, whatever the others).
  CHECK(member_training_samples(train, {2023}, true)[0] == boot[1]);

  // The trainer uses it: the same seeds and schedule, another data multiset per member.
  namespace fs = std::filesystem;
  const fs::path root = fresh_directory("tg_bootstrap_test_");
  TrainOptions o = toy_training(root, 40, 2, 1, 0.2);
  const TrainReport whole = train_ensemble(o);
  o.out = (root / "bootstrapped").string();
  o.bootstrap = true;
  const TrainReport bagged = train_ensemble(o);
  CHECK(bagged.train_samples == whole.train_samples);
  CHECK(bagged.val_position_mm[0] != whole.val_position_mm[0]);
  fs::remove_all(root);
}

// The rotation path (6D output, Gram-Schmidt, geodesic loss and its gradients) learns where
// the rotation is visible: clouds turned rigidly about z by up to 0.2 rad. (On the simulated
// tissue no run gets below the zero-motion predictor's rotation error; docs/training.md.)
TEST_CASE("the network learns a rigid rotation well below the zero-motion predictor's error") {
  namespace fs = std::filesystem;
  const fs::path root = fresh_directory("tg_rotation_test_");
  TrainOptions o = toy_training(root, 300, 1, 12, 0.1);
  o.threads = 1;
  const TrainReport r = train_ensemble(o);
  const double trivial = r.validation.trivial_rotation_deg;
  CHECK(trivial > 4.0);  // the toy's turns: uniform in +-0.2 rad, 5.7 degrees on average
  CHECK(r.validation.ensemble_rotation_deg < 0.6 * trivial);  // measured: 2.6 against 6.0
  fs::remove_all(root);
}
