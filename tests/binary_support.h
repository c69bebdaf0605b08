#pragma once
// Shared by the tests that run the real binary: the source tree, the binary (TG_BIN),
// temporary directories, whole-file reads and writes, and the one runner of a command line
// (run_shell; run_tg for the binary) with its exit status and output.
#include <doctest/doctest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace tg_test_support {

namespace fs = std::filesystem;

inline std::string source_dir() {
  const char* env = std::getenv("TG_SOURCE_DIR");
  return env ? env : TG_SOURCE_DIR;
}

inline std::string binary() {
  const char* bin = std::getenv("TG_BIN");
  REQUIRE_MESSAGE(bin != nullptr, "TG_BIN must name the tissueguard binary");
  return bin;
}

/// A directory under /tmp removed at scope exit.
struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& tag) {
    std::string tmpl = (fs::temp_directory_path() / ("tg-" + tag + "-XXXXXX")).string();
    REQUIRE(mkdtemp(tmpl.data()) != nullptr);
    path = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string str() const { return path.string(); }
  std::string operator/(const std::string& name) const { return (path / name).string(); }
};

inline void write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  REQUIRE_MESSAGE(out.good(), path);
  out << text;
}

inline std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Result {
  int status{-1};      ///< exit status, or 128 + signal
  std::string output;  ///< what the command line wrote to its stdout
};

/// Runs a shell command line (the tests' one runner: tmux, a background run, the binary);
/// its stdout is captured as it is, binary bytes included.
inline Result run_shell(const std::string& cmd) {
  FILE* p = popen(cmd.c_str(), "r");
  REQUIRE(p != nullptr);
  Result r;
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.output.append(buf.data(), n);
  const int rc = pclose(p);
  r.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : 128 + WTERMSIG(rc);
  return r;
}

/// Runs `tissueguard ARGS` through the shell (ARGS may hold redirections or a prefix such as
/// `ulimit -f N;` via `prefix`); `redirect` ends the command line (stderr into the captured
/// output by default).
inline Result run_tg(const std::string& args, const std::string& prefix = "",
                     const std::string& redirect = "2>&1") {
  return run_shell(prefix + " " + binary() + " " + args + " " + redirect);
}

}  // namespace tg_test_support
