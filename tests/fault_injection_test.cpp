// Injected faults on the simulated backend, through the real binary: each example
// docs/examples/fault_*.yaml injects one fault after a known number of autonomous steps
// (examples_test runs them as shipped; here they run on a random ensemble that never
// converges, and the record is checked line by line). tests/scripts/fault_disk_full.yaml
// is a fixture of this test only.
// The test checks that the very next tick goes to HOLD with the right reason (no further
// command), that the episode record and the summary say so, and that the record stays
// valid JSONL. Disk full is made real with a file-size limit on the process.
#include "reliability_support.h"
#include "tissueguard/io/episode_record.h"

using namespace tg_rel;
using nlohmann::json;

namespace {

EnsembleCleanup cleanup_ensemble;

struct FaultCase {
  std::string script;      ///< docs/examples/<script>
  int injected_at_step;    ///< the script's at_step
  std::string reason;      ///< in the HOLD transition's reason
};

/// Runs one script on a fresh config; returns the record lines.
struct Run {
  Result result;
  std::vector<json> record;
  json summary;
};

Run run_script(const TempDir& d, const std::string& script, int max_steps = 6,
               const std::string& prefix = "") {
  const std::string config = write_config(d, random_ensemble_dir(), max_steps, "  termination_mm: 0\n");
  Run r;
  r.result = run_tg("headless --script " + script + " --out " + (d / "out"),
                    prefix + " TG_CONFIG=" + config);
  INFO(r.result.output);
  if (fs::exists(d / "out/episode.jsonl") && !fs::is_symlink(d / "out/episode.jsonl"))
    r.record = tissueguard::io::read_episode_record(d / "out/episode.jsonl");
  if (fs::exists(d / "out/summary.json")) r.summary = json::parse(read_file(d / "out/summary.json"));
  return r;
}

const json* first_hold(const std::vector<json>& record) {
  for (const auto& l : record)
    if (l.value("kind", "") == "transition" && l.value("to", "") == "HOLD") return &l;
  return nullptr;
}

/// Servo/move commands recorded for steps at or after `step`.
int commands_from(const std::vector<json>& record, int step) {
  int n = 0;
  for (const auto& l : record)
    if (l.value("kind", "") == "step" && l["step"].get<int>() >= step && l.contains("command") &&
        (l["command"]["kind"] == "servo" || l["command"]["kind"] == "move"))
      ++n;
  return n;
}

}  // namespace

TEST_CASE("each injected fault holds the arm at the next tick with its reason on record") {
  const std::vector<FaultCase> faults = {
      {"fault_camera_dropout.yaml", 2, "camera silent"},
      {"fault_camera_freeze.yaml", 2, "camera"},
      {"fault_camera_latency.yaml", 2, "camera stale"},
      {"fault_arm_fault.yaml", 2, "in FAULT"},
      {"fault_arm_disconnect.yaml", 2, "disconnected"},
  };
  for (const auto& f : faults) {
    SUBCASE(f.script.c_str()) {
      TempDir d("fault");
      const Run r = run_script(d, source_dir() + "/docs/examples/" + f.script);
      INFO(r.result.output);
      CHECK(r.result.status == 0);  // the script's own expectations held (final state HOLD, reason)
      REQUIRE(r.record.size() >= 3);
      CHECK(r.record.front()["kind"] == "header");
      // Exactly the steps before the fault were commanded: steps 0 .. k-1.
      CHECK(commands_from(r.record, 0) == f.injected_at_step);
      CHECK(commands_from(r.record, f.injected_at_step) == 0);
      const json* hold = first_hold(r.record);
      REQUIRE(hold != nullptr);
      // Within one step: the HOLD happens while the step count still is the injection step.
      CHECK((*hold)["step"] == f.injected_at_step);
      CHECK((*hold)["from"] == "AUTONOMOUS");
      CHECK((*hold)["event"] == "fault");
      CHECK_MESSAGE((*hold)["reason"].get<std::string>().find(f.reason) != std::string::npos,
                    (*hold)["reason"]);
      // The summary, the surgeon's view of the episode, says the same.
      CHECK(r.summary["final_state"] == "HOLD");
      bool in_summary = false;
      for (const auto& h : r.summary["handover"])
        if (h["to"] == "HOLD" && h["reason"] == (*hold)["reason"]) in_summary = true;
      CHECK(in_summary);
    }
  }
}

TEST_CASE("after a fault clears the surgeon resumes and autonomy carries on") {
  TempDir d("recovery");
  const Run r = run_script(d, source_dir() + "/docs/examples/fault_recovery.yaml", 3);
  INFO(r.result.output);
  CHECK(r.result.status == 0);
  const json* hold = first_hold(r.record);
  REQUIRE(hold != nullptr);
  CHECK((*hold)["step"] == 1);
  // One step before the drop-out and the remaining two of max_steps = 3 after the resume.
  CHECK(commands_from(r.record, 0) == 3);
  bool resumed = false;
  for (const auto& l : r.record)
    if (l.value("kind", "") == "transition" && l["from"] == "HOLD" && l["to"] == "AUTONOMOUS") resumed = true;
  CHECK(resumed);
  CHECK(r.summary["final_state"] == "DONE");
}

TEST_CASE("a full disk under the episode record holds the arm and commands nothing unrecorded") {
  TempDir d("diskfull");
  // Only the record is under test: the frame log (megabytes of frames) goes to /dev/null,
  // which the file-size limit does not apply to.
  fs::create_directories(d.path / "out");
  fs::create_symlink("/dev/null", d.path / "out/frames.bin");
  // A file-size limit makes every write past it fail with EFBIG, as a full disk fails with
  // ENOSPC (SIGXFSZ ignored so that the write returns the error). 24 KiB holds the header and
  // a few step lines of the 3-member ensemble (about 2.5 KiB each) but not six steps.
  const Run r = run_script(d, source_dir() + "/tests/scripts/fault_disk_full.yaml", 40,
                           "trap '' XFSZ; ulimit -f 24;");
  INFO(r.result.output);
  CHECK(r.result.status == 0);
  REQUIRE(!r.record.empty());
  CHECK(r.record.front()["kind"] == "header");
  // Every command is recorded before it is sent: the commands on record are all there were,
  // and the step count in the summary matches them.
  const int recorded = commands_from(r.record, 0);
  CHECK(recorded >= 1);
  CHECK(recorded < 40);
  CHECK(r.summary["steps"] == recorded);
  CHECK(r.summary["final_state"] == "HOLD");
  bool reason = false;
  for (const auto& h : r.summary["handover"])
    if (h["to"] == "HOLD" && h["reason"].get<std::string>().find("episode record failed") != std::string::npos)
      reason = true;
  CHECK(reason);
}

TEST_CASE("an episode record that cannot be created stops the run before anything moves") {
  TempDir d("nodisk");
  fs::create_directories(d.path / "out");
  fs::create_symlink("/dev/full", d.path / "out/episode.jsonl");
  const Run r = run_script(d, source_dir() + "/tests/scripts/fault_disk_full.yaml");
  INFO(r.result.output);
  CHECK(r.result.status == 2);
  CHECK(r.result.output.find("episode.jsonl") != std::string::npos);
  CHECK(r.result.output.find("No space left on device") != std::string::npos);
}
