// The training path's fused set-abstraction levels (core/policy/src/fused_backward.h, run by
// network.cpp's FusedLevel autograd Function) against LibTorch autograd on the unfused
// operators: every parameter's gradient and the inputs', with a float64 evaluation of the
// unfused path as the judge (both float32 paths sum in different orders, so neither is exact;
// the fused one must be as close to float64 as LibTorch's float32 path is), and training
// steps that give the same losses either way.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "policy_test_support.h"
#include "tissueguard/io/dataset.h"
#include "tissueguard/policy/torch_network.h"
#include "tissueguard/train/trainer.h"
#include "torch_doctest.h"

using namespace tissueguard;
using namespace tissueguard::policy;
using namespace tissueguard::policy::detail;

namespace {

using RowMajor = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// groups x B slab clouds (group-major), as the trainer batches them: member m sees its own.
struct Clouds {
  std::vector<TowerGeometry> current_geometry, goal_geometry;
  std::vector<float> current, goal;  // [groups * B * P, features], channels last
};

Clouds make_clouds(const Architecture& a, int groups, int batch, unsigned seed) {
  Clouds c;
  const int n = groups * batch;
  c.current_geometry.reserve(static_cast<std::size_t>(n));
  c.goal_geometry.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const NetworkInput in = test::slab_input(a.points, a.current_channels, seed + 17u * i);
    const RowMajor cur = in.current.topRows(3);
    const RowMajor goal = in.goal;
    c.current_geometry.push_back(tower_geometry(cur.data(), a.points, a));
    c.goal_geometry.push_back(tower_geometry(goal.data(), a.points, a));
    const TowerInputs t = tower_inputs(a, in.current.data(), in.goal.data());
    c.current.insert(c.current.end(), t.current.begin(), t.current.end());
    c.goal.insert(c.goal.end(), t.goal.begin(), t.goal.end());
  }
  return c;
}

// The members' outputs through LibTorch's operators, no gradients: [M, B, outputs].
torch::Tensor gradients_free_forward(const StackedParams& p, const Clouds& c, int batch) {
  const Architecture& a = p.arch;
  std::vector<const TowerGeometry*> gc, gg;
  for (std::size_t i = 0; i < c.current_geometry.size(); ++i) {
    gc.push_back(&c.current_geometry[i]);
    gg.push_back(&c.goal_geometry[i]);
  }
  const BatchGeometry g = batch_geometry(gc, gg, 1, torch::kCPU);
  const long P = a.points;
  const auto cur =
      torch::from_blob(const_cast<float*>(c.current.data()), {1, batch * P, a.current_features()});
  const auto goal =
      torch::from_blob(const_cast<float*>(c.goal.data()), {1, batch * P, a.goal_features()});
  return head_output(p, head_hidden(p, encode(p, g, cur, goal))).contiguous();
}

struct Gradients {
  std::map<std::string, torch::Tensor> params;  // float64
  torch::Tensor current, goal;                  // the towers' inputs
  torch::Tensor output;                         // [M, B, outputs]
  bool fused_levels{false};                     // the graph ran FusedLevel
  int norm_relu_nodes{0};                       // GroupNorm-ReLU nodes outside FusedLevel
};

bool graph_has(const std::shared_ptr<torch::autograd::Node>& root, const std::string& name) {
  std::set<const torch::autograd::Node*> seen;
  std::vector<std::shared_ptr<torch::autograd::Node>> todo = {root};
  while (!todo.empty()) {
    auto n = todo.back();
    todo.pop_back();
    if (!n || !seen.insert(n.get()).second) continue;
    if (n->name().find(name) != std::string::npos) return true;
    for (const auto& e : n->next_edges()) todo.push_back(e.function);
  }
  return false;
}

// How many nodes of the graph have `name` in their name.
int graph_count(const std::shared_ptr<torch::autograd::Node>& root, const std::string& name) {
  std::set<const torch::autograd::Node*> seen;
  std::vector<std::shared_ptr<torch::autograd::Node>> todo = {root};
  int n = 0;
  while (!todo.empty()) {
    auto node = todo.back();
    todo.pop_back();
    if (!node || !seen.insert(node.get()).second) continue;
    if (node->name().find(name) != std::string::npos) ++n;
    for (const auto& e : node->next_edges()) todo.push_back(e.function);
  }
  return n;
}

// d (sum of the network's outputs times fixed coefficients) / d everything, at `type`, the
// fused training kernels on or off.
Gradients gradients(const StackedParams& p32, const Clouds& c, int groups, int batch,
                    torch::ScalarType type, bool fused) {
  const Architecture& a = p32.arch;
  set_fused_training_kernels(fused);
  StackedParams p = p32;
  for (auto& kv : p.p) kv.second = kv.second.detach().to(type).requires_grad_(true);
  std::vector<const TowerGeometry*> gc, gg;
  for (std::size_t i = 0; i < c.current_geometry.size(); ++i) {
    gc.push_back(&c.current_geometry[i]);
    gg.push_back(&c.goal_geometry[i]);
  }
  BatchGeometry g = batch_geometry(gc, gg, groups, torch::kCPU);
  for (auto* tower : {&g.current, &g.goal})
    for (auto& level : *tower) {
      level.offsets = level.offsets.to(type);
      level.density_scale = level.density_scale.to(type);
    }
  const long P = a.points;
  auto cur = torch::from_blob(const_cast<float*>(c.current.data()),
                              {groups, batch * P, a.current_features()})
                 .to(type)
                 .requires_grad_(true);
  auto goal =
      torch::from_blob(const_cast<float*>(c.goal.data()), {groups, batch * P, a.goal_features()})
          .to(type)
          .requires_grad_(true);
  const torch::Tensor out = head_output(p, head_hidden(p, encode(p, g, cur, goal)));
  torch::manual_seed(5);
  const torch::Tensor coef = torch::randn(out.sizes(), torch::kFloat64).to(type);
  const torch::Tensor loss = (out * coef).sum();
  Gradients r;
  r.fused_levels = graph_has(loss.grad_fn(), "FusedLevel");
  r.norm_relu_nodes = graph_count(loss.grad_fn(), "NormRelu");
  std::vector<torch::Tensor> inputs = {cur, goal};
  std::vector<std::string> names;
  for (const auto& kv : p.p) {
    names.push_back(kv.first);
    inputs.push_back(kv.second);
  }
  const auto grads = torch::autograd::grad({loss}, inputs);
  r.current = grads[0].to(torch::kFloat64);
  r.goal = grads[1].to(torch::kFloat64);
  for (std::size_t i = 0; i < names.size(); ++i)
    r.params[names[i]] = grads[i + 2].to(torch::kFloat64);
  r.output = out.detach().to(torch::kFloat64);
  set_fused_training_kernels(true);
  return r;
}

double max_abs(const torch::Tensor& t) { return t.abs().max().item<double>(); }

// The tolerance of one tensor's gradient: within four times LibTorch float32's own error
// against float64, plus 1 % of the tensor's scale. Both float32 paths share the forward's
// rounding, and random members amplify it through the GroupNorms (up to 5 % in DensityNet's
// layers, for either path alike, where its input barely varies); elsewhere the error is 1e-5
// to 1e-3. The next test case shows what the tolerance still catches.
bool within(double ours, double theirs) { return ours < 4.0 * theirs + 1e-2; }

// A tensor's error against the judge, relative to the largest judged gradient of the same
// parameter. Parameters whose gradient is zero in exact arithmetic (a bias just before a
// GroupNorm, which the normalisation's mean removes) are measured against the largest
// gradient of the whole network instead, as their float noise is.
struct Errors {
  std::map<std::string, double> by_name;
  std::set<std::string> vanishing;  ///< judged against the network's scale, not their own
  double worst{0};
  std::string worst_name;
};

Errors errors(const Gradients& ours, const Gradients& judge) {
  double global = 0;
  for (const auto& [n, t] : judge.params) global = std::max(global, t.norm().item<double>());
  Errors e;
  auto add = [&](const std::string& n, const torch::Tensor& o, const torch::Tensor& j) {
    const double own = j.norm().item<double>();
    if (own < 1e-3 * global) e.vanishing.insert(n);
    const double scale = std::max(own, 1e-3 * global);
    const double err = (o - j).norm().item<double>() / scale;
    e.by_name[n] = err;
    if (err >= e.worst) {
      e.worst = err;
      e.worst_name = n;
    }
  };
  for (const auto& [n, t] : judge.params) add(n, ours.params.at(n), t);
  add("input: current", ours.current, judge.current);
  add("input: goal", ours.goal, judge.goal);
  return e;
}

// Four architectures' worth of gradients: the judge (float64, unfused), ours (float32, fused)
// and LibTorch's float32 operators, for per-member clouds (training) and shared ones. `lite`
// at three quarters' width (24, 48 and 96 channels) takes the row-by-row path, the others the
// per-centre kernels.
struct Judged {
  std::string what;
  Gradients judge, ours, theirs;
};

const std::vector<Judged>& judged() {
  static const std::vector<Judged> all = [] {
    std::vector<Judged> out;
    for (const Architecture& a :
         {lite_architecture(), with_cross_offsets(lite_architecture()),
          resized(lite_architecture(), 256, 0.75), reference_architecture()}) {
      const int M = 2, B = a.points > 256 ? 1 : 2;
      const StackedParams p = init_params(a, {31, 32}, torch::kCPU);
      for (int groups : {M, 1}) {
        const Clouds c = make_clouds(a, groups, B, 40u + static_cast<unsigned>(groups));
        Judged j;
        j.what = a.summary() + ", groups " + std::to_string(groups);
        j.judge = gradients(p, c, groups, B, torch::kFloat64, false);
        j.ours = gradients(p, c, groups, B, torch::kFloat32, true);
        j.theirs = gradients(p, c, groups, B, torch::kFloat32, false);
        out.push_back(std::move(j));
      }
    }
    return out;
  }();
  return all;
}

}  // namespace

TEST_CASE("the fused levels' gradients are as close to float64 as LibTorch autograd's") {
  for (const Judged& j : judged()) {
    CAPTURE(j.what);
    REQUIRE(j.ours.fused_levels);
    REQUIRE_FALSE(j.theirs.fused_levels);
    REQUIRE_FALSE(j.judge.fused_levels);
    // The linear layer after each aggregation and its GroupNorm-ReLU run inside FusedLevel:
    // the only GroupNorm-ReLU nodes left are the head's three (fc1, fc3, fc4).
    CHECK(j.ours.norm_relu_nodes == 3);
    const Errors eo = errors(j.ours, j.judge), et = errors(j.theirs, j.judge);
    // How much of the tolerance the closest tensor uses (1 = at the bound).
    double closest = 0;
    for (const auto& [name, err] : eo.by_name)
      closest = std::max(closest, err / (4.0 * et.by_name.at(name) + 1e-2));
    MESSAGE(j.what << ": fused worst " << eo.worst << " (" << eo.worst_name
                   << "), LibTorch float32 worst " << et.worst << " (" << et.worst_name
                   << "); the closest tensor at " << closest << " of its tolerance");
    CHECK(max_abs(j.ours.output - j.judge.output) / max_abs(j.judge.output) < 1e-4);
    // Every parameter of both towers and the head, and both inputs.
    CHECK(eo.by_name.size() == j.judge.params.size() + 2);
    for (const auto& [name, err] : eo.by_name) {
      CAPTURE(name);
      CAPTURE(et.by_name.at(name));
      CHECK(within(err, et.by_name.at(name)));
    }
  }
}

TEST_CASE("the trainer's fused inference predicts what the LibTorch path does, every member") {
  // The validation path: random members (as training starts), cross offsets and not.
  for (const Architecture& a : {lite_architecture(), with_cross_offsets(lite_architecture())}) {
    CAPTURE(a.summary());
    const StackedParams p = init_params(a, {31, 32, 33}, torch::kCPU);
    const int batch = 3;
    const Clouds c = make_clouds(a, 1, batch, 77);
    torch::Tensor theirs;
    {
      torch::NoGradGuard no_grad;
      theirs = gradients_free_forward(p, c, batch);  // [M, B, outputs], LibTorch's operators
    }
    REQUIRE(FusedInference::supports(p));
    FusedInference f(p);
    const long P = a.points, O = f.outputs();
    std::vector<float> out(static_cast<std::size_t>(p.members * O));
    double worst = 0;
    for (int b = 0; b < batch; ++b) {
      f.predict(c.current_geometry[static_cast<std::size_t>(b)],
                c.goal_geometry[static_cast<std::size_t>(b)],
                c.current.data() + b * P * a.current_features(),
                c.goal.data() + b * P * a.goal_features(), out.data());
      for (int m = 0; m < p.members; ++m)
        for (long o = 0; o < O; ++o)
          worst = std::max(worst, std::abs(out[static_cast<std::size_t>(m * O + o)] -
                                           theirs[m][b][o].item<double>()));
    }
    CHECK(worst < 1e-4 * max_abs(theirs.to(torch::kFloat64)));
    // A snapshot: changing the members afterwards does not change its predictions...
    StackedParams q = p;
    for (auto& kv : q.p) kv.second = kv.second.clone();
    FusedInference g(q);
    q.p.begin()->second.add_(1.0);
    std::vector<float> again(out.size());
    g.predict(c.current_geometry.back(), c.goal_geometry.back(),
              c.current.data() + (batch - 1) * P * a.current_features(),
              c.goal.data() + (batch - 1) * P * a.goal_features(), again.data());
    CHECK(again == out);
  }
}

TEST_CASE("the gradient tolerance flags a gradient 5 % off and another member's gradient") {
  // The same judgement applied to faults a fused backward could have: it must flag them in
  // every tensor that has a gradient (not those zero in exact arithmetic: a bias just before
  // a GroupNorm, whose mean removes it).
  for (const Judged& j : judged()) {
    CAPTURE(j.what);
    const Errors et = errors(j.theirs, j.judge);
    Gradients scaled = j.ours, swapped = j.ours;
    for (auto& [n, t] : scaled.params) t = t * 1.05;
    scaled.current = scaled.current * 1.05;
    scaled.goal = scaled.goal * 1.05;
    for (auto& [n, t] : swapped.params) t = t.flip(0);  // member 0's gradient for member 1's
    const Errors es = errors(scaled, j.judge), ew = errors(swapped, j.judge);
    std::size_t with_gradient = 0, flagged_scaled = 0, flagged_swapped = 0;
    // The levels' linear layers and their GroupNorms (FusedLevel's last step), on their own.
    std::size_t linear = 0, linear_scaled = 0, linear_swapped = 0;
    for (const auto& [name, err] : es.by_name) {
      if (et.vanishing.count(name)) continue;
      ++with_gradient;
      const bool is_linear = name.find("linear.") != std::string::npos;
      linear += is_linear;
      if (!within(err, et.by_name.at(name))) {
        ++flagged_scaled;
        linear_scaled += is_linear;
      }
      if (name.rfind("input", 0) != 0 && !within(ew.by_name.at(name), et.by_name.at(name))) {
        ++flagged_swapped;
        linear_swapped += is_linear;
      }
    }
    MESSAGE(j.what << ": of " << with_gradient << " tensors with a gradient, 5 % off flagged in "
                   << flagged_scaled << ", members swapped in " << flagged_swapped
                   << "; of the levels' " << linear << " linear and GroupNorm tensors, "
                   << linear_scaled << " and " << linear_swapped);
    CHECK(with_gradient > es.by_name.size() / 2);
    // At least every level's linear weight and both GroupNorm tensors, in both towers (its
    // bias, which the GroupNorm's mean removes, counts where float noise gives it a gradient).
    CHECK(linear >= 6 * 3);
    CHECK(linear_scaled == linear);
    CHECK(linear_swapped == linear);
    // Only the few tensors where float32 itself is several percent off can hide 5 %.
    CHECK(flagged_scaled >= with_gradient * 95 / 100);
    CHECK(flagged_swapped >= (with_gradient - 2) * 95 / 100);
  }
}

namespace {

// Every step's running mean loss of a 2-member `lite` training (batch 8, 2 epochs) on 40
// synthetic rigid motions of the slab, with the fused training kernels on or off.
std::vector<double> loss_trajectory(bool fused, double learning_rate) {
  namespace fs = std::filesystem;
  const Architecture a = lite_architecture();
  const fs::path root =
      fs::temp_directory_path() / ("tg_fused_backward_test_" + std::to_string(::getpid()));
  fs::remove_all(root);
  fs::create_directories(root / "data");
  {
    io::DatasetWriter w((root / "data" / "shard-0000-of-0001.tgds").string(), a.points,
                        a.current_channels);
    std::mt19937 rng(3);
    for (int i = 0; i < 40; ++i)
      w.write(io::synthetic_rigid_sample(
          test::slab_input(a.points, a.current_channels, 500u + static_cast<unsigned>(i)).current,
          static_cast<std::uint64_t>(i), rng));
    w.flush();
  }
  train::TrainOptions o;
  o.data = (root / "data").string();
  o.out = (root / "ensemble").string();
  o.members = 2;
  o.arch = a;
  o.threads = 2;
  o.fused_kernels = fused;
  o.hp.epochs = 2;
  o.hp.batch = 8;
  o.hp.learning_rate = learning_rate;
  o.hp.validation_fraction = 0.1;
  std::vector<double> losses;
  o.progress = [&](const train::TrainProgress& p) {
    if (!p.epoch_done) losses.push_back(p.loss);
  };
  train::train_ensemble(o);
  fs::remove_all(root);
  return losses;
}

// The largest relative difference over steps [first, last).
double largest_relative_difference(const std::vector<double>& a, const std::vector<double>& b,
                                   std::size_t first, std::size_t last) {
  double d = 0;
  for (std::size_t i = first; i < last; ++i)
    d = std::max(d, std::abs(a[i] - b[i]) / std::abs(b[i]));
  return d;
}

}  // namespace

TEST_CASE("training with the fused levels follows the LibTorch path's losses step by step") {
  const std::vector<double> ours = loss_trajectory(true, 1e-3);
  const std::vector<double> theirs = loss_trajectory(false, 1e-3);
  // The same run with a learning rate 10 % higher: what the tolerance must tell apart.
  const std::vector<double> faster = loss_trajectory(false, 1.1e-3);
  REQUIRE(ours.size() == 10);  // 36 training samples in batches of 8, two epochs
  REQUIRE(theirs.size() == ours.size());
  REQUIRE(faster.size() == ours.size());
  const double first = largest_relative_difference(ours, theirs, 0, 3);
  const double all = largest_relative_difference(ours, theirs, 0, ours.size());
  const double other_rate = largest_relative_difference(faster, theirs, 0, 3);
  MESSAGE("running loss, fused against LibTorch: first three steps within "
          << first << ", all ten within " << all << "; a 10 % higher rate: " << other_rate
          << " in the first three");
  // The first forward differs by float32 rounding (GroupNorm-amplified, 4e-5 measured), the
  // next steps by that carried through Adam's first updates.
  CHECK(first < 2e-4);
  CHECK(other_rate > 10 * 2e-4);
  // Later, Adam's normalised steps turn rounding-level differences in gradients that are
  // nearly zero into full-size updates, so the trajectories part slowly (0.8 % after ten
  // steps, measured); a wrong gradient parts them from the first update on.
  CHECK(all < 0.02);
  // The losses move: the comparison is of a trajectory, not of one number.
  CHECK(std::abs(ours.back() - ours.front()) > 0.1 * ours.front());
}

TEST_CASE("the one-loop Adam step gives torch::optim::Adam's parameters and state") {
  torch::manual_seed(9);
  std::vector<torch::Tensor> ours, theirs, initial;
  for (const std::vector<long>& shape :
       std::vector<std::vector<long>>{{2, 37}, {2, 8, 3, 1, 1}, {100001}}) {
    const torch::Tensor t = torch::randn(shape);
    initial.push_back(t.clone());
    ours.push_back(t.clone().requires_grad_(true));
    theirs.push_back(t.clone().requires_grad_(true));
  }
  torch::optim::Adam a(ours, torch::optim::AdamOptions(1e-3));
  torch::optim::Adam b(theirs, torch::optim::AdamOptions(1e-3));
  for (int step = 0; step < 6; ++step) {
    for (std::size_t i = 0; i < ours.size(); ++i) {
      // Gradients of every size, some zero, as training sees them.
      const torch::Tensor g = torch::randn(ours[i].sizes()) * std::pow(10.0, step % 3 - 1);
      ours[i].mutable_grad() = g.clone();
      theirs[i].mutable_grad() = g.clone();
    }
    ours[0].mutable_grad().narrow(1, 0, 5).zero_();
    theirs[0].mutable_grad().narrow(1, 0, 5).zero_();
    // The last step through LibTorch's own: the state the loop kept is the one it reads.
    if (step < 5) {
      adam_step(a);
      // The gradients are released: the next backward stores its own instead of adding.
      for (const torch::Tensor& t : ours) CHECK_FALSE(t.grad().defined());
    } else {
      a.step();
    }
    b.step();
  }
  for (std::size_t i = 0; i < ours.size(); ++i) {
    CAPTURE(i);
    // 6 steps of lr 1e-3 move a weight by up to 6e-3 (a learning rate 1 % off: 6e-5); the
    // rounding of the two orders is 1e-7.
    CHECK(max_abs(theirs[i].detach() - initial[i]) > 1e-3);
    CHECK(max_abs(ours[i].detach() - theirs[i].detach()) < 1e-6);
  }
  const auto& sa = a.state();
  const auto& sb = b.state();
  REQUIRE(sa.size() == sb.size());
  for (std::size_t i = 0; i < ours.size(); ++i) {
    const auto& x = static_cast<const torch::optim::AdamParamState&>(
        *sa.at(c10::guts::to_string(ours[i].unsafeGetTensorImpl())));
    const auto& y = static_cast<const torch::optim::AdamParamState&>(
        *sb.at(c10::guts::to_string(theirs[i].unsafeGetTensorImpl())));
    CHECK(x.step() == y.step());
    CHECK(max_abs(x.exp_avg() - y.exp_avg()) < 1e-6 * max_abs(y.exp_avg()) + 1e-12);
    CHECK(max_abs(x.exp_avg_sq() - y.exp_avg_sq()) < 1e-6 * max_abs(y.exp_avg_sq()) + 1e-12);
  }
}

namespace {

// pose_loss's value and d (sum_m c_m loss_m) / d out, at `type`, fused or composed.
std::pair<torch::Tensor, torch::Tensor> pose_loss_and_grad(const torch::Tensor& out,
                                                           const torch::Tensor& translation,
                                                           const torch::Tensor& rotation,
                                                           double near_goal_scale,
                                                           torch::ScalarType type, bool fused) {
  set_fused_training_kernels(fused);
  const torch::Tensor o = out.detach().to(type).requires_grad_(true);
  const torch::Tensor loss =
      pose_loss(o, translation.to(type), rotation.to(type), near_goal_scale, 54.65);
  const torch::Tensor coef = torch::arange(1, out.size(0) + 1, torch::kFloat64).to(type);
  const auto g = torch::autograd::grad({(loss * coef).sum()}, {o});
  set_fused_training_kernels(true);
  return {loss.detach().to(torch::kFloat64), g[0].to(torch::kFloat64)};
}

}  // namespace

TEST_CASE(
    "the fused pose loss and its gradient are the LibTorch composition's, judged in float64") {
  torch::manual_seed(21);
  const long M = 3, B = 6;
  torch::Tensor out = torch::randn({M, B, 9}) * 3.0;
  const torch::Tensor translation = torch::randn({M, B, 3}) * 8.0;
  const torch::Tensor rotation = gram_schmidt(torch::randn({M, B, 6}));
  // One sample predicts its label's rotation exactly: the angle sits in acos's clamp, where
  // the composition's gradient is zero.
  out[0][2].narrow(0, 3, 3).copy_(rotation[0][2].select(1, 0));
  out[0][2].narrow(0, 6, 3).copy_(rotation[0][2].select(1, 1));
  for (double near : {0.0, 10.0}) {
    for (bool shared : {false, true}) {
      CAPTURE(near);
      CAPTURE(shared);
      // Labels of one group, shared by the members, broadcast as the trainer's are.
      const torch::Tensor t = shared ? translation.narrow(0, 0, 1) : translation;
      const torch::Tensor r = shared ? rotation.narrow(0, 0, 1) : rotation;
      const auto judge = pose_loss_and_grad(out, t, r, near, torch::kFloat64, false);
      const auto ours = pose_loss_and_grad(out, t, r, near, torch::kFloat32, true);
      const auto theirs = pose_loss_and_grad(out, t, r, near, torch::kFloat32, false);
      const double loss_err = max_abs(ours.first - judge.first) / max_abs(judge.first);
      const double grad_err = max_abs(ours.second - judge.second) / max_abs(judge.second);
      const double their_grad_err = max_abs(theirs.second - judge.second) / max_abs(judge.second);
      MESSAGE("near " << near << std::string(shared ? ", shared labels" : "") << ": loss "
                      << loss_err << ", gradient " << grad_err << " (LibTorch float32 "
                      << their_grad_err << ")");
      CHECK(loss_err < 1e-6);
      CHECK(grad_err < 1e-5);
      // The clamped sample's rotation gradient is zero on both.
      CHECK(max_abs(judge.second[0][2].narrow(0, 3, 6)) == 0.0);
      CHECK(max_abs(ours.second[0][2].narrow(0, 3, 6)) == 0.0);
      // The weighting changes the gradient (the case is not trivially equal).
      CHECK(max_abs(judge.second) > 0.1);
    }
  }
  // The near-goal weighting changes the translation's gradient, which the cases above judge.
  const auto judge = pose_loss_and_grad(out, translation, rotation, 0.0, torch::kFloat64, false);
  const auto weighted =
      pose_loss_and_grad(out, translation, rotation, 10.0, torch::kFloat64, false);
  CHECK(max_abs(judge.second.narrow(2, 0, 3) - weighted.second.narrow(2, 0, 3)) > 0.01);
  // A 1 % change of one sample's translation gradient is far outside that tolerance.
  torch::Tensor off = judge.second.clone();
  off[1][3][0] *= 1.01;
  CHECK(max_abs(off - judge.second) / max_abs(judge.second) > 1e-5);
}
