// Every bad input the real binary can be handed stops it with exit status 2 and a message
// that names the file (and line, key or member) and the problem; nothing is commanded and no
// episode record claims steps that never happened. Table-driven: each row writes its files
// into a fresh temporary directory, runs one command there and checks status and message.
#include <fcntl.h>
#include <sys/file.h>

#include <cstring>
#include <functional>
#include <limits>
#include <map>
#include <tuple>
#include <utility>
#include <vector>

#include "reliability_support.h"
#include "tissueguard/cloud/cloud_file.h"
#include "tissueguard/io/dataset.h"

using namespace tg_rel;

namespace {

EnsembleCleanup cleanup_ensemble;

struct Case {
  std::string name;
  std::map<std::string, std::string> files;  ///< relative path -> content ("@CONFIG" = good config)
  std::function<void(const TempDir&)> prepare;  ///< extra set-up (copies, binary files)
  std::string args;                             ///< after `tissueguard`; {D} = the temp dir
  int status{2};
  std::vector<std::string> message;  ///< every one must appear in the output
};

std::string expand(std::string s, const TempDir& d) {
  for (std::size_t at; (at = s.find("{D}")) != std::string::npos;) s.replace(at, 3, d.str());
  return s;
}

/// A copy of the random ensemble in D/ens that a case may then break.
void copy_ensemble(const TempDir& d) {
  fs::copy(random_ensemble_dir(), d / "ens", fs::copy_options::recursive);
}

std::string good_config(const TempDir& d) {
  return "backend: sim\nscenario: " + source_dir() +
         "/config/scenarios/default.yaml\nservo:\n  max_steps: 2\npolicy:\n  ensemble_dir: " +
         (d / "ens") + "\n  threads: 1\n";
}

/// An ASCII PCD header for n points (width x height).
std::string pcd_header(int width, int height, const std::string& data = "ascii") {
  return "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " +
         std::to_string(width) + "\nHEIGHT " + std::to_string(height) +
         "\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(width * height) + "\nDATA " + data +
         "\n";
}

/// n points of a 5 x 5 cm patch at z = 2 cm, one per line.
std::string pcd_points(int n) {
  std::ostringstream s;
  for (int i = 0; i < n; ++i) s << 0.001 * (i % 50) << " " << 0.001 * (i / 50) << " 0.02\n";
  return s.str();
}

/// D/data: a 256-point dataset of 3 samples whose record 1 has float `index` of its payload
/// set to `value`, with a valid CRC (the writer itself refuses such values).
constexpr std::size_t kDatasetPoints = 256;
constexpr std::size_t kDatasetTranslation =
    7 * kDatasetPoints + 3;  // after current (4P), goal (3P), grasp
void bad_dataset(const TempDir& d, std::size_t index, float value) {
  namespace io = tissueguard::io;
  const int p = static_cast<int>(kDatasetPoints);
  const std::string path = d / "data/shard-0000-of-0001.tgds";
  fs::create_directories(d / "data");
  {
    io::DatasetWriter w(path, p, 4);
    for (int k = 0; k < 3; ++k) {
      io::Sample s;
      s.seed = static_cast<std::uint64_t>(k);
      s.current = Eigen::MatrixXf::Zero(4, p);
      s.current.topRows(3) = Eigen::MatrixXf::Random(3, p) * 0.05f;
      s.goal = s.current.topRows(3).array() + 0.01f;
      s.grasp_m = {Eigen::Vector3f(0.01f, 0.0f, 0.02f)};
      s.translation_m = {Eigen::Vector3f(0.01f, 0.0f, 0.0f)};
      s.rotation = {Eigen::Matrix3f::Identity()};
      w.write(s);
    }
  }
  const std::size_t body = 8 + 4 + 4 * (7 * kDatasetPoints + 15) + 4;
  std::fstream f(path, std::ios::binary | std::ios::in | std::ios::out);
  const auto at = static_cast<std::streamoff>(16 + (4 + body) + 4);  // record 1's body
  std::vector<unsigned char> b(body);
  f.seekg(at);
  f.read(reinterpret_cast<char*>(b.data()), static_cast<std::streamsize>(body));
  std::memcpy(b.data() + 12 + 4 * index, &value, 4);
  const std::uint32_t crc = io::record_crc32(b.data(), body - 4);
  std::memcpy(b.data() + body - 4, &crc, 4);
  f.seekp(at);
  f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(body));
}

const std::string kSnap =
    "snapshot --current {D}/current.pcd --goal {D}/goal.pcd --out {D}/out.png --config "
    "{D}/config.yaml";

std::vector<Case> cases() {
  std::vector<Case> c;
  // --- configuration -------------------------------------------------------------------
  c.push_back(
      {"config with a YAML syntax error names the file and line",
       {{"config.yaml", "servo:\n  max_steps: [1, 2\n"}, {"s.yaml", "config: config.yaml\n"}},
       nullptr,
       "headless --script {D}/s.yaml --out {D}/out",
       2,
       {"config.yaml:", "YAML syntax error"}});
  c.push_back({"config with an unknown key names it with its path",
               {{"config.yaml", "servo:\n  max_stepz: 3\n"}, {"s.yaml", "config: config.yaml\n"}},
               nullptr,
               "headless --script {D}/s.yaml --out {D}/out",
               2,
               {"config.yaml:2", "servo.max_stepz"}});
  c.push_back(
      {"config with a wrong type names the key",
       {{"config.yaml", "servo:\n  max_steps: many\n"}, {"s.yaml", "config: config.yaml\n"}},
       nullptr,
       "headless --script {D}/s.yaml --out {D}/out",
       2,
       {"config.yaml:2", "servo.max_steps"}});
  c.push_back({"config with a step gain of zero names the key",
               {{"config.yaml", "servo:\n  step_gain: 0\n"}, {"s.yaml", "config: config.yaml\n"}},
               nullptr,
               "headless --script {D}/s.yaml --out {D}/out",
               2,
               {"config.yaml:2", "servo.step_gain"}});
  c.push_back({"config with no input draws names the key",
               {{"config.yaml", "servo:\n  cloud:\n    input_draws: 0\n"},
                {"s.yaml", "config: config.yaml\n"}},
               nullptr,
               "headless --script {D}/s.yaml --out {D}/out",
               2,
               {"config.yaml:3", "servo.cloud.input_draws"}});
  c.push_back(
      {"config with an out-of-range value names the key and the range",
       {{"config.yaml", "servo:\n  max_frame_age_s: -1\n"}, {"s.yaml", "config: config.yaml\n"}},
       nullptr,
       "headless --script {D}/s.yaml --out {D}/out",
       2,
       {"config.yaml:2", "servo.max_frame_age_s"}});
  c.push_back(
      {"config with a NaN value is refused",
       {{"config.yaml", "servo:\n  max_frame_age_s: .nan\n"}, {"s.yaml", "config: config.yaml\n"}},
       nullptr,
       "headless --script {D}/s.yaml --out {D}/out",
       2,
       {"config.yaml:2", "servo.max_frame_age_s"}});
  c.push_back({"a missing config file is named",
               {{"s.yaml", "config: nowhere.yaml\n"}},
               nullptr,
               "headless --script {D}/s.yaml --out {D}/out",
               2,
               {"nowhere.yaml"}});
  c.push_back({"the console refuses a bad config before it touches the terminal",
               {{"config.yaml", "console:\n  refresh_hz: fast\n"}},
               nullptr,
               "console --config {D}/config.yaml",
               2,
               {"config.yaml:2", "console.refresh_hz"}});
  c.push_back({"the console names a missing config file",
               {},
               nullptr,
               "console --config {D}/absent.yaml",
               2,
               {"absent.yaml"}});
  // --- scenario ------------------------------------------------------------------------
  c.push_back({"a scenario with an unknown key names it",
               {{"sc.yaml", "name: x\ntissue:\n  shape: box\n  lenght_m: 0.1\n"},
                {"config.yaml", "@CONFIG"},
                {"s.yaml", "config: config.yaml\nscenario: sc.yaml\n"}},
               copy_ensemble,
               "headless --script {D}/s.yaml --out {D}/out",
               2,
               {"sc.yaml:4", "tissue.lenght_m"}});
  c.push_back({"a scenario with an unknown shape lists the allowed ones",
               {{"sc.yaml", "name: x\ntissue:\n  shape: banana\n"},
                {"config.yaml", "@CONFIG"},
                {"s.yaml", "config: config.yaml\nscenario: sc.yaml\n"}},
               copy_ensemble,
               "headless --script {D}/s.yaml --out {D}/out",
               2,
               {"sc.yaml:3", "tissue.shape", "box"}});
  c.push_back({"a scenario with a reversed range is refused",
               {{"sc.yaml", "name: x\ntissue:\n  length_m: [0.2, 0.1]\n"},
                {"config.yaml", "@CONFIG"},
                {"s.yaml", "config: config.yaml\nscenario: sc.yaml\n"}},
               copy_ensemble,
               "headless --script {D}/s.yaml --out {D}/out",
               2,
               {"sc.yaml:3", "tissue.length_m"}});
  c.push_back(
      {"a missing scenario file is named",
       {{"config.yaml", "@CONFIG"}, {"s.yaml", "config: config.yaml\nscenario: gone.yaml\n"}},
       copy_ensemble,
       "headless --script {D}/s.yaml --out {D}/out",
       2,
       {"gone.yaml"}});
  // --- headless script -----------------------------------------------------------------
  c.push_back({"a missing headless script is named",
               {},
               nullptr,
               "headless --script {D}/none.yaml --out {D}/out",
               2,
               {"none.yaml"}});
  c.push_back({"a headless script with a syntax error names file and line",
               {{"s.yaml", "events:\n  - {at_step: 1, action: fault\n"}},
               nullptr,
               "headless --script {D}/s.yaml --out {D}/out",
               2,
               {"s.yaml:", "YAML syntax error"}});
  c.push_back({"a headless script with an unknown key names it",
               {{"s.yaml", "max_tick: 3\n"}},
               nullptr,
               "headless --script {D}/s.yaml --out {D}/out",
               2,
               {"s.yaml:1", "max_tick"}});
  c.push_back({"a headless event with an unknown action lists the actions",
               {{"s.yaml", "events:\n  - {at_step: 1, action: dance}\n"}},
               nullptr,
               "headless --script {D}/s.yaml --out {D}/out",
               2,
               {"s.yaml:2", "action", "acknowledge"}});
  c.push_back({"a headless event without a time is refused",
               {{"s.yaml", "events:\n  - {action: estop}\n"}},
               nullptr,
               "headless --script {D}/s.yaml --out {D}/out",
               2,
               {"s.yaml:2", "at_step"}});
  c.push_back(
      {"a headless event with a negative value is refused",
       {{"s.yaml", "events:\n  - {at_step: 1, action: fault, fault: arm_fault, value: -3}\n"}},
       nullptr,
       "headless --script {D}/s.yaml --out {D}/out",
       2,
       {"s.yaml:2", "value"}});
  c.push_back({"a headless event with an unknown fault name is refused before anything moves",
               {{"s.yaml", "events:\n  - {at_step: 1, action: fault, fault: gremlins}\n"}},
               nullptr,
               "headless --script {D}/s.yaml --out {D}/out",
               2,
               {"s.yaml:2", "gremlins", "camera_dropout"}});
  // --- model files ---------------------------------------------------------------------
  c.push_back(
      {"a missing ensemble directory says how to make one",
       {{"config.yaml",
         "scenario: " + source_dir() +
             "/config/scenarios/default.yaml\npolicy:\n  ensemble_dir: /nonexistent/ensemble\n"},
        {"s.yaml", "config: config.yaml\n"}},
       nullptr,
       "headless --script {D}/s.yaml --out {D}/out",
       2,
       {"/nonexistent/ensemble", "policy.ensemble_dir"}});
  c.push_back({"a truncated member file is named",
               {{"config.yaml", "@CONFIG"}, {"s.yaml", "config: config.yaml\n"}},
               [](const TempDir& d) {
                 copy_ensemble(d);
                 const std::string b = read_file(d / "ens/member-1.tgm");
                 write_file(d / "ens/member-1.tgm", b.substr(0, b.size() / 3));
               },
               "headless --script {D}/s.yaml --out {D}/out",
               2,
               {"member-1.tgm", "truncated"}});
  c.push_back({"a missing member file is named",
               {{"config.yaml", "@CONFIG"}, {"s.yaml", "config: config.yaml\n"}},
               [](const TempDir& d) {
                 copy_ensemble(d);
                 fs::remove(d / "ens/member-2.tgm");
               },
               "headless --script {D}/s.yaml --out {D}/out",
               2,
               {"member-2.tgm", "not found"}});
  c.push_back({"a manifest that lies about a member's checksum is caught",
               {{"config.yaml", "@CONFIG"}, {"s.yaml", "config: config.yaml\n"}},
               [](const TempDir& d) {
                 copy_ensemble(d);
                 fs::copy_file(d / "ens/member-1.tgm", d / "ens/member-0.tgm",
                               fs::copy_options::overwrite_existing);
               },
               "headless --script {D}/s.yaml --out {D}/out",
               2,
               {"member-0.tgm", "CRC"}});
  c.push_back({"a manifest with another point count than its members is caught",
               {{"config.yaml", "@CONFIG"}, {"s.yaml", "config: config.yaml\n"}},
               [](const TempDir& d) {
                 copy_ensemble(d);
                 std::string y = read_file(d / "ens/manifest.yaml");
                 const auto at = y.find("points: 256");
                 REQUIRE(at != std::string::npos);
                 y.replace(at, 11, "points: 512");
                 write_file(d / "ens/manifest.yaml", y);
               },
               "headless --script {D}/s.yaml --out {D}/out",
               2,
               {"member-0.tgm", "disagrees with the manifest", "points 512"}});
  c.push_back({"a manifest that is not YAML is named",
               {{"config.yaml", "@CONFIG"}, {"s.yaml", "config: config.yaml\n"}},
               [](const TempDir& d) {
                 copy_ensemble(d);
                 write_file(d / "ens/manifest.yaml", "members: [\n");
               },
               "headless --script {D}/s.yaml --out {D}/out",
               2,
               {"manifest.yaml"}});
  // --- cloud files (snapshot reads PCD/PLY) ---------------------------------------------
  c.push_back({"an empty PCD file is named",
               {{"config.yaml", "{}\n"},
                {"current.pcd", ""},
                {"goal.pcd", pcd_header(100, 1) + pcd_points(100)}},
               nullptr,
               kSnap,
               2,
               {"current.pcd"}});
  c.push_back({"a PCD whose data stops before POINTS is named as truncated",
               {{"config.yaml", "{}\n"},
                {"current.pcd", pcd_header(100, 1) + pcd_points(100)},
                {"goal.pcd", pcd_header(100, 1) + pcd_points(40)}},
               nullptr,
               kSnap,
               2,
               {"goal.pcd"}});
  c.push_back({"a binary PCD cut in the middle of its data is named",
               {{"config.yaml", "{}\n"}, {"goal.pcd", pcd_header(100, 1) + pcd_points(100)}},
               [](const TempDir& d) {
                 Eigen::Matrix3Xf p = Eigen::Matrix3Xf::Random(3, 500) * 0.05f;
                 tissueguard::cloud::save_cloud_file(d / "current.pcd", p);
                 const std::string b = read_file(d / "current.pcd");
                 write_file(d / "current.pcd", b.substr(0, b.size() - 3000));
               },
               kSnap,
               2,
               {"current.pcd"}});
  c.push_back({"a PCD with a wrong header is named",
               {{"config.yaml", "{}\n"},
                {"goal.pcd", pcd_header(100, 1) + pcd_points(100)},
                {"current.pcd",
                 "VERSION 0.7\nFIELDS x y\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\n"
                 "HEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n"}},
               nullptr,
               kSnap,
               2,
               {"current.pcd"}});
  c.push_back({"a PCD without x, y, z fields is named",
               {{"config.yaml", "{}\n"},
                {"goal.pcd", pcd_header(100, 1) + pcd_points(100)},
                {"current.pcd",
                 "VERSION 0.7\nFIELDS a b c\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\n"
                 "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n"}},
               nullptr,
               kSnap,
               2,
               {"current.pcd"}});
  c.push_back({"a PLY cut short is named",
               {{"config.yaml", "{}\n"}, {"goal.pcd", pcd_header(100, 1) + pcd_points(100)}},
               [](const TempDir& d) {
                 Eigen::Matrix3Xf p = Eigen::Matrix3Xf::Random(3, 500) * 0.05f;
                 tissueguard::cloud::save_cloud_file(d / "current.ply", p);
                 const std::string b = read_file(d / "current.ply");
                 write_file(d / "current.ply", b.substr(0, b.size() - 3000));
               },
               "snapshot --current {D}/current.ply --goal {D}/goal.pcd --out {D}/out.png --config "
               "{D}/config.yaml",
               2,
               {"current.ply"}});
  c.push_back({"a PLY with a broken header is named",
               {{"config.yaml", "{}\n"},
                {"goal.pcd", pcd_header(100, 1) + pcd_points(100)},
                {"current.ply",
                 "ply\nformat ascii 1.0\nelement vertex three\nproperty float x\nend_header\n1\n"}},
               nullptr,
               "snapshot --current {D}/current.ply --goal {D}/goal.pcd --out {D}/out.png --config "
               "{D}/config.yaml",
               2,
               {"current.ply"}});
  c.push_back({"a cloud file that does not exist is named",
               {{"config.yaml", "{}\n"}, {"goal.pcd", pcd_header(100, 1) + pcd_points(100)}},
               nullptr,
               kSnap,
               2,
               {"current.pcd"}});
  // --- numeric flags: overflow, out of range, a device this build has not --------------
  // Each is refused by the shared argument parser before anything runs, naming the flag.
  const std::string train = "train --data {D}/data --out {D}/ens-new ";
  for (const auto& [args, flag] : std::vector<std::pair<std::string, std::string>>{
           {train + "--lr -1", "--lr"},
           {train + "--lr 1e308", "--lr"},
           {train + "--lr nan", "--lr"},
           {train + "--epochs 99999999999999999999", "--epochs"},
           {train + "--seed 12345678901234567890123", "--seed"},
           {train + "--device cuda", "--device"},
           {train + "--device tpu", "--device"},
           {train + "--width 0", "--width"},
           {train + "--points 8", "--points"},
           {train + "--points 17", "--points"},
           {"bench --rate 1.5", "--rate"},
           {"bench --points 1000000000", "--points"},
           {"bench --threads -1", "--threads"},
           {"bench --members 0", "--members"},
           {"bench --train-samples 2", "--train-samples"},
           {"bench --train-batch 0", "--train-batch"},
           {"validate --data {D}/data --ensemble {D}/ens --threads 99999999999", "--threads"},
           {"validate --data {D}/data --ensemble {D}/ens --test --spread {D}/s.csv "
            "--error-threshold 0",
            "--error-threshold"},
           {"eval --suite {D}/suite.yaml --out {D}/run --workers -3", "--workers"},
           {"calibrate --trials {D} --out {D}/t.yaml --alpha 2", "--alpha"},
           {"calibrate --trials {D} --out {D}/t.yaml --budget -0.5", "--budget"},
           {"datagen --scenario default --out {D}/data --count 99999999999999999999", "--count"},
           {"datagen --scenario default --out {D}/data --count 5 --seed 12345678901234567890123",
            "--seed"},
           {"datagen --scenario default --out {D}/data --count 5 --shard 0/99999999999", "--shard"},
           {"metrics --tp 99999999999999999999 --fp 1 --fn 1 --tn 1", "--tp"},
           {"metrics --tp 1 --fp 4294967296 --fn 1 --tn 1", "--fp"},
           {"console --seed -1", "--seed"},
           {"console --position-threshold 1e400", "--position-threshold"},
           {"soak --out {D}/soak --tick-bound 0", "--tick-bound"},
           {"soak --out {D}/soak --first-seed -4", "--first-seed"},
           {"snapshot --current a.pcd --goal b.pcd --out x.png --width 99999999999999999999",
            "--width"},
       })
    c.push_back({"a numeric flag out of range is refused naming it: " + args,
                 {},
                 nullptr,
                 args,
                 2,
                 {flag}});
  // --- outputs: never over an earlier result or an input -------------------------------
  c.push_back(
      {"headless --out naming an existing file is refused",
       {{"s.yaml", "config: config.yaml\n"}, {"config.yaml", "@CONFIG"}, {"out", "a file\n"}},
       copy_ensemble,
       "headless --script {D}/s.yaml --out {D}/out",
       2,
       {"{D}/out", "names a file"}});
  c.push_back({"headless --out into an earlier run directory is refused",
               {{"s.yaml", "config: config.yaml\n"},
                {"config.yaml", "@CONFIG"},
                {"out/episode.jsonl", "{}\n"}},
               copy_ensemble,
               "headless --script {D}/s.yaml --out {D}/out",
               2,
               {"{D}/out", "not empty"}});
  c.push_back({"a replay whose source lies in the --out directory is refused",
               {{"s.yaml", "config: config.yaml\nbackend: replay\nreplay: {D}/out/episode.jsonl\n"},
                {"config.yaml", "@CONFIG"},
                {"out/episode.jsonl", "{}\n"}},
               copy_ensemble,
               "headless --script {D}/s.yaml --out {D}/out",
               2,
               {"input", "episode.jsonl"}});
  c.push_back({"a headless script that is a directory is named",
               {},
               nullptr,
               "headless --script {D} --out {D}/out",
               2,
               {"{D}: is a directory"}});
  c.push_back({"snapshot --out equal to --current is refused",
               {{"config.yaml", "{}\n"},
                {"current.pcd", pcd_header(100, 1) + pcd_points(100)},
                {"goal.pcd", pcd_header(100, 1) + pcd_points(100)}},
               nullptr,
               "snapshot --current {D}/current.pcd --goal {D}/goal.pcd --out {D}/./current.pcd "
               "--config {D}/config.yaml",
               2,
               {"current.pcd", "input"}});
  c.push_back({"snapshot on a full disk fails naming the file",
               {{"config.yaml", "{}\n"},
                {"current.pcd", pcd_header(100, 1) + pcd_points(100)},
                {"goal.pcd", pcd_header(100, 1) + pcd_points(100)}},
               nullptr,
               "snapshot --current {D}/current.pcd --goal {D}/goal.pcd --out /dev/full --config "
               "{D}/config.yaml",
               1,
               {"/dev/full", "No space left on device"}});
  c.push_back({"train --out over an existing ensemble is refused",
               {},
               copy_ensemble,
               "train --data {D}/data --out {D}/ens --members 1",
               2,
               {"{D}/ens", "not empty"}});
  c.push_back({"train --out over its own dataset is refused",
               {},
               copy_ensemble,
               "train --data {D}/ens --out {D}/ens --force",
               2,
               {"{D}/ens", "dataset"}});
  c.push_back({"train --out into a non-empty directory is refused without --force",
               {{"ens2/member-4.tgm", "old"}},
               nullptr,
               "train --data {D}/data --out {D}/ens2 --members 1",
               2,
               {"{D}/ens2", "not empty"}});
  c.push_back({"train --plot of a file that is no training history names the file and line",
               {{"h.csv", "epoch,loss\n1,2\n"}},
               nullptr,
               "train --plot {D}/h.csv --out {D}/curves.png",
               2,
               {"{D}/h.csv:1", "not a training history"}});
  c.push_back({"train --plot with a label too few is refused before anything is read",
               {},
               nullptr,
               "train --plot {D}/a.csv,{D}/b.csv --labels one --out {D}/curves.png",
               2,
               {"--labels", "1 labels for 2 histories"}});
  c.push_back(
      {"a trial row without its kind (ensemble or MC dropout) names the file and the trial",
       {{"run/trials.jsonl",
         "{\"group\":\"calibration-in\",\"calibration\":true,\"scenario\":\"s.yaml\",\"seed\":1,"
         "\"alone_success\":true}\n"},
        {"run/summary.json", "{}\n"}},
       nullptr,
       "calibrate --trials {D}/run --out {D}/t.yaml",
       2,
       {"{D}/run/trials.jsonl", "trial 1", "kind"}});
  c.push_back({"eval --rescore into its own run is refused",
               {{"run/summary.json", "{}\n"}, {"t.yaml", "{}\n"}},
               nullptr,
               "eval --rescore {D}/run --thresholds {D}/t.yaml --out {D}/run",
               2,
               {"input"}});
  c.push_back({"eval --rescore over an earlier run is refused",
               {{"run/summary.json", "{}\n"}, {"t.yaml", "{}\n"}, {"old/summary.json", "{}\n"}},
               nullptr,
               "eval --rescore {D}/run --thresholds {D}/t.yaml --out {D}/old",
               2,
               {"{D}/old", "not empty"}});
  c.push_back({"eval --soak over an earlier run is refused",
               {{"old/soak.json", "{}\n"}},
               nullptr,
               "eval --soak 1 --out {D}/old",
               2,
               {"{D}/old", "not empty"}});
  c.push_back({"soak over an earlier run is refused",
               {{"old/soak.json", "{}\n"}},
               nullptr,
               "soak --episodes 1 --out {D}/old",
               2,
               {"{D}/old", "not empty"}});
  // --- outputs: names from data, files replaced, directories in use ---------------------
  for (const std::string& name :
       {std::string("../escape"), std::string("a/b"), std::string("..")}) {
    c.push_back(
        {"a suite group named '" + name + "' (out of --out) is refused naming the field",
         {{"suite.yaml", "name: a\ngroups:\n  - {name: '" + name +
                             "', scenario: " TG_SOURCE_DIR "/config/scenarios/default.yaml}\n"}},
         nullptr,
         "eval --suite {D}/suite.yaml --out {D}/run",
         2,
         {"suite.yaml:3", "groups[0].name", "trial directories"}});
  }
  c.push_back(
      {"two suite groups of one name are refused naming the second",
       {{"suite.yaml", "name: a\ngroups:\n  - {name: g, scenario: " TG_SOURCE_DIR
                       "/config/scenarios/default.yaml}\n  - {name: g, scenario: " TG_SOURCE_DIR
                       "/config/scenarios/default.yaml}\n"}},
       nullptr,
       "eval --suite {D}/suite.yaml --out {D}/run",
       2,
       {"suite.yaml:4", "groups[1].name", "'g' is the name of an earlier group"}});
  c.push_back({"a suite group named like an MC-dropout run's directory is refused",
               {{"suite.yaml", "name: a\ngroups:\n  - {name: mc25_g, scenario: " TG_SOURCE_DIR
                               "/config/scenarios/default.yaml}\n"}},
               nullptr,
               "eval --suite {D}/suite.yaml --out {D}/run",
               2,
               {"suite.yaml:3", "groups[0].name", "MC-dropout"}});
  c.push_back(
      {"an mc_groups entry that is no group is refused naming it",
       {{"suite.yaml", "name: a\nmc_groups: [h]\ngroups:\n  - {name: g, scenario: " TG_SOURCE_DIR
                       "/config/scenarios/default.yaml}\n"}},
       nullptr,
       "eval --suite {D}/suite.yaml --out {D}/run",
       2,
       {"suite.yaml:2", "mc_groups", "no group named 'h'"}});
  c.push_back({"calibrate --out over an existing file is refused without --force",
               {{"run/trials.jsonl", ""}, {"run/summary.json", "{}\n"}, {"t.yaml", "kept\n"}},
               nullptr,
               "calibrate --trials {D}/run --out {D}/t.yaml",
               2,
               {"{D}/t.yaml", "exists", "--force"}});
  c.push_back({"snapshot --out over an existing picture is refused without --force",
               {{"config.yaml", "{}\n"},
                {"current.pcd", pcd_header(100, 1) + pcd_points(100)},
                {"goal.pcd", pcd_header(100, 1) + pcd_points(100)},
                {"out.png", "an earlier figure"}},
               nullptr,
               kSnap,
               2,
               {"{D}/out.png", "exists", "--force"}});
  c.push_back({"snapshot --force replaces an existing picture",
               {{"config.yaml", "{}\n"},
                {"current.pcd", pcd_header(100, 1) + pcd_points(100)},
                {"goal.pcd", pcd_header(100, 1) + pcd_points(100)},
                {"out.png", "an earlier figure"}},
               nullptr,
               kSnap + " --force",
               0,
               {}});
  c.push_back({"an --out directory another run holds is refused as in use",
               {},
               [](const TempDir& d) {
                 // The other run: a process holding the claim on the (empty) directory. The
                 // descriptor stays open for this test process's life, as the other run's would.
                 fs::create_directories(d / "out");
                 const int fd = ::open((d / "out").c_str(), O_RDONLY | O_DIRECTORY);
                 REQUIRE(fd >= 0);
                 REQUIRE(::flock(fd, LOCK_EX) == 0);
               },
               "soak --episodes 1 --out {D}/out",
               2,
               {"{D}/out", "in use"}});
  // --- strict YAML: duplicate keys, a second document, an empty file --------------------
  c.push_back({"a config with a key given twice names both lines",
               {{"config.yaml", "servo:\n  max_steps: 3\n  max_steps: 4\n"},
                {"s.yaml", "config: config.yaml\n"}},
               nullptr,
               "headless --script {D}/s.yaml --out {D}/out",
               2,
               {"config.yaml:3", "servo.max_steps: duplicate key (first given at line 2)"}});
  c.push_back({"a headless script with a second document is refused",
               {{"s.yaml", "max_ticks: 5\n---\nmax_ticks: 9\n"}},
               nullptr,
               "headless --script {D}/s.yaml --out {D}/out",
               2,
               {"s.yaml:", "second YAML document"}});
  c.push_back({"an empty headless script is refused",
               {{"s.yaml", ""}},
               nullptr,
               "headless --script {D}/s.yaml --out {D}/out",
               2,
               {"s.yaml", "empty"}});
  c.push_back({"a scenario with a key given twice is refused",
               {{"sc.yaml", "name: x\nname: y\n"},
                {"config.yaml", "@CONFIG"},
                {"s.yaml", "config: config.yaml\nscenario: sc.yaml\n"}},
               copy_ensemble,
               "headless --script {D}/s.yaml --out {D}/out",
               2,
               {"sc.yaml:2", "name: duplicate key"}});
  c.push_back({"a suite with a key given twice is refused",
               {{"suite.yaml", "name: a\nname: b\n"}},
               nullptr,
               "eval --suite {D}/suite.yaml --out {D}/run",
               2,
               {"suite.yaml:2", "duplicate key"}});
  c.push_back({"a suite target for a group it does not have is refused",
               {{"suite.yaml", "name: a\ngroups:\n  - {name: g, scenario: " TG_SOURCE_DIR
                               "/config/scenarios/default.yaml}\n"
                               "targets: {alone_group: h, alone_success: 0.85}\n"}},
               nullptr,
               "eval --suite {D}/suite.yaml --out {D}/run",
               2,
               {"suite.yaml", "alone_group", "no group named h"}});
  c.push_back({"an empty thresholds file is refused",
               {{"th.yaml", "\n"},
                {"config.yaml", "servo:\n  meta_policy:\n    thresholds_file: {D}/th.yaml\n"},
                {"s.yaml", "config: config.yaml\n"}},
               nullptr,
               "headless --script {D}/s.yaml --out {D}/out",
               2,
               {"th.yaml", "empty"}});
  // --- datasets: values no CRC catches --------------------------------------------------
  for (const auto& [what, index, value] : std::vector<std::tuple<std::string, std::size_t, float>>{
           {"a NaN cloud point", 7, std::numeric_limits<float>::quiet_NaN()},
           {"a translation of 3e38 m", kDatasetTranslation, 3e38f},
       }) {
    auto make = [index = index, value = value](const TempDir& d) { bad_dataset(d, index, value); };
    c.push_back({"train refuses a dataset with " + what,
                 {},
                 make,
                 "train --data {D}/data --out {D}/ens-new --quiet",
                 2,
                 {"shard-0000-of-0001.tgds: record 1"}});
    c.push_back({"validate refuses a dataset with " + what,
                 {},
                 [make](const TempDir& d) {
                   make(d);
                   copy_ensemble(d);
                 },
                 "validate --data {D}/data --ensemble {D}/ens --dry-run",
                 2,
                 {"shard-0000-of-0001.tgds: record 1"}});
  }
  // An organised cloud with NaN holes (what depth sensors and PCL's sample files hold) is
  // valid input: the holes are dropped and the rest is drawn.
  c.push_back({"an organised cloud with NaN holes is read and drawn",
               {{"config.yaml", "{}\n"},
                {"goal.pcd", pcd_header(100, 1) + pcd_points(100)},
                {"current.pcd", pcd_header(10, 10) +
                                    [] {
                                      std::string s;
                                      for (int i = 0; i < 100; ++i)
                                        s += i % 7 == 0
                                                 ? "nan nan nan\n"
                                                 : std::to_string(0.001 * (i % 10)) + " " +
                                                       std::to_string(0.001 * (i / 10)) + " 0.02\n";
                                      return s;
                                    }()}},
               nullptr,
               kSnap,
               0,
               {}});
  return c;
}

}  // namespace

TEST_CASE("every bad input exits with status 2 and a message naming the file and the problem") {
  for (const Case& k : cases()) {
    SUBCASE(k.name.c_str()) {
      TempDir d("bad");
      for (const auto& [name, text] : k.files) {
        fs::create_directories((d.path / name).parent_path());
        write_file(d / name, text == "@CONFIG" ? good_config(d) : expand(text, d));
      }
      if (k.prepare) k.prepare(d);
      const Result r = run_tg(expand(k.args, d) + " </dev/null");
      INFO("case: " << k.name);
      INFO("output: " << r.output);
      CHECK(r.status == k.status);
      for (const auto& m : k.message)
        CHECK_MESSAGE(r.output.find(expand(m, d)) != std::string::npos, m);
      if (k.status == 2) {
        CHECK(r.output.find("tissueguard") != std::string::npos);  // says who is complaining
        // Nothing was commanded: no episode record with a step in it.
        const std::string rec = d / "out/episode.jsonl";
        if (fs::exists(rec)) CHECK(read_file(rec).find("\"kind\":\"step\"") == std::string::npos);
      }
    }
  }
}

TEST_CASE("train --force with a bad --data leaves the ensemble it would replace as it was") {
  TempDir d("force");
  copy_ensemble(d);
  write_file(d / "ens/README", "kept\n");
  std::map<std::string, std::string> before;
  for (const auto& e : fs::recursive_directory_iterator(d / "ens"))
    if (e.is_regular_file()) before[e.path().string()] = read_file(e.path().string());
  REQUIRE(before.size() > 2);
  const Result r = run_tg("train --data " + (d / "typo") + " --out " + (d / "ens") +
                          " --force --members 1 --quiet </dev/null");
  INFO("output: " << r.output);
  CHECK(r.status == 2);
  CHECK(r.output.find(d / "typo") != std::string::npos);
  std::map<std::string, std::string> after;
  for (const auto& e : fs::recursive_directory_iterator(d / "ens"))
    if (e.is_regular_file()) after[e.path().string()] = read_file(e.path().string());
  CHECK(after == before);
  // Nothing of the attempt is left beside it.
  for (const auto& e : fs::directory_iterator(d.path))
    CHECK_MESSAGE(e.path().filename().string().find("ens.new") == std::string::npos, e.path());
}

TEST_CASE("train --force replaces the ensemble whole: no old member is left, other files stay") {
  TempDir d("force-ok");
  copy_ensemble(d);  // three members
  write_file(d / "ens/README", "kept\n");
  bad_dataset(d, 7, 0.0f);  // a harmless value: a valid three-sample dataset
  const Result r = run_tg("train --data " + (d / "data") + " --out " + (d / "ens") +
                          " --force --members 1 --epochs 1 --points " +
                          std::to_string(kDatasetPoints) + " --quiet </dev/null");
  INFO("output: " << r.output);
  REQUIRE(r.status == 0);
  CHECK(fs::exists(d / "ens/member-0.tgm"));
  CHECK_FALSE(fs::exists(d / "ens/member-1.tgm"));
  CHECK_FALSE(fs::exists(d / "ens/member-2.tgm"));
  CHECK(read_file(d / "ens/manifest.yaml").find("member-1") == std::string::npos);
  CHECK(read_file(d / "ens/README") == "kept\n");
  for (const auto& e : fs::directory_iterator(d.path))
    CHECK_MESSAGE(e.path().filename().string().find("ens.new") == std::string::npos, e.path());
}

namespace {

/// `tissueguard ARGS` with stdout sent to `stdout_to` (a redirection) and stderr captured.
Result run_stdout_to(const std::string& args, const std::string& stdout_to) {
  return run_tg(args + " </dev/null", "", "2>&1 " + stdout_to);
}

}  // namespace

TEST_CASE("a result that cannot be written to stdout fails the command, naming stdout") {
  TempDir d("stdout");
  write_file(d / "config.yaml", "{}\n");
  write_file(d / "current.pcd", pcd_header(100, 1) + pcd_points(100));
  write_file(d / "goal.pcd", pcd_header(100, 1) + pcd_points(100));
  int k = 0;
  for (const std::string& args : std::vector<std::string>{
           "--help", "metrics --help", "train --help", "metrics --tp 1 --fp 2 --fn 3 --tn 4",
           "snapshot --current {D}/current.pcd --goal {D}/goal.pcd --out {D}/out{K}.png --config "
           "{D}/config.yaml",
           "soak --episodes 1 --max-steps 1 --quiet --out {D}/soak{K}"})
    for (const std::string& to : {std::string(">/dev/full"), std::string(">&-")}) {
      std::string a = expand(args, d);
      for (std::size_t at; (at = a.find("{K}")) != std::string::npos;)
        a.replace(at, 3, std::to_string(k));
      ++k;
      const Result r = run_stdout_to(a, to);
      INFO("command: " << a << " " << to);
      INFO("output: " << r.output);
      CHECK(r.status == 1);
      CHECK(r.output.find("standard output") != std::string::npos);
      CHECK(r.output.find(to == ">&-" ? "Bad file descriptor" : "No space left") !=
            std::string::npos);
    }
  // The same commands with stdout open succeed: the check fails only what was lost.
  CHECK(run_stdout_to("metrics --tp 1 --fp 2 --fn 3 --tn 4", ">/dev/null").status == 0);
  CHECK(run_stdout_to("--help", ">/dev/null").status == 0);
}
