// Whether the rotation is found once the translation is taken out of the input: for each
// sample of a dataset, the ensemble predicts (p-hat, R-hat) from (current, goal) as the loop
// does; then the goal cloud is moved back by a translation and the ensemble predicts again,
// and that second rotation (and p-hat plus the second translation) is judged against the
// label. Moved back by the predicted p-hat this is a two-pass policy; moved back by the
// true translation it is that policy's best case (the translation known exactly). Errors
// are means over the samples, beside the zero-motion predictor's, overall and by the size of
// the true translation. Prints one JSON object.
// usage: two_pass --data DIR --ensemble DIR [--max-samples N] [--threads T]
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "tissueguard/core/error.h"
#include "tissueguard/core/uncertainty.h"
#include "tissueguard/io/dataset.h"
#include "tissueguard/policy/ensemble.h"

using namespace tissueguard;

namespace {

constexpr double kRadToDeg = 57.29577951308232;

// Sums of one predictor's errors over a set of samples.
struct Errors {
  double translation_mm{0}, rotation_deg{0};
  void add(const Eigen::Vector3d& p, const Eigen::Matrix3d& R, const Eigen::Vector3d& true_p,
           const Eigen::Matrix3d& true_R) {
    translation_mm += (p - true_p).norm();
    rotation_deg += geodesic_angle_rad(R, true_R) * kRadToDeg;
  }
};

struct Bin {
  Bin(double lo, double hi) : lo_mm(lo), hi_mm(hi) {}
  double lo_mm, hi_mm;
  long samples{0};
  Errors zero, one_pass, two_pass, known_shift;
};

EnsembleEstimate predict(Policy& policy, const Eigen::MatrixXf& current,
                         const Eigen::MatrixXf& goal) {
  NetworkInput in;
  in.current = current;
  in.goal = goal;
  return aggregate(policy.predict(in).members);
}

Eigen::MatrixXf moved_back(const Eigen::MatrixXf& goal, const Eigen::Vector3d& by_mm) {
  Eigen::MatrixXf g = goal;
  g.colwise() -= (by_mm / 1000.0).cast<float>();
  return g;
}

void print_errors(const char* name, const Errors& e, double n, bool comma) {
  std::printf("\"%s\": {\"translation_mm\": %.3f, \"rotation_deg\": %.3f}%s", name,
              e.translation_mm / n, e.rotation_deg / n, comma ? ", " : "");
}

int usage() {
  std::fprintf(stderr,
               "usage: two_pass --data DIR --ensemble DIR [--max-samples N] [--threads T]\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string data, ensemble;
  long max_samples = 0;
  int threads = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has = i + 1 < argc;
    if (a == "--data" && has)
      data = argv[++i];
    else if (a == "--ensemble" && has)
      ensemble = argv[++i];
    else if (a == "--max-samples" && has)
      max_samples = std::atol(argv[++i]);
    else if (a == "--threads" && has)
      threads = std::atoi(argv[++i]);
    else
      return usage();
  }
  if (data.empty() || ensemble.empty() || max_samples < 0 || threads < 1) return usage();
  try {
    policy::EnsembleOptions eo;
    eo.threads = threads;
    const auto policy = policy::load_ensemble(ensemble, eo);
    io::DatasetReader reader(data);
    if (reader.points() != policy->points() || reader.channels() != policy->current_channels())
      throw FormatError(data + ": " + std::to_string(reader.points()) + " points of " +
                        std::to_string(reader.channels()) + " channels; the ensemble takes " +
                        std::to_string(policy->points()) + " of " +
                        std::to_string(policy->current_channels()));
    const std::array<double, 6> edges = {0, 1, 3, 10, 30, std::numeric_limits<double>::infinity()};
    std::vector<Bin> bins;
    for (std::size_t k = 0; k + 1 < edges.size(); ++k) bins.emplace_back(edges[k], edges[k + 1]);
    Bin all(0, edges.back());
    io::Sample s;
    long n = 0;
    while (reader.next(s) && (max_samples == 0 || n < max_samples)) {
      ++n;
      const Eigen::Vector3d true_p = s.translation_m.at(0).cast<double>() * 1000.0;
      const Eigen::Matrix3d true_R = s.rotation.at(0).cast<double>();
      const EnsembleEstimate first = predict(*policy, s.current, s.goal);
      const EnsembleEstimate second =
          predict(*policy, s.current, moved_back(s.goal, first.translation_mm));
      const EnsembleEstimate known = predict(*policy, s.current, moved_back(s.goal, true_p));
      for (Bin* b : {&all, &bins[0], &bins[1], &bins[2], &bins[3], &bins[4]}) {
        if (b != &all && !(true_p.norm() >= b->lo_mm && true_p.norm() < b->hi_mm)) continue;
        ++b->samples;
        b->zero.add(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity(), true_p, true_R);
        b->one_pass.add(first.translation_mm, first.rotation, true_p, true_R);
        b->two_pass.add(first.translation_mm + second.translation_mm, second.rotation, true_p,
                        true_R);
        b->known_shift.add(true_p + known.translation_mm, known.rotation, true_p, true_R);
      }
    }
    if (n == 0) throw FormatError(data + ": no samples");
    std::printf("{\"data\": \"%s\", \"ensemble\": \"%s\", \"samples\": %ld, \"bins\": [",
                data.c_str(), ensemble.c_str(), n);
    bins.insert(bins.begin(), all);
    for (std::size_t k = 0; k < bins.size(); ++k) {
      const Bin& b = bins[k];
      std::printf("%s{\"lo_mm\": %g, \"hi_mm\": %s, \"samples\": %ld", k ? ", " : "", b.lo_mm,
                  std::isfinite(b.hi_mm) ? std::to_string(b.hi_mm).c_str() : "null", b.samples);
      if (b.samples > 0) {
        const double c = static_cast<double>(b.samples);
        std::printf(", ");
        print_errors("zero_motion", b.zero, c, true);
        print_errors("one_pass", b.one_pass, c, true);
        print_errors("two_pass", b.two_pass, c, true);
        print_errors("known_translation", b.known_shift, c, false);
      }
      std::printf("}");
    }
    std::printf("]}\n");
  } catch (const Error& e) {
    std::fprintf(stderr, "two_pass: %s\n", e.what());
    return 2;
  }
  return 0;
}
