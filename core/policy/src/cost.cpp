#include "tissueguard/policy/cost.h"

namespace tissueguard::policy {

namespace {

// One stage's count in both passes. A product of `rows` rows, in -> out columns, costs
// 2 x rows x in x out FLOPs forward; in training its weight gradient costs the same again,
// and its input gradient too unless its input is data (the cloud, the offsets, the
// densities), which nothing differentiates.
struct Tally {
  double forward{0}, training{0};

  void product(double rows, double in, double out, bool input_is_data = false) {
    const double f = 2.0 * rows * in * out;
    forward += f;
    training += input_is_data ? 2 * f : 3 * f;
  }

  // A stack of 1x1 convolutions over `rows` rows: in -> hidden... -> out, its first input
  // data or not.
  void stack(double rows, int in, const std::vector<int>& hidden, int out, bool input_is_data) {
    int c = in;
    for (int h : hidden) {
      product(rows, c, h, input_is_data);
      input_is_data = false;
      c = h;
    }
    product(rows, c, out, input_is_data);
  }
};

struct Costs {
  double geometry{0};
  std::vector<Tally> levels;
  Tally head;
};

// One walk over both towers counts both passes, so the two can never disagree on a layer.
Costs count(const Architecture& a) {
  a.validate();
  Costs out;
  out.levels.resize(a.levels.size());
  for (int tower = 0; tower < 2; ++tower) {
    double n = a.points;
    int features = tower == 0 ? a.current_features() : a.goal_features();
    for (std::size_t l = 0; l < a.levels.size(); ++l) {
      const SetAbstractionSpec& s = a.levels[l];
      const double centres = s.group_all ? 1.0 : s.centres;
      const double k = s.group_all ? n : s.neighbours;
      const double grouped = centres * k;
      out.geometry += 10.0 * n * n;                             // inverse density: all pairs
      if (!s.group_all) out.geometry += 2 * 8.0 * centres * n;  // FPS, then kNN per centre
      Tally& t = out.levels[l];
      const int c0 = s.mlp.front();
      // The first conv's feature part, once per point: its input is the cloud at sa1.
      t.product(n, features, c0, l == 0);
      t.product(grouped, 3, c0, true);  // its offset part, per grouped point
      for (std::size_t i = 1; i < s.mlp.size(); ++i) t.product(grouped, s.mlp[i - 1], s.mlp[i]);
      t.stack(grouped, 1, a.densitynet_hidden, 1, true);
      t.stack(grouped, 3, a.weightnet_hidden, a.weight_channels, true);
      const int c = s.mlp.back();
      t.product(grouped, c, a.weight_channels);                           // PointConv aggregation
      t.product(centres, static_cast<double>(c) * a.weight_channels, c);  // linear
      n = centres;
      features = c;
    }
  }
  out.head.stack(1, 2 * a.feature_channels(), a.head_hidden, a.outputs(), false);
  return out;
}

std::string level_name(std::size_t l) { return "sa" + std::to_string(l + 1); }

}  // namespace

std::vector<StageCost> forward_costs(const Architecture& a) {
  const Costs c = count(a);
  std::vector<StageCost> out{{"geometry", c.geometry}};
  for (std::size_t l = 0; l < c.levels.size(); ++l)
    out.push_back({level_name(l), c.levels[l].forward});
  out.push_back({"head", c.head.forward});
  return out;
}

std::vector<StageCost> training_costs(const Architecture& a) {
  const Costs c = count(a);
  std::vector<StageCost> out;
  for (std::size_t l = 0; l < c.levels.size(); ++l)
    out.push_back({level_name(l), c.levels[l].training});
  out.push_back({"head", c.head.training});
  return out;
}

double ensemble_flops(const Architecture& a, int members) {
  double f = 0;
  for (const StageCost& s : forward_costs(a))
    f += s.name == "geometry" ? s.flops : s.flops * members;
  return f;
}

double training_flops(const Architecture& a) {
  double f = 0;
  for (const StageCost& s : training_costs(a)) f += s.flops;
  return f;
}

}  // namespace tissueguard::policy
