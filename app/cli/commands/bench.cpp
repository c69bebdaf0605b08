// tissueguard bench: DeformerNet inference timings (one JSON object on stdout).
#ifdef HAVE_TG_POLICY
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <thread>
#include <vector>

#include "command.h"
#include "tissueguard/config/app_config.h"
#include "tissueguard/core/error.h"
#include "tissueguard/io/dataset.h"
#include "tissueguard/policy/cost.h"
#include "tissueguard/policy/ensemble.h"
#include "tissueguard/policy/runtime.h"
#include "tissueguard/train/trainer.h"

namespace tissueguard::cli {
namespace {

// A slab-like cloud (12 x 8 x 2 cm, object near the origin) with the manipulation channel on
// the 50 points nearest to a top-surface grasp point.
NetworkInput synthetic_input(int points, int channels, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> ux(-0.06f, 0.06f), uy(-0.04f, 0.04f), uz(0.0f, 0.02f);
  NetworkInput in;
  in.current.setZero(channels, points);
  in.goal.setZero(3, points);
  for (int j = 0; j < points; ++j) {
    in.current(0, j) = ux(rng);
    in.current(1, j) = uy(rng);
    in.current(2, j) = uz(rng);
    in.goal(0, j) = in.current(0, j) + 0.01f;
    in.goal(1, j) = in.current(1, j);
    in.goal(2, j) = in.current(2, j) + 0.02f * std::abs(in.current(0, j)) / 0.06f;
  }
  std::vector<std::pair<float, int>> d;
  for (int j = 0; j < points; ++j) {
    const float dx = in.current(0, j) - 0.03f, dy = in.current(1, j), dz = in.current(2, j) - 0.02f;
    d.emplace_back(dx * dx + dy * dy + dz * dz, j);
  }
  const int k = std::min(points, 50 * points / 1024 + 1);
  std::partial_sort(d.begin(), d.begin() + k, d.end());
  for (int i = 0; i < k; ++i) in.current(3, d[static_cast<std::size_t>(i)].second) = 1.0f;
  return in;
}

// Steps of a training epoch that warm up and are timed apart from the rate.
constexpr std::size_t kTrainingWarmupSteps = 2;

// Training throughput: one epoch of `members` members over `samples` synthetic samples (the
// bench's slab, moved and turned about z) in a temporary directory that is removed after.
nlohmann::json training_throughput(const policy::Architecture& a, int members, int samples,
                                   int batch, int threads, bool fused) {
  namespace fs = std::filesystem;
  const fs::path root =
      fs::temp_directory_path() / ("tissueguard-bench-train-" + std::to_string(::getpid()));
  fs::remove_all(root);
  struct Cleanup {
    fs::path p;
    ~Cleanup() {
      std::error_code ec;
      fs::remove_all(p, ec);
    }
  } cleanup{root};
  fs::create_directories(root / "data");
  {
    io::DatasetWriter w((root / "data" / "shard-0000-of-0001.tgds").string(), a.points,
                        a.current_channels);
    std::mt19937 rng(5);
    for (int i = 0; i < samples; ++i)
      w.write(io::synthetic_rigid_sample(
          synthetic_input(a.points, a.current_channels, 100u + static_cast<unsigned>(i)).current,
          static_cast<std::uint64_t>(i), rng));
    w.flush();
  }
  train::TrainOptions o;
  o.data = (root / "data").string();
  o.out = (root / "ensemble").string();
  o.members = members;
  o.arch = a;
  o.threads = threads;
  o.fused_kernels = fused;
  o.hp.epochs = 1;
  o.hp.batch = batch;
  o.hp.validation_fraction = 0.1;
  // Each step's phase times from the running totals TrainProgress reports.
  struct Phases {
    double batch{0}, forward{0}, backward{0}, optimizer{0};
    double total() const { return batch + forward + backward + optimizer; }
  };
  std::vector<Phases> step_phases;
  Phases before;
  double epoch_rate = 0;
  o.progress = [&](const train::TrainProgress& p) {
    if (p.epoch_done) return;
    const Phases now{p.batch_s, p.forward_s, p.backward_s, p.optimizer_s};
    step_phases.push_back({now.batch - before.batch, now.forward - before.forward,
                           now.backward - before.backward, now.optimizer - before.optimizer});
    before = now;
    epoch_rate = p.member_samples_per_s;
  };
  const train::TrainReport r = train::train_ensemble(o);
  // The first steps warm up (the optimiser's state, the per-thread buffers, fresh pages): a
  // one-time cost of a run, reported on its own, as the inference medians follow warm-up
  // runs. The rate is that of the median later step; the shares are of the later steps.
  const std::size_t warm = std::min<std::size_t>(kTrainingWarmupSteps, step_phases.size() - 1);
  double warmup_s = 0;
  for (std::size_t i = 0; i < warm; ++i) warmup_s += step_phases[i].total();
  std::vector<double> later;
  Phases sum;
  for (std::size_t i = warm; i < step_phases.size(); ++i) {
    const Phases& s = step_phases[i];
    later.push_back(s.total());
    sum = {sum.batch + s.batch, sum.forward + s.forward, sum.backward + s.backward,
           sum.optimizer + s.optimizer};
  }
  std::sort(later.begin(), later.end());
  const double median_s = later.empty() ? 0.0 : later[later.size() / 2];
  const double fastest_s = later.empty() ? 0.0 : later.front();
  const double slowest_s = later.empty() ? 0.0 : later.back();
  const double per_step = static_cast<double>(batch) * members;
  const auto share = [&](double s) { return sum.total() > 0 ? s / sum.total() : 0.0; };
  return {{"members", members},
          {"train_samples", r.train_samples},
          {"batch", batch},
          {"steps", step_phases.size()},
          {"warmup_steps", warm},
          {"warmup_ms", 1e3 * warmup_s},
          {"median_step_ms", 1e3 * median_s},
          {"fastest_step_ms", 1e3 * fastest_s},
          {"slowest_step_ms", 1e3 * slowest_s},
          {"member_samples_per_s", median_s > 0 ? per_step / median_s : 0.0},
          {"epoch_member_samples_per_s", epoch_rate},
          {"share",
           {{"batch_assembly", share(sum.batch)},
            {"forward", share(sum.forward)},
            {"backward", share(sum.backward)},
            {"optimizer", share(sum.optimizer)}}}};
}

// A run whose peaks moved by more than this is reported as taken on an unsteady host: on a
// quiet machine of this kind they moved by 3-4 % between runs (docs/training.md).
constexpr double kSteadyPeakSpread = 0.05;

struct Timing {
  double median_ms{0}, min_ms{0};
  PredictionTimings stages;  // of the median run
};

Timing time_policy(Policy& p, const NetworkInput& in, int repeat) {
  for (int i = 0; i < 2; ++i) p.predict(in);  // warm-up: allocator, BLAS buffers
  std::vector<PolicyOutput> runs;
  for (int i = 0; i < repeat; ++i) runs.push_back(p.predict(in));
  std::sort(runs.begin(), runs.end(), [](const PolicyOutput& a, const PolicyOutput& b) {
    return a.timings.total_ms < b.timings.total_ms;
  });
  Timing t;
  t.stages = runs[runs.size() / 2].timings;
  t.median_ms = t.stages.total_ms;
  t.min_ms = runs.front().timings.total_ms;
  return t;
}

nlohmann::json stages_json(const Timing& t) {
  return {{"median_ms", t.median_ms},
          {"min_ms", t.min_ms},
          {"geometry_ms", t.stages.geometry_ms},
          {"encoder_ms", t.stages.encoder_ms},
          {"level_ms", t.stages.level_ms},
          {"head_ms", t.stages.head_ms}};
}

using v16 = float __attribute__((vector_size(64)));

// `iterations` steps of 12 independent multiply-add chains of 16 floats (the widest vectors
// the CPU has, as the fused kernel's clones pick them), so nothing but the multiply-add
// units limits it.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#endif
float fma_chains(long iterations, float seed) {
  const v16 x = v16{} + seed, y = v16{} + 0.999999f;
  // Twelve named chains: held in registers at -O2 (an array is kept in memory there).
  v16 a0 = x, a1 = x + 1, a2 = x + 2, a3 = x + 3, a4 = x + 4, a5 = x + 5, a6 = x + 6, a7 = x + 7,
      a8 = x + 8, a9 = x + 9, a10 = x + 10, a11 = x + 11;
  for (long n = 0; n < iterations; ++n) {
    a0 = a0 * y + x;
    a1 = a1 * y + x;
    a2 = a2 * y + x;
    a3 = a3 * y + x;
    a4 = a4 * y + x;
    a5 = a5 * y + x;
    a6 = a6 * y + x;
    a7 = a7 * y + x;
    a8 = a8 * y + x;
    a9 = a9 * y + x;
    a10 = a10 * y + x;
    a11 = a11 * y + x;
  }
  const v16 s = a0 + a1 + a2 + a3 + a4 + a5 + a6 + a7 + a8 + a9 + a10 + a11;
  return s[0];
}

// The machine's multiply-add peak [GFLOP/s] on `threads` threads: the ceiling of the fused
// kernel's own vector loops, which the BLAS's sgemm (the "GEMM peak") need not reach (its
// kernel may use narrower vectors than the CPU has). The best of five short runs: one run
// of the same length read 40 % low now and then (a thread descheduled for part of it).
double measure_fma_gflops(int threads) {
  constexpr long kIterations = 12'000'000;
  constexpr int kRuns = 5;
  double best = 0;
  std::vector<float> sink(static_cast<std::size_t>(threads));
  for (int run = 0; run < kRuns; ++run) {
    std::vector<std::thread> pool;
    const auto t0 = std::chrono::steady_clock::now();
    for (int t = 0; t < threads; ++t)
      pool.emplace_back([&sink, t] {
        sink[static_cast<std::size_t>(t)] = fma_chains(kIterations, 1.0f + static_cast<float>(t));
      });
    for (auto& th : pool) th.join();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    best = std::max(best, 2.0 * 16 * 12 * static_cast<double>(kIterations) * threads / s / 1e9);
  }
  return best;
}

// The two peaks measured again through the run (at the start and after each
// configuration): on a shared or throttled host they move, and every figure of the run moves
// with them. Their spread is the run's own floor: a figure that differs from another run's
// by less than it says nothing.
struct PeakSample {
  std::string at;
  double gemm_gflops{0}, fma_gflops{0};
};

PeakSample measure_peaks(const std::string& at, int threads, int gemm_n) {
  // Torch's idle workers spin for a moment after a parallel region: let them sleep first.
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  PeakSample s{at, 0, measure_fma_gflops(threads)};
  s.gemm_gflops = policy::measure_gemm_gflops(gemm_n, 10);
  return s;
}

// (max - min) / max of one peak over the samples.
double spread(const std::vector<PeakSample>& samples, double PeakSample::*peak) {
  if (samples.empty()) return 0.0;
  double lo = samples.front().*peak, hi = lo;
  for (const PeakSample& s : samples) {
    lo = std::min(lo, s.*peak);
    hi = std::max(hi, s.*peak);
  }
  return hi > 0 ? (hi - lo) / hi : 0.0;
}

nlohmann::json peaks_json(const std::vector<PeakSample>& samples) {
  nlohmann::json j;
  for (const PeakSample& s : samples)
    j["samples"].push_back(
        {{"at", s.at}, {"gemm_gflops", s.gemm_gflops}, {"fma_gflops", s.fma_gflops}});
  j["gemm_spread"] = spread(samples, &PeakSample::gemm_gflops);
  j["fma_spread"] = spread(samples, &PeakSample::fma_gflops);
  j["steady"] =
      std::max(j["gemm_spread"].get<double>(), j["fma_spread"].get<double>()) <= kSteadyPeakSpread;
  return j;
}

// Per stage of one timed policy: the FLOPs the architecture says it does (members x the
// per-member count; geometry once), the time it took and the rate against the GEMM peak.
nlohmann::json roofline_json(const policy::Architecture& a, int members, const Timing& t,
                             double peak_gflops) {
  nlohmann::json rows = nlohmann::json::array();
  double total_flops = 0;
  std::size_t level = 0;
  for (const policy::StageCost& c : policy::forward_costs(a)) {
    double ms = 0;
    double flops = c.flops * members;
    if (c.name == "geometry") {
      ms = t.stages.geometry_ms;
      flops = c.flops;
    } else if (c.name == "head") {
      ms = t.stages.head_ms;
    } else {
      ms = level < t.stages.level_ms.size() ? t.stages.level_ms[level] : 0.0;
      ++level;
    }
    total_flops += flops;
    const double gflops = ms > 0 ? flops / (ms * 1e6) : 0.0;
    rows.push_back({{"stage", c.name},
                    {"gflop", flops / 1e9},
                    {"ms", ms},
                    {"gflops", gflops},
                    {"of_peak", peak_gflops > 0 ? gflops / peak_gflops : 0.0}});
  }
  const double gflops = t.median_ms > 0 ? total_flops / (t.median_ms * 1e6) : 0.0;
  return {{"stages", rows},
          {"total",
           {{"gflop", total_flops / 1e9},
            {"ms", t.median_ms},
            {"gflops", gflops},
            {"of_peak", peak_gflops > 0 ? gflops / peak_gflops : 0.0},
            {"bound_ms", peak_gflops > 0 ? total_flops / (peak_gflops * 1e6) : 0.0}}}};
}

// A training rate against the GEMM peak: the FLOPs of a member-sample's step counted from the
// architecture (policy::training_flops), the rate the peak would allow, and the share of it;
// and against the same products without their gradients in the same run (the batched
// encoders' stages: how much of the inference kernels' rate the step keeps; on a moving host
// a run's inference and training see different minutes of it, docs/training.md).
nlohmann::json training_roofline_json(const policy::Architecture& a, double member_samples_per_s,
                                      double peak_gflops, double fma_peak_gflops,
                                      const nlohmann::json& batched_stages) {
  const double flops = policy::training_flops(a);
  const double bound = peak_gflops > 0 ? peak_gflops * 1e9 / flops : 0.0;
  const double gflops = member_samples_per_s * flops / 1e9;
  double level_gflop = 0, level_ms = 0;
  for (const auto& st : batched_stages)
    if (st["stage"] != "geometry" && st["stage"] != "head") {
      level_gflop += st["gflop"].get<double>();
      level_ms += st["ms"].get<double>();
    }
  return {{"gflop_per_member_sample", flops / 1e9},
          {"bound_member_samples_per_s", bound},
          {"gflops", gflops},
          {"of_peak", bound > 0 ? member_samples_per_s / bound : 0.0},
          {"of_fma_peak", fma_peak_gflops > 0 ? gflops / fma_peak_gflops : 0.0},
          {"over_batched_encoders", level_ms > 0 ? gflops / (level_gflop / (level_ms / 1e3)) : 0.0}};
}

// The PyTorch DeformerNet of tests/python timed in a child process of this run.
nlohmann::json python_reference(int threads, int members, int repeat) {
  const std::string script = config::source_tree() + "/bench/python_deformernet.py";
  // Its best setting, as ours (runtime.cpp): one BLAS thread under torch's pool, unless set.
  const std::string blas = std::getenv("OPENBLAS_NUM_THREADS") ? "" : "OPENBLAS_NUM_THREADS=1 ";
  const std::string cmd = blas + "/usr/bin/python3 '" + script + "' --threads " +
                          std::to_string(threads) + " --members " + std::to_string(members) +
                          " --repeat " + std::to_string(repeat) + " 2>&1";
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(cmd.c_str(), "r"), pclose);
  if (!pipe) throw tissueguard::Error("bench --compare-python: cannot start /usr/bin/python3");
  std::string text;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, pipe.get())) text += buf;
  const int status = pclose(pipe.release());
  const std::size_t brace = text.rfind('{');
  if (status != 0 || brace == std::string::npos)
    throw tissueguard::Error("bench --compare-python: " + script +
                             " failed (it needs Debian's python3-torch): " + text);
  nlohmann::json j = nlohmann::json::parse(text.substr(brace));
  j["openblas_threads"] = blas.empty() ? std::string(std::getenv("OPENBLAS_NUM_THREADS")) : "1";
  return j;
}

std::string fixed(double v, int decimals) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", decimals, v);
  return b;
}

// The same numbers as the JSON, as Markdown tables for a person.
void print_table(const nlohmann::json& out) {
  std::cout << "threads " << out["threads"] << ", BLAS " << out["blas"].get<std::string>()
            << ", GEMM peak " << fixed(out["gemm_peak_gflops"], 1) << " GFLOP/s (" << out["gemm_n"]
            << "^2 sgemm, same run), multiply-add peak " << fixed(out["fma_peak_gflops"], 1)
            << " GFLOP/s\n\n";
  for (const auto& [name, c] : out["configurations"].items()) {
    std::cout << "## " << name << " (" << c["points"] << " points, " << c["parameters_per_member"]
              << " parameters per member)\n\n| | median [ms] |\n|---|---|\n";
    std::cout << "| one member | " << fixed(c["single_ms"], 2) << " |\n| " << out["members"]
              << " sequential | " << fixed(c["sequential_ms"], 2) << " |\n| " << out["members"]
              << " batched | " << fixed(c["batched_ms"], 2) << " |\n| MC dropout, "
              << out["mc_samples"] << " samples | " << fixed(c["mc_dropout_ms"], 2) << " |\n| "
              << out["members"] << " batched, LibTorch operators | "
              << fixed(c["libtorch_batched_ms"], 2) << " |\n";
    if (c.contains("python")) {
      std::cout << "| PyTorch, one member | " << fixed(c["python"]["single_ms"], 2)
                << " |\n| PyTorch, " << out["members"] << " sequential | "
                << fixed(c["python"]["sequential_ms"], 2) << " |\n";
    }
    if (c.contains("training"))
      std::cout << "| training, " << c["training"]["members"] << " members, batch "
                << c["training"]["batch"] << " | "
                << fixed(c["training"]["member_samples_per_s"], 1) << " member-samples/s |\n"
                << "| training: median step after " << c["training"]["warmup_steps"]
                << " warm-up steps (fastest-slowest) / the warm-up / the whole epoch | "
                << fixed(c["training"]["median_step_ms"], 1) << " ms ("
                << fixed(c["training"]["fastest_step_ms"], 1) << "-"
                << fixed(c["training"]["slowest_step_ms"], 1) << ") / "
                << fixed(c["training"]["warmup_ms"], 1) << " ms / "
                << fixed(c["training"]["epoch_member_samples_per_s"], 1) << " member-samples/s |\n"
                << "| training time: batch assembly / forward / backward / optimiser | "
                << fixed(100 * c["training"]["share"]["batch_assembly"].get<double>(), 1) << " / "
                << fixed(100 * c["training"]["share"]["forward"].get<double>(), 1) << " / "
                << fixed(100 * c["training"]["share"]["backward"].get<double>(), 1) << " / "
                << fixed(100 * c["training"]["share"]["optimizer"].get<double>(), 1) << " % |\n"
                << "| training at the GEMM peak ("
                << fixed(c["training"]["roofline"]["gflop_per_member_sample"], 3)
                << " GFLOP a member-sample) / this run's share of it / of the multiply-add peak | "
                << fixed(c["training"]["roofline"]["bound_member_samples_per_s"], 1)
                << " member-samples/s / "
                << fixed(100 * c["training"]["roofline"]["of_peak"].get<double>(), 1) << " % / "
                << fixed(100 * c["training"]["roofline"]["of_fma_peak"].get<double>(), 1)
                << " % |\n"
                << "| training's GFLOP/s over the " << out["members"]
                << " batched encoders' (the same products without gradients) | "
                << fixed(c["training"]["roofline"]["over_batched_encoders"], 3) << " |\n"
                << "| training, LibTorch operators | "
                << fixed(c["training_libtorch"]["member_samples_per_s"], 1)
                << " member-samples/s |\n";
    std::cout << "\nbatched / sequential " << fixed(c["batched_over_sequential"], 3)
              << ", MC dropout / one member " << fixed(c["mc100_over_single"], 3)
              << ", LibTorch operators / fused " << fixed(c["libtorch_over_fused"], 2);
    if (c.contains("training_fused_over_libtorch"))
      std::cout << ", training fused / LibTorch operators "
                << fixed(c["training_fused_over_libtorch"], 2);
    if (c.contains("python_sequential_over_batched"))
      std::cout << ", PyTorch sequential / ours batched "
                << fixed(c["python_sequential_over_batched"], 2);
    std::cout << "\n\n| stage (" << out["members"]
              << " batched) | GFLOP | ms | GFLOP/s | of peak |\n|---|---|---|---|---|\n";
    const auto& r = c["roofline"]["batched"];
    for (const auto& st : r["stages"])
      std::cout << "| " << st["stage"].get<std::string>() << " | " << fixed(st["gflop"], 4) << " | "
                << fixed(st["ms"], 2) << " | " << fixed(st["gflops"], 1) << " | "
                << fixed(100 * st["of_peak"].get<double>(), 1) << " % |\n";
    std::cout << "| total | " << fixed(r["total"]["gflop"], 4) << " | "
              << fixed(r["total"]["ms"], 2) << " | " << fixed(r["total"]["gflops"], 1) << " | "
              << fixed(100 * r["total"]["of_peak"].get<double>(), 1)
              << " % |\n\nat the GEMM peak: " << fixed(r["total"]["bound_ms"], 2)
              << " ms; of the multiply-add peak: "
              << fixed(100 * r["total"]["of_fma_peak"].get<double>(), 1) << " %\n\n";
  }
  const auto& p = out["peaks"];
  std::cout << "## The host during the run\n\n| peaks measured | GEMM [GFLOP/s] | multiply-add "
               "[GFLOP/s] |\n|---|---|---|\n";
  for (const auto& s : p["samples"])
    std::cout << "| " << s["at"].get<std::string>() << " | " << fixed(s["gemm_gflops"], 1) << " | "
              << fixed(s["fma_gflops"], 1) << " |\n";
  std::cout << "\nspread (max - min) / max: GEMM " << fixed(100 * p["gemm_spread"].get<double>(), 1)
            << " %, multiply-add " << fixed(100 * p["fma_spread"].get<double>(), 1) << " %: "
            << (p["steady"].get<bool>()
                    ? "a steady host"
                    : "an unsteady host (the peaks moved by more than " +
                          fixed(100 * kSteadyPeakSpread, 0) +
                          " %): this run's figures are good only to about that spread; compare "
                          "figures measured side by side in one run")
            << "\n";
}

int run(Args& args) {
  const int members = static_cast<int>(args.get_int("members", 5, {1, 64}));
  const int points_flag = static_cast<int>(args.get_int_opt("points", {16, 16384}).value_or(0));
  const int threads = static_cast<int>(args.get_int("threads", 2, {0, 256}));
  const int repeat = static_cast<int>(args.get_int("repeat", 10, {1, 100000}));
  const int samples = static_cast<int>(args.get_int("samples", 100, {1, 10000}));
  const double rate = args.get_double("rate", 0.5, {0.0, 1.0, false, true});
  const std::string arch_flag = args.get_or("arch", "lite,reference");
  const bool stock_malloc = args.flag("stock-malloc");
  const std::string device = args.get_or("device", "cpu");
  const bool compare_python = args.flag("compare-python");
  const bool table = args.flag("table");
  const int gemm_n = static_cast<int>(args.get_int("gemm", 1024, {64, 8192}));
  const int train_batch = static_cast<int>(args.get_int("train-batch", 8, {1, 4096}));
  // Enough for the warm-up steps and seven timed ones, a tenth held out.
  const int train_samples =
      static_cast<int>(args.get_int("train-samples", 10L * train_batch, {0, 1000000}));
  const int train_members = static_cast<int>(args.get_int("train-members", 2, {1, 64}));
  args.finish();
  // One epoch needs a training and a held-out part.
  if (train_samples != 0 && train_samples < 4)
    throw UsageError("flag --train-samples: " + std::to_string(train_samples) +
                     " (0 turns training off; at least 4)");
  if (const std::string why = policy::device_problem(device); !why.empty())
    throw UsageError("flag --device: " + why);

  policy::configure_runtime({threads, !stock_malloc});
  policy::EnsembleOptions o;
  o.threads = threads;
  o.device = device;
  nlohmann::json out;
  out["threads"] = policy::runtime_threads();
  out["members"] = members;
  out["mc_samples"] = samples;
  out["mc_rate"] = rate;
  out["repeat"] = repeat;
  out["malloc"] = stock_malloc ? "stock" : "tuned (M_MMAP_MAX 0, M_TRIM_THRESHOLD -1)";
  out["blas"] = policy::blas_library();
  out["device"] = device;
  out["gemm_n"] = gemm_n;
  // Before anything runs on torch's pool: its idle workers spin for a while after each
  // parallel region, and would share the cores with these threads.
  const int peak_threads = std::max(1, policy::runtime_threads());
  std::vector<PeakSample> peaks = {measure_peaks("start", peak_threads, gemm_n)};
  // Every rate of the run is judged against the peaks at its start.
  const double fma_peak = peaks.front().fma_gflops, peak = peaks.front().gemm_gflops;
  out["fma_peak_gflops"] = fma_peak;
  out["gemm_peak_gflops"] = peak;
  std::stringstream names(arch_flag);
  for (std::string name; std::getline(names, name, ',');) {
    policy::Architecture a = policy::architecture_by_name(name);
    if (points_flag > 0) a.points = points_flag;
    a.validate();
    // The measured policies must not re-apply the tuned heap when --stock-malloc is asked.
    const NetworkInput in = synthetic_input(a.points, a.current_channels, 7);
    o.batched = true;
    auto single = policy::random_ensemble(a, 1, 2022, o);
    auto batched = policy::random_ensemble(a, members, 2022, o);
    auto mc = policy::random_mc_dropout(a, rate, samples, 2022, o);
    o.fused = false;
    auto libtorch = policy::random_ensemble(a, members, 2022, o);
    o.fused = true;
    o.batched = false;
    auto sequential = policy::random_ensemble(a, members, 2022, o);
    policy::configure_runtime({threads, !stock_malloc});
    const Timing ts = time_policy(*single, in, repeat);
    const Timing tq = time_policy(*sequential, in, repeat);
    const Timing tb = time_policy(*batched, in, repeat);
    const Timing tm = time_policy(*mc, in, repeat);
    // The LibTorch operators the fused kernel replaces on the CPU (and is tested against).
    const Timing tl = time_policy(*libtorch, in, repeat);
    nlohmann::json j;
    j["points"] = a.points;
    j["parameters_per_member"] = policy::parameter_count(a);
    j["single_ms"] = ts.median_ms;
    j["sequential_ms"] = tq.median_ms;
    j["batched_ms"] = tb.median_ms;
    j["mc_dropout_ms"] = tm.median_ms;
    j["batched_over_sequential"] = tb.median_ms / tq.median_ms;
    j["mc100_over_single"] = tm.median_ms / ts.median_ms;
    j["libtorch_batched_ms"] = tl.median_ms;
    j["libtorch_over_fused"] = tl.median_ms / tb.median_ms;
    j["stages"] = {{"single", stages_json(ts)},
                   {"sequential", stages_json(tq)},
                   {"batched", stages_json(tb)},
                   {"mc_dropout", stages_json(tm)},
                   {"libtorch_batched", stages_json(tl)}};
    j["roofline"] = {{"single", roofline_json(a, 1, ts, peak)},
                     {"sequential", roofline_json(a, members, tq, peak)},
                     {"batched", roofline_json(a, members, tb, peak)}};
    // The same rate against the machine's multiply-add peak (of_peak stays the GEMM's).
    for (auto& [kind, r] : j["roofline"].items())
      r["total"]["of_fma_peak"] =
          fma_peak > 0 ? r["total"]["gflops"].get<double>() / fma_peak : 0.0;
    // The Python network has the reference's sizes: compared only where ours has them too.
    if (compare_python && name == "reference" && points_flag == 0) {
      j["python"] = python_reference(policy::runtime_threads(), members, repeat);
      j["python_sequential_over_batched"] =
          j["python"]["sequential_ms"].get<double>() / tb.median_ms;
      j["python_single_over_single"] = j["python"]["single_ms"].get<double>() / ts.median_ms;
    }
    if (train_samples > 0 && device == "cpu") {
      // The same epoch through LibTorch's operators: what the fused kernels buy.
      j["training"] =
          training_throughput(a, train_members, train_samples, train_batch, threads, true);
      j["training"]["roofline"] =
          training_roofline_json(a, j["training"]["member_samples_per_s"].get<double>(), peak,
                                 fma_peak, j["roofline"]["batched"]["stages"]);
      j["training_libtorch"] =
          training_throughput(a, train_members, train_samples, train_batch, threads, false);
      j["training_fused_over_libtorch"] =
          j["training"]["member_samples_per_s"].get<double>() /
          std::max(1e-9, j["training_libtorch"]["member_samples_per_s"].get<double>());
    }
    out["configurations"][name] = j;
    peaks.push_back(measure_peaks("after " + name, peak_threads, gemm_n));
  }
  out["peaks"] = peaks_json(peaks);
  if (table)
    print_table(out);
  else
    std::cout << out.dump(2) << "\n";
  return kExitOk;
}

const Registration reg{
    "bench", "DeformerNet inference timings as JSON",
    "[--members 5] [--points P] [--threads 2] [--arch lite,reference] [--repeat 10]\n"
    "       [--samples 100] [--rate 0.5] [--stock-malloc] [--device cpu]\n"
    "       [--compare-python] [--table] [--gemm 1024] [--train-samples 80] [--train-members 2]\n"
    "       [--train-batch 8]\n\n"
    "  For each configuration (randomly initialised weights, a synthetic slab cloud):\n"
    "  one member, N members one after another, N members batched, MC dropout with K\n"
    "  samples, and N batched through LibTorch's operators instead of the fused CPU\n"
    "  kernel; medians over --repeat runs after 2 warm-up runs [ms], per-stage times\n"
    "  (geometry, encoders, head), and the ratios batched_over_sequential and\n"
    "  mc100_over_single.\n"
    "  --points P       override the configuration's point count (default: its own)\n"
    "  --stock-malloc   keep glibc's heap trimming (to measure what the tuning buys)\n"
    "  Roofline: the FLOPs of each stage counted from the architecture (geometry, each\n"
    "  set-abstraction level of both towers, head), the rate achieved, and its fraction of\n"
    "  an N x N sgemm through the same BLAS measured in this run (--gemm N); beside it the\n"
    "  total against the machine's multiply-add peak (independent vector chains on every\n"
    "  thread: the ceiling of the kernel's own vector loops, which the BLAS need not reach).\n"
    "  --compare-python time the PyTorch DeformerNet (bench/python_deformernet.py, Debian's\n"
    "                   python3-torch) in the same run and give the ratios (reference only)\n"
    "  --train-samples N  training throughput (LibTorch's autograd path, with the fused\n"
    "                   CPU kernels and with LibTorch's operators alone): one epoch of\n"
    "                   --train-members members over N synthetic samples (batch\n"
    "                   --train-batch, default 8 (N defaults to 10 batches), in a\n"
    "                   temporary directory, a tenth held out), member-samples/s of the\n"
    "                   median step after 2 warm-up steps (timed apart, with the whole\n"
    "                   epoch's rate beside); 0: off. Beside the fused rate: its\n"
    "                   roofline, the FLOPs of a member-sample's step counted from the\n"
    "                   architecture (forward, weight and input gradients; no geometry),\n"
    "                   the rate the run's GEMM peak would allow, and the share reached\n"
    "                   of it and of the multiply-add peak, and its GFLOP/s over the\n"
    "                   batched encoders' (the levels of N batched members' inference)\n"
    "  Host: both peaks are measured again after each configuration (\"peaks\": their\n"
    "  samples and spread, (max - min) / max); a spread above " +
        fixed(100 * kSteadyPeakSpread, 0) +
        " % marks the run as taken on\n"
        "  an unsteady host, whose figures are good only to about that spread.\n"
        "  --table          Markdown tables instead of JSON",
    run};

}  // namespace
}  // namespace tissueguard::cli
#endif
