// The output rule (io/output.h): names from data stay inside the output directory, a
// directory is claimed by one process at a time, an existing file is replaced only when asked,
// and a temporary is never a link planted at its name.
#include "tissueguard/io/output.h"

#include <doctest/doctest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace tissueguard;

namespace {

struct Dir {
  fs::path path;
  explicit Dir(const std::string& tag) {
    std::string t = (fs::temp_directory_path() / ("tg-output-" + tag + "-XXXXXX")).string();
    REQUIRE(::mkdtemp(t.data()) != nullptr);
    path = t;
  }
  ~Dir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string operator/(const std::string& n) const { return (path / n).string(); }
};

std::string read(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

std::string conflict_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const io::OutputConflict& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("a name from data that would leave the output directory is named unsafe") {
  for (const std::string& bad : std::vector<std::string>{
           "", ".", "..", "../escape", "a/b", "/abs", "a\\b", std::string("a\0b", 3), "tab\there",
           "line\n", std::string(io::kMaxNameBytes + 1, 'x')}) {
    INFO("name: " << bad);
    CHECK_FALSE(io::unsafe_name_problem(bad).empty());
  }
  for (const std::string& good :
       std::vector<std::string>{"in-distribution", "calibration_in", "ood grasp (10 mm)", ".hidden",
                                "a..b", std::string(io::kMaxNameBytes, 'x')}) {
    INFO("name: " << good);
    CHECK(io::unsafe_name_problem(good).empty());
  }
}

TEST_CASE("an existing output file is replaced only when asked, and devices always") {
  Dir d("file");
  const std::string f = d / "thresholds.yaml";
  CHECK(conflict_of([&] { io::check_output_file(f, "--out"); }).empty());  // absent: fine
  { std::ofstream(f) << "kept\n"; }
  const std::string why = conflict_of([&] { io::check_output_file(f, "--out"); });
  CHECK(why.find(f) != std::string::npos);
  CHECK(why.find("--force") != std::string::npos);
  CHECK(read(f) == "kept\n");
  CHECK(conflict_of([&] { io::check_output_file(f, "--out", {}, true); }).empty());
  CHECK(conflict_of([&] { io::check_output_file("/dev/null", "--out"); }).empty());
  CHECK(conflict_of([&] { io::check_output_file("/dev/full", "--out"); }).empty());
}

TEST_CASE("an output directory another process has claimed is refused as in use") {
  Dir d("claim");
  const std::string out = d / "run";
  int ready[2], release[2];
  REQUIRE(::pipe(ready) == 0);
  REQUIRE(::pipe(release) == 0);
  const pid_t child = ::fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    char c = 0;
    try {
      io::claim_output_dir(out, "--out");
      c = 1;
    } catch (...) {
    }
    (void)!::write(ready[1], &c, 1);
    (void)!::read(release[0], &c, 1);  // holds the claim until the parent has tried
    ::_exit(0);
  }
  char c = 0;
  REQUIRE(::read(ready[0], &c, 1) == 1);
  REQUIRE(c == 1);
  // The directory is still empty: only the claim tells a second run it is taken.
  const std::string why = conflict_of([&] { io::claim_output_dir(out, "--out"); });
  CHECK(why.find(out) != std::string::npos);
  CHECK(why.find("in use") != std::string::npos);
  (void)!::write(release[1], &c, 1);
  int status = 0;
  ::waitpid(child, &status, 0);
  // Once that process has ended, the (still empty) directory can be claimed.
  CHECK(conflict_of([&] { io::claim_output_dir(out, "--out"); }).empty());
  // A second claim in one process is no other run's: the directory is merely checked.
  CHECK(conflict_of([&] { io::claim_output_dir(out, "--out"); }).empty());
  { std::ofstream(d / "run/trials.jsonl") << "{}\n"; }
  CHECK(conflict_of([&] { io::claim_output_dir(out, "--out"); }).find("not empty") !=
        std::string::npos);
  for (int fd : {ready[0], ready[1], release[0], release[1]}) ::close(fd);
}

TEST_CASE("a link planted where the temporary would go is not followed") {
  Dir d("link");
  const std::string target = d / "victim.txt";
  { std::ofstream(target) << "victim\n"; }
  // The names a temporary had (".NAME.tmp-PID") and variations a guesser might plant.
  for (const std::string& planted : std::vector<std::string>{
           ".out.txt.tmp-" + std::to_string(::getpid()), ".out.txt.tmp", "out.txt.tmp"})
    fs::create_symlink(target, d / planted);
  io::write_file(d / "out.txt", "result\n");
  CHECK(read(d / "out.txt") == "result\n");
  CHECK(read(target) == "victim\n");
  CHECK(fs::is_symlink(d / ("out.txt.tmp")));
  // No temporary is left beside the file.
  int files = 0;
  for (const auto& e : fs::directory_iterator(d.path)) files += e.is_symlink() ? 0 : 1;
  CHECK(files == 2);  // victim.txt, out.txt
}

TEST_CASE("a replaced file keeps its mode; a new one gets 0644") {
  Dir d("mode");
  io::write_file(d / "new.txt", "x");
  CHECK((fs::status(d / "new.txt").permissions() & fs::perms::all) ==
        (fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read |
         fs::perms::others_read));
  { std::ofstream(d / "old.txt") << "old"; }
  fs::permissions(d / "old.txt", fs::perms::owner_read | fs::perms::owner_write);
  io::write_file(d / "old.txt", "new");
  CHECK(read(d / "old.txt") == "new");
  CHECK((fs::status(d / "old.txt").permissions() & fs::perms::all) ==
        (fs::perms::owner_read | fs::perms::owner_write));
}
