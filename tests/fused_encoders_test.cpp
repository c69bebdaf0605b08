// The fused CPU encoder kernel (core/policy/src/fused.h) against the LibTorch path it
// replaces for inference, with a float64 evaluation of the LibTorch path as the judge: both
// are float32, summing in different orders, so neither is exact; the kernel must be as close
// to float64 as LibTorch's float32 path is.
#include <algorithm>
#include <string>
#include <vector>

#include "fused.h"
#include "policy_test_support.h"
#include "tissueguard/core/error.h"
#include "tissueguard/policy/model_file.h"
#include "tissueguard/policy/torch_network.h"
#include "torch_doctest.h"

using namespace tissueguard;
using namespace tissueguard::policy;
using namespace tissueguard::policy::detail;

namespace {

using RowMajor = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct Case {
  TowerGeometry current, goal;
  NetworkInput in;
  TowerInputs inputs;  ///< what the towers take (with cross offsets when the network has them)
};

Case make_case(const Architecture& a, unsigned seed) {
  Case c;
  c.in = test::slab_input(a.points, a.current_channels, seed);
  const RowMajor cur = c.in.current.topRows(3);
  const RowMajor goal = c.in.goal;
  c.current = tower_geometry(cur.data(), a.points, a);
  c.goal = tower_geometry(goal.data(), a.points, a);
  c.inputs = tower_inputs(a, c.in.current.data(), c.in.goal.data());
  return c;
}

void serial(long n, const std::function<void(long, long)>& body) { body(0, n); }

torch::Tensor fused_encode(FusedEncoders& f, const Case& c, int first, int count) {
  torch::Tensor out = torch::empty({count, 1, 2L * f.features()});
  f.encode(c.current, c.goal, c.inputs.current.data(), c.inputs.goal.data(), first, count,
           out.data_ptr<float>(), serial);
  return out;
}

// The LibTorch encoders at `type` (float32 as shipped, float64 as the judge).
torch::Tensor torch_encode(const StackedParams& p32, const Case& c, torch::ScalarType type) {
  const Architecture& a = p32.arch;
  StackedParams p = p32;
  for (auto& kv : p.p) kv.second = kv.second.to(type);
  BatchGeometry g = batch_geometry({&c.current}, {&c.goal}, 1, torch::kCPU);
  for (auto* tower : {&g.current, &g.goal})
    for (auto& level : *tower) {
      level.offsets = level.offsets.to(type);
      level.density_scale = level.density_scale.to(type);
    }
  auto cur = torch::from_blob(const_cast<float*>(c.inputs.current.data()),
                              {1, a.points, a.current_features()})
                 .to(type);
  auto goal =
      torch::from_blob(const_cast<float*>(c.inputs.goal.data()), {1, a.points, a.goal_features()})
          .to(type);
  return encode(p, g, cur, goal);
}

double max_abs(const torch::Tensor& t) { return t.abs().max().item<double>(); }

// `a` with other level widths and WeightNet outputs: the kernel's paths for widths that are
// not a multiple of its vectors.
Architecture with_widths(Architecture a, const std::vector<int>& channels, int weights) {
  for (std::size_t l = 0; l < a.levels.size(); ++l) a.levels[l].mlp = {channels[l]};
  a.weight_channels = weights;
  a.name += " widths";
  return a;
}

std::vector<TensorMap> members_of(const StackedParams& p) {
  std::vector<TensorMap> out;
  for (int i = 0; i < p.members; ++i) out.push_back(unstack_params(p, i));
  return out;
}

}  // namespace

TEST_CASE("the fused encoders are as close to float64 as LibTorch's float32 encoders are") {
  torch::InferenceMode guard;
  for (const Architecture& a :
       {lite_architecture(), with_cross_offsets(lite_architecture()), reference_architecture(),
        reference_bimanual_architecture(), with_widths(lite_architecture(), {24, 40, 72}, 5),
        with_widths(lite_architecture(), {48, 80, 96}, 16)}) {
    CAPTURE(a.summary());
    const StackedParams p = init_params(a, {11, 12, 13}, torch::kCPU);
    FusedEncoders fused(a, members_of(p));
    REQUIRE(fused.features() == a.feature_channels());
    for (unsigned seed : {3u, 4u, 5u}) {
      CAPTURE(seed);
      const Case c = make_case(a, seed);
      const torch::Tensor judge = torch_encode(p, c, torch::kFloat64);
      const torch::Tensor ours = fused_encode(fused, c, 0, 3).to(torch::kFloat64);
      const torch::Tensor theirs = torch_encode(p, c, torch::kFloat32).to(torch::kFloat64);
      const double scale = max_abs(judge);
      const double our_error = max_abs(ours - judge) / scale;
      const double their_error = max_abs(theirs - judge) / scale;
      MESSAGE(a.name << " seed " << seed << ": fused " << our_error << ", LibTorch float32 "
                     << their_error << " (relative to float64)");
      // float32 summation noise, amplified by the GroupNorms of three levels (random `lite`
      // members amplify most: up to 3e-4 of the features' scale for either path); an error
      // in the kernel shows as O(0.1) and more.
      CHECK(our_error < 1e-3);
      CHECK(our_error < std::max(5.0 * their_error, 1e-6));
    }
  }
}

TEST_CASE("the shipped ensemble's fused encoders match float64 as closely as LibTorch's") {
  torch::InferenceMode guard;
  const std::string dir = std::string(TG_SOURCE_DIR) + "/assets/ensemble";
  const Manifest manifest = read_manifest(dir);
  std::vector<TensorMap> members(manifest.members.size());
  std::vector<const TensorMap*> pointers;
  for (std::size_t i = 0; i < members.size(); ++i) {
    ModelMetadata meta;
    read_member_file(dir + "/" + manifest.members[i].file, meta, members[i]);
    pointers.push_back(&members[i]);
  }
  const Architecture& a = manifest.architecture;
  const StackedParams p = stack_params(a, pointers, torch::kCPU);
  FusedEncoders fused(a, members);
  const int m = static_cast<int>(members.size());
  for (unsigned seed : {1u, 2u}) {
    const Case c = make_case(a, seed);
    const torch::Tensor judge = torch_encode(p, c, torch::kFloat64);
    const double scale = max_abs(judge);
    const double ours = max_abs(fused_encode(fused, c, 0, m).to(torch::kFloat64) - judge) / scale;
    const double theirs =
        max_abs(torch_encode(p, c, torch::kFloat32).to(torch::kFloat64) - judge) / scale;
    MESSAGE("shipped ensemble seed " << seed << ": fused " << ours << ", LibTorch float32 "
                                     << theirs);
    CHECK(ours < 1e-3);
    CHECK(ours < std::max(5.0 * theirs, 1e-6));
  }
}

TEST_CASE("the fused head is as close to float64 as LibTorch's float32 head is") {
  torch::InferenceMode guard;
  for (const Architecture& a :
       {lite_architecture(), reference_architecture(), reference_bimanual_architecture()}) {
    CAPTURE(a.summary());
    const StackedParams p32 = init_params(a, {11, 12, 13}, torch::kCPU);
    StackedParams p64 = p32;
    for (auto& kv : p64.p) kv.second = kv.second.to(torch::kFloat64);
    FusedHead head(a, members_of(p32));
    FusedEncoders encoders(a, members_of(p32));
    REQUIRE(head.inputs() == 2 * a.feature_channels());
    REQUIRE(head.outputs() == a.outputs());
    for (unsigned seed : {3u, 4u}) {
      CAPTURE(seed);
      // The encodings the head reads, as the encoders give them (ReLU outputs of GroupNorm).
      const torch::Tensor enc = fused_encode(encoders, make_case(a, seed), 0, p32.members);
      const torch::Tensor judge = head_output(p64, head_hidden(p64, enc.to(torch::kFloat64)));
      const torch::Tensor theirs = head_output(p32, head_hidden(p32, enc)).to(torch::kFloat64);
      torch::Tensor ours = torch::empty({p32.members, 1, head.outputs()});
      std::vector<float> h(static_cast<std::size_t>(head.hidden()));
      for (int m = 0; m < p32.members; ++m) {
        head.hidden_layers(m, enc[m].contiguous().data_ptr<float>(), h.data());
        head.output_layer(m, h.data(), ours[m].data_ptr<float>());
      }
      const double scale = max_abs(judge);
      const double our_error = max_abs(ours.to(torch::kFloat64) - judge) / scale;
      const double their_error = max_abs(theirs - judge) / scale;
      MESSAGE(a.name << " seed " << seed << ": fused head " << our_error << ", LibTorch float32 "
                     << their_error << " (relative to float64)");
      // A wrong weight layout or norm shows as O(0.1); float32 sums over 512 inputs as 1e-6.
      CHECK(our_error < 1e-4);
      CHECK(our_error < std::max(5.0 * their_error, 1e-6));
    }
  }
}

TEST_CASE("the fused encoders read the cross-offset channels") {
  const Architecture a = with_cross_offsets(lite_architecture());
  const StackedParams p = init_params(a, {21}, torch::kCPU);
  FusedEncoders fused(a, members_of(p));
  Case c = make_case(a, 4);
  const torch::Tensor with = fused_encode(fused, c, 0, 1);
  // The same clouds and geometry, only the current tower's offsets zeroed.
  const int f = a.current_features();
  for (int j = 0; j < a.points; ++j)
    for (int k = f - 3; k < f; ++k) c.inputs.current[static_cast<std::size_t>(j * f + k)] = 0.0f;
  CHECK(max_abs(fused_encode(fused, c, 0, 1) - with) > 1e-3 * max_abs(with));
}

TEST_CASE("members run through the fused kernel one at a time equal the members run together") {
  const Architecture a = lite_architecture();
  const StackedParams p = init_params(a, {1, 2, 3, 4}, torch::kCPU);
  FusedEncoders fused(a, members_of(p));
  const Case c = make_case(a, 9);
  const torch::Tensor all = fused_encode(fused, c, 0, 4);
  for (int i = 0; i < 4; ++i) CHECK(torch::equal(fused_encode(fused, c, i, 1)[0], all[i]));
  // Two towers on two threads, as the policy runs them, give the same numbers as one thread.
  torch::Tensor threaded = torch::empty_like(all);
  fused.encode(c.current, c.goal, c.inputs.current.data(), c.inputs.goal.data(), 0, 4,
               threaded.data_ptr<float>(), [](long n, const std::function<void(long, long)>& body) {
                 at::parallel_for(0, n, 1, body);
               });
  CHECK(torch::equal(threaded, all));
}

TEST_CASE("the fused kernel refuses members outside the ensemble and levels it does not cover") {
  const Architecture a = lite_architecture();
  const StackedParams p = init_params(a, {1, 2}, torch::kCPU);
  FusedEncoders fused(a, members_of(p));
  const Case c = make_case(a, 1);
  CHECK_THROWS_AS(fused_encode(fused, c, 1, 2), ModelError);
  CHECK_THROWS_AS(fused_encode(fused, c, -1, 1), ModelError);
  Architecture two = a;
  two.levels[0].mlp = {32, 32};
  CHECK_FALSE(FusedEncoders::supports(two));
  CHECK_THROWS_AS(FusedEncoders(two, {}), ModelError);
  // A member file without one of the level's tensors is named.
  std::vector<TensorMap> broken = members_of(p);
  broken[1].erase("sa2_g.linear.weight");
  CHECK_THROWS_WITH_AS(FusedEncoders(a, broken), doctest::Contains("sa2_g.linear.weight"),
                       ModelError);
}

TEST_CASE("the training path's aggregation and its gradients equal torch::bmm's") {
  for (int w : {16, 8, 5}) {
    CAPTURE(w);
    torch::manual_seed(7);
    const auto f = torch::randn({37, 12, 20}).requires_grad_(true);
    const auto wt = torch::randn({37, 12, w}).requires_grad_(true);
    const auto g = torch::randn({37, 20, w});
    const auto ours = aggregate(f, wt);
    const auto gradients = torch::autograd::grad({ours}, {f, wt}, {g});
    const auto f2 = f.detach().clone().requires_grad_(true);
    const auto wt2 = wt.detach().clone().requires_grad_(true);
    const auto theirs = torch::bmm(f2.transpose(1, 2), wt2);
    const auto reference = torch::autograd::grad({theirs}, {f2, wt2}, {g});
    CHECK(max_abs(ours - theirs) < 1e-5);
    CHECK(max_abs(gradients[0] - reference[0]) < 1e-5);
    CHECK(max_abs(gradients[1] - reference[1]) < 1e-5);
  }
}

// The float32 kernel against LibTorch's operators in float64 (the other branch of
// group_norm_relu), for the shapes the network uses: many rows of few channels, one row of
// many (the head), a single channel (DensityNet's last layer), with and without the ReLU.
TEST_CASE("the training path's GroupNorm-ReLU and its gradients equal LibTorch's in float64") {
  struct Shape {
    long M, B, L, C;
  };
  for (const Shape s :
       {Shape{3, 4, 50, 8}, Shape{2, 5, 1, 32}, Shape{2, 3, 70, 1}, Shape{1, 2, 130, 20}}) {
    for (bool relu : {true, false}) {
      CAPTURE(s.L);
      CAPTURE(s.C);
      CAPTURE(relu);
      torch::manual_seed(11);
      // An offset mean, as the layers see, so that centring matters.
      const auto x = (torch::randn({s.M, s.B, s.L, s.C}) * 3 + 2).requires_grad_(true);
      const auto gamma = (torch::rand({s.M, s.C}) + 0.5).requires_grad_(true);
      const auto beta = (torch::randn({s.M, s.C}) * 0.3).requires_grad_(true);
      const auto g = torch::randn({s.M, s.B, s.L, s.C});
      const auto ours = group_norm_relu(x, gamma, beta, relu);
      const auto grads = torch::autograd::grad({ours}, {x, gamma, beta}, {g});
      auto x64 = x.detach().to(torch::kDouble).requires_grad_(true);
      auto gamma64 = gamma.detach().to(torch::kDouble).requires_grad_(true);
      auto beta64 = beta.detach().to(torch::kDouble).requires_grad_(true);
      const auto theirs = group_norm_relu(x64, gamma64, beta64, relu);
      const auto ref =
          torch::autograd::grad({theirs}, {x64, gamma64, beta64}, {g.to(torch::kDouble)});
      CHECK(max_abs(ours.to(torch::kDouble) - theirs) < 1e-5);
      CHECK(max_abs(grads[0].to(torch::kDouble) - ref[0]) < 1e-4);
      CHECK(max_abs(grads[1].to(torch::kDouble) - ref[1]) < 1e-3);
      CHECK(max_abs(grads[2].to(torch::kDouble) - ref[2]) < 1e-3);
      // The ReLU's zeros are where the float64 path's are.
      if (relu) CHECK(((ours > 0) != (theirs > 0)).sum().item<long>() <= 1);
    }
  }
}
