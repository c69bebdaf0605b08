#include "tissueguard/hw/sim/datagen.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <utility>
#include <vector>

#include "tissueguard/core/error.h"
#include "tissueguard/core/utc_time.h"
#include "tissueguard/io/dataset.h"
#include "tissueguard/io/output.h"

namespace tissueguard::hw::sim {

namespace fs = std::filesystem;

std::size_t DatagenProgress::rejected() const {
  std::size_t n = 0;
  for (const auto& [k, v] : rejects) n += v;
  return n;
}

std::size_t shard_quota(std::size_t count, int shard, int shards) {
  const std::size_t n = static_cast<std::size_t>(shards);
  return count / n + (static_cast<std::size_t>(shard) < count % n ? 1 : 0);
}

namespace {

// Written to a temporary and renamed, so that a crash leaves the old or the new file.
void write_atomically(const fs::path& p, const std::string& text) {
  io::write_file(p.string(), text);
}

// One writer per shard: two runs given the same --shard would both append to it and double
// its records. The lock (flock, freed by the kernel when the process ends, however it ends)
// is held for the whole run; a second writer is refused at once.
class ShardClaim {
 public:
  ShardClaim(const fs::path& shard, const DatagenOptions& opt) {
    const fs::path lock = shard.parent_path() / ("." + shard.filename().string() + ".lock");
    fd_ = ::open(lock.c_str(), O_CREAT | O_RDWR | O_CLOEXEC | O_NOFOLLOW, 0644);
    if (fd_ < 0)
      throw io::OutputError(lock.string() +
                            ": cannot create the shard's lock: " + std::strerror(errno));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd_);
      const std::string which = std::to_string(opt.shard) + "/" + std::to_string(opt.shards);
      throw io::OutputConflict(
          shard.string() + ": is being written by another running datagen (--shard " + which +
          " into the same --out); wait for it, or give each run its own shard");
    }
  }
  ~ShardClaim() { ::close(fd_); }
  ShardClaim(const ShardClaim&) = delete;
  ShardClaim& operator=(const ShardClaim&) = delete;

 private:
  int fd_{-1};
};

struct ProgressFile {
  std::uint64_t next_j{0};
  std::size_t written{0};
  std::size_t partial{0};  ///< samples of group next_j already written (a quota cut it)
  std::map<std::string, std::size_t> rejects;
};

ProgressFile read_progress(const fs::path& p, const DatagenOptions& opt, const hw::Scenario& sc) {
  ProgressFile pf;
  if (!fs::exists(p)) return pf;
  YAML::Node n;
  try {
    n = YAML::LoadFile(p.string());
    if (n["seed"].as<std::uint64_t>() != opt.seed || n["shards"].as<int>() != opt.shards ||
        n["scenario"].as<std::string>() != sc.name ||
        n["points"].as<int>() != opt.generator.points ||
        (n["excursions"] ? n["excursions"].as<int>() : 0) != opt.generator.excursions)
      throw FormatError(p.string() +
                        ": was written by a run with another seed, shard count, "
                        "scenario, point count or pairing; use another --out or the same flags");
    pf.next_j = n["next_group"].as<std::uint64_t>();
    pf.written = n["written"].as<std::size_t>();
    if (n["partial"]) pf.partial = n["partial"].as<std::size_t>();
    if (n["rejects"])
      for (auto it = n["rejects"].begin(); it != n["rejects"].end(); ++it)
        pf.rejects[it->first.as<std::string>()] = it->second.as<std::size_t>();
  } catch (const YAML::Exception& e) {
    throw FormatError(p.string() + ": unreadable progress file: " + e.what());
  }
  return pf;
}

void write_progress(const fs::path& p, const DatagenOptions& opt, const hw::Scenario& sc,
                    const ProgressFile& pf, std::size_t target) {
  YAML::Emitter e;
  e << YAML::BeginMap;
  e << YAML::Key << "scenario" << YAML::Value << sc.name;
  e << YAML::Key << "seed" << YAML::Value << opt.seed;
  e << YAML::Key << "shard" << YAML::Value << opt.shard;
  e << YAML::Key << "shards" << YAML::Value << opt.shards;
  e << YAML::Key << "points" << YAML::Value << opt.generator.points;
  e << YAML::Key << "excursions" << YAML::Value << opt.generator.excursions;
  e << YAML::Key << "target" << YAML::Value << target;
  e << YAML::Key << "written" << YAML::Value << pf.written;
  e << YAML::Key << "next_group" << YAML::Value << pf.next_j;
  e << YAML::Key << "partial" << YAML::Value << pf.partial;
  e << YAML::Key << "rejects" << YAML::Value << YAML::BeginMap;
  for (const auto& [k, v] : pf.rejects) e << YAML::Key << k << YAML::Value << v;
  e << YAML::EndMap;
  e << YAML::Key << "updated" << YAML::Value << utc_now_iso8601();
  e << YAML::EndMap;
  write_atomically(p, std::string(e.c_str()) + "\n");
}

// Whole records in the shards of this run's sharding (what the directory already holds). A
// shard shorter than its header holds none: its writer was stopped (or is) creating it.
std::size_t records_of_sharding(const fs::path& dir, int shards, std::uintmax_t header_bytes) {
  std::size_t n = 0;
  for (int i = 0; i < shards; ++i) {
    const fs::path f = dir / io::shard_file_name(i, shards);
    std::error_code ec;
    if (fs::exists(f) && fs::file_size(f, ec) >= header_bytes && !ec)
      n += io::DatasetReader(f.string(), nullptr).records();
  }
  return n;
}

// How a group's states are paired into samples (dataset.yaml's `pairs`).
YAML::Node pairing_node(const GeneratorOptions& g) {
  YAML::Node n(YAML::NodeType::Map);
  n["excursions"] = g.excursions;
  n["excursion_translation_m"] = g.excursion_translation_m;
  n["excursion_rotation_rad"] = g.excursion_rotation_rad;
  n["backward"] = g.backward_pairs;
  n["zero_target"] = g.zero_pairs;
  return n;
}

// One line that compares, read back as values (the file's text of a number may differ).
std::string pairing_text(int excursions, double translation_m, double rotation_rad, bool backward,
                         bool zero_target) {
  char buf[160];
  std::snprintf(buf, sizeof buf,
                "{excursions: %d, excursion_translation_m: %g, excursion_rotation_rad: %g, "
                "backward: %s, zero_target: %s}",
                excursions, translation_m, rotation_rad, backward ? "true" : "false",
                zero_target ? "true" : "false");
  return buf;
}
std::string pairing_text(const GeneratorOptions& g) {
  return pairing_text(g.excursions, g.excursion_translation_m, g.excursion_rotation_rad,
                      g.backward_pairs, g.zero_pairs);
}
std::string pairing_text(const YAML::Node& n) {
  if (!n || !n.IsMap()) return "(none)";
  try {
    return pairing_text(n["excursions"].as<int>(), n["excursion_translation_m"].as<double>(),
                        n["excursion_rotation_rad"].as<double>(), n["backward"].as<bool>(),
                        n["zero_target"].as<bool>());
  } catch (const YAML::Exception&) {
    return "(unreadable)";
  }
}

// dataset.yaml is the identity every shard of the directory shares: a run that disagrees
// with it (another sharding, seed, point count, or a --count below what the shards already
// hold) is refused, naming the conflict, before anything is written. A run of another
// scenario on its own shard joins the dataset: its id is added to scenario_ids (readers
// refuse records of undeclared ids). Runs of several shards at once take a lock.
void write_identity(const fs::path& dir, const DatagenOptions& opt, const hw::Scenario& sc,
                    int channels) {
  const fs::path path = dir / "dataset.yaml";
  const int lock = ::open((dir / ".dataset.yaml.lock").c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
  if (lock < 0 || ::flock(lock, LOCK_EX) != 0) {
    if (lock >= 0) ::close(lock);
    throw FormatError((dir / ".dataset.yaml.lock").string() + ": cannot lock the dataset identity");
  }
  struct Unlock {
    int fd;
    ~Unlock() { ::close(fd); }
  } unlock{lock};
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    char suffix[32];
    std::snprintf(suffix, sizeof suffix, "-of-%04d.tgds", opt.shards);
    if (e.path().extension() == ".tgds" && name.find(suffix) == std::string::npos)
      throw ConfigError(e.path().string() +
                        ": the directory holds a shard of another sharding; --shard " +
                        std::to_string(opt.shard) + "/" + std::to_string(opt.shards) +
                        " cannot join it (use another --out)");
  }
  const std::size_t held =
      records_of_sharding(dir, opt.shards, io::shard_bytes(opt.generator.points, channels, 0));
  if (held > opt.count)
    throw ConfigError(dir.string() + ": holds " + std::to_string(held) +
                      " samples already, more than --count " + std::to_string(opt.count) +
                      "; use the dataset's count or another --out");
  if (fs::exists(path)) {
    YAML::Node y;
    try {
      y = YAML::LoadFile(path.string());
    } catch (const YAML::Exception& e) {
      throw FormatError(path.string() + ": unreadable dataset identity: " + e.what());
    }
    auto field = [&](const char* key) -> std::string {
      return y.IsMap() && y[key] && y[key].IsScalar() ? y[key].Scalar() : std::string("(none)");
    };
    const std::vector<std::pair<const char*, std::string>> same = {
        {"format", "tgds-1"},
        {"seed", std::to_string(opt.seed)},
        {"shards", std::to_string(opt.shards)},
        {"points", std::to_string(opt.generator.points)},
        {"channels", std::to_string(channels)},
        {"record_every", std::to_string(opt.generator.record_every)}};
    for (const auto& [key, want] : same)
      if (field(key) != want)
        throw ConfigError(path.string() + ": the dataset was made with " + key + " " + field(key) +
                          ", this run has " + want + " (--shard " + std::to_string(opt.shard) +
                          "/" + std::to_string(opt.shards) +
                          "); use another --out or the dataset's flags");
    // Clouds made another way (an earlier generator without `input:`, another channel size)
    // would mix two input paths in one dataset.
    const YAML::Node& yc = y;
    const YAML::Node input = yc["input"];
    const std::string have_k = input && input.IsMap() && input["manipulation_neighbours"] &&
                                       input["manipulation_neighbours"].IsScalar()
                                   ? input["manipulation_neighbours"].Scalar()
                                   : std::string("(none)");
    const std::string want_k = std::to_string(opt.generator.input.manipulation_neighbours);
    if (have_k != want_k)
      throw ConfigError(path.string() + ": the dataset's clouds were made with " +
                        (have_k == "(none)" ? std::string("an earlier input path (no input:)")
                                            : "input.manipulation_neighbours " + have_k) +
                        ", this run makes the loop's with manipulation_neighbours " + want_k +
                        " (--shard " + std::to_string(opt.shard) + "/" +
                        std::to_string(opt.shards) + "); use another --out or the same config");
    bool changed = false;
    if (field("count") != std::to_string(opt.count)) {
      y["count"] = opt.count;  // a resumed run with a larger --count: the identity says so
      changed = true;
    }
    bool known = field("scenario_id") == std::to_string(sc.id);
    if (y["scenario_ids"] && y["scenario_ids"].IsSequence())
      for (const auto& n : y["scenario_ids"])
        known = known || (n.IsScalar() && n.Scalar() == std::to_string(sc.id));
    // The pairing is the dataset's (`pairs`) unless a scenario joined with its own, which
    // scenario_pairs then records under its id: one family may hold pure turns, another
    // the default excursions, and the record says which.
    const std::string id = std::to_string(sc.id);
    const YAML::Node& cy = y;  // lookups through a const node add no keys
    const YAML::Node own =
        cy["scenario_pairs"] && cy["scenario_pairs"][id] ? cy["scenario_pairs"][id] : cy["pairs"];
    const std::string want_pairs = pairing_text(opt.generator);
    const std::string have_pairs = pairing_text(own);
    if (known && have_pairs != "(none)" && have_pairs != want_pairs)
      throw ConfigError(path.string() + ": scenario " + sc.name + " was made with the pairing " +
                        have_pairs + ", this run has " + want_pairs + " (--shard " +
                        std::to_string(opt.shard) + "/" + std::to_string(opt.shards) +
                        "); use another --out or the dataset's flags");
    if (!known) {
      if (!y["scenario_ids"]) y["scenario_ids"] = YAML::Node(YAML::NodeType::Sequence);
      y["scenario_ids"].push_back(sc.id);
      y["scenarios"].push_back(sc.name);
      y["scenario_ids"].SetStyle(YAML::EmitterStyle::Flow);
      if (pairing_text(cy["pairs"]) != want_pairs)
        y["scenario_pairs"][id] = pairing_node(opt.generator);
      changed = true;
    }
    if (changed) {
      y["updated"] = utc_now_iso8601();
      YAML::Emitter e;
      e << y;
      write_atomically(path, std::string(e.c_str()) + "\n");
    }
    return;
  }
  YAML::Emitter e;
  e << YAML::BeginMap;
  e << YAML::Key << "format" << YAML::Value << "tgds-1";
  e << YAML::Key << "scenario" << YAML::Value << opt.scenario_arg;
  e << YAML::Key << "scenario_file" << YAML::Value << sc.source_file;
  e << YAML::Key << "scenarios" << YAML::Value << YAML::Flow << YAML::BeginSeq << sc.name
    << YAML::EndSeq;
  e << YAML::Key << "scenario_id" << YAML::Value << sc.id;
  e << YAML::Key << "seed" << YAML::Value << opt.seed;
  e << YAML::Key << "count" << YAML::Value << opt.count;
  e << YAML::Key << "shards" << YAML::Value << opt.shards;
  e << YAML::Key << "points" << YAML::Value << opt.generator.points;
  e << YAML::Key << "channels" << YAML::Value << channels;
  e << YAML::Key << "record_every" << YAML::Value << opt.generator.record_every;
  e << YAML::Key << "groups_per_instance" << YAML::Value << opt.generator.groups_per_instance;
  e << YAML::Key << "pairs" << YAML::Value << pairing_node(opt.generator);
  // How the clouds were made: as the loop makes its input (hw/sim sample_frame).
  e << YAML::Key << "input" << YAML::Value << YAML::BeginMap << YAML::Key << "sampling"
    << YAML::Value << "servo loop: filter_frame, farthest_points from point 0" << YAML::Key
    << "manipulation_neighbours" << YAML::Value << opt.generator.input.manipulation_neighbours
    << YAML::EndMap;
  e << YAML::Key << "units" << YAML::Value
    << "positions and translations in metres; rotation matrices";
  e << YAML::Key << "generator" << YAML::Value << "tissueguard 0.1.0 datagen";
  e << YAML::Key << "created" << YAML::Value << utc_now_iso8601();
  e << YAML::EndMap;
  write_atomically(dir / "dataset.yaml", std::string(e.c_str()) + "\n");
}

}  // namespace

DatagenProgress run_datagen(const hw::Scenario& sc, const hw::SimSettings& sim,
                            const DatagenOptions& opt,
                            const std::function<void(const DatagenProgress&)>& on_progress) {
  if (opt.shards < 1 || opt.shard < 0 || opt.shard >= opt.shards)
    throw ConfigError("datagen: shard " + std::to_string(opt.shard) + "/" +
                      std::to_string(opt.shards) + " is not in 0.." +
                      std::to_string(opt.shards - 1));
  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t c0 = std::clock();
  const fs::path dir(opt.out_dir);
  fs::create_directories(dir);
  SampleGenerator gen(sc, sim, opt.generator);
  const int P = opt.generator.points, C = gen.channels();
  const fs::path shard = dir / io::shard_file_name(opt.shard, opt.shards);
  const fs::path progress_path = dir / (shard.stem().string() + ".progress.yaml");
  const ShardClaim claim(shard, opt);
  write_identity(dir, opt, sc, C);  // checks an existing identity; refuses a conflicting run

  ProgressFile pf = read_progress(progress_path, opt, sc);
  // Records after the last complete group (a run killed mid-group) are cut away, so the
  // resumed shard is byte-identical to an uninterrupted one.
  const std::uintmax_t committed = io::shard_bytes(P, C, pf.written);
  if (fs::exists(shard) && fs::file_size(shard) > committed) {
    std::cerr << "warning: " << shard.string() << ": " << fs::file_size(shard) - committed
              << " bytes after sample " << pf.written
              << " (an interrupted run's unfinished group) are cut and written again\n";
    fs::resize_file(shard, committed);
  }
  std::error_code no_size;
  const std::uintmax_t size = fs::exists(shard) ? fs::file_size(shard, no_size) : 0;
  std::optional<io::DatasetWriter> writer(std::in_place, shard.string(), P, C);
  if (writer->count() < pf.written) {
    // The shard lost samples its progress file counts (a write the disk never kept, a
    // torn header): which group the last whole sample ends is not recorded, so the shard is
    // made again from its start, which gives the same bytes as an uninterrupted run.
    std::cerr << "warning: " << shard.string() << ": holds " << writer->count()
              << " whole samples but its progress file says " << pf.written << "; the shard's "
              << (no_size ? 0 : size) << " bytes are dropped and it is generated again from its "
              << "start\n";
    writer.reset();
    fs::remove(shard);
    fs::remove(progress_path);
    pf = ProgressFile{};
    writer.emplace(shard.string(), P, C);
  }

  DatagenProgress pr;
  pr.target = shard_quota(opt.count, opt.shard, opt.shards);
  pr.written = pr.resumed_from = writer->count();
  pr.rejects = pf.rejects;
  pr.groups = pf.next_j;
  std::vector<io::Sample> samples;
  std::string reason;
  while (pr.written < pr.target) {
    const std::uint64_t g =
        static_cast<std::uint64_t>(opt.shard) + pf.next_j * static_cast<std::uint64_t>(opt.shards);
    GroupStats st;
    const bool ok = gen.group(opt.seed, g, samples, reason, &st);
    pr.fem_s += st.fem_s;
    pr.render_s += st.render_s;
    pr.sample_s += st.sample_s;
    pr.fem_steps += st.fem_steps;
    bool whole = true;
    if (ok) {
      // A resumed run skips what an earlier run with a smaller --count already wrote of
      // this group; a group cut by the quota stays current, so a later, larger --count
      // continues it: any sequence of runs gives the same file as one run.
      for (std::size_t k = pf.partial; k < samples.size(); ++k) {
        if (pr.written >= pr.target) {
          whole = false;
          pf.partial = k;
          break;
        }
        writer->write(samples[k]);
        ++pr.written;
        ++pr.written_this_run;
      }
    } else {
      ++pf.rejects[reason];
      pr.rejects = pf.rejects;
    }
    if (whole) {
      pf.partial = 0;
      ++pf.next_j;
    }
    pr.groups = pf.next_j;
    writer->flush();
    pf.written = pr.written;
    write_progress(progress_path, opt, sc, pf, pr.target);
    pr.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    pr.cpu_s = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
    if (on_progress) on_progress(pr);
    if (pf.next_j > 1000 + 100 * pr.target)
      throw HardwareError("datagen: " + std::to_string(pr.rejected()) +
                          " groups rejected; the scenario does not produce valid samples");
  }
  pr.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  pr.cpu_s = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  return pr;
}

}  // namespace tissueguard::hw::sim
