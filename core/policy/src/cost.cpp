#include "tissueguard/policy/cost.h"

namespace tissueguard::policy {

namespace {

// A stack of 1x1 convolutions over `rows` rows: in -> hidden... -> out.
double conv_stack_flops(double rows, int in, const std::vector<int>& hidden, int out) {
  double f = 0;
  int c = in;
  for (int h : hidden) {
    f += 2.0 * rows * c * h;
    c = h;
  }
  return f + 2.0 * rows * c * out;
}

}  // namespace

std::vector<StageCost> forward_costs(const Architecture& a) {
  a.validate();
  std::vector<StageCost> out;
  StageCost geo{"geometry", 0};
  std::vector<StageCost> levels;
  // Input points and feature channels of each level, per tower (current, goal).
  for (int tower = 0; tower < 2; ++tower) {
    double n = a.points;
    int features = tower == 0 ? a.current_features() : a.goal_features();
    for (std::size_t l = 0; l < a.levels.size(); ++l) {
      const SetAbstractionSpec& s = a.levels[l];
      const double centres = s.group_all ? 1.0 : s.centres;
      const double k = s.group_all ? n : s.neighbours;
      const double grouped = centres * k;
      geo.flops += 10.0 * n * n;                             // inverse density: all pairs
      if (!s.group_all) geo.flops += 2 * 8.0 * centres * n;  // FPS, then kNN per centre
      double f = 0;
      const int c0 = s.mlp.front();
      f += 2.0 * n * features * c0;  // the feature part of the first conv, once per point
      f += 2.0 * grouped * 3 * c0;   // its offset part, per grouped point
      for (std::size_t i = 1; i < s.mlp.size(); ++i) f += 2.0 * grouped * s.mlp[i - 1] * s.mlp[i];
      f += conv_stack_flops(grouped, 1, a.densitynet_hidden, 1);
      f += conv_stack_flops(grouped, 3, a.weightnet_hidden, a.weight_channels);
      const int c = s.mlp.back();
      f += 2.0 * grouped * c * a.weight_channels;  // PointConv aggregation
      f += 2.0 * centres * (static_cast<double>(c) * a.weight_channels) * c;  // linear
      if (levels.size() <= l) levels.push_back({"sa" + std::to_string(l + 1), 0});
      levels[l].flops += f;
      n = centres;
      features = c;
    }
  }
  StageCost head{"head", conv_stack_flops(1, 2 * a.feature_channels(), a.head_hidden, a.outputs())};
  out.push_back(geo);
  out.insert(out.end(), levels.begin(), levels.end());
  out.push_back(head);
  return out;
}

double ensemble_flops(const Architecture& a, int members) {
  double f = 0;
  for (const StageCost& s : forward_costs(a))
    f += s.name == "geometry" ? s.flops : s.flops * members;
  return f;
}

}  // namespace tissueguard::policy
