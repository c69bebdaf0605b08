#pragma once
// Test fixture: a real ROS1 graph on loopback. Starts `rosmaster --core` on a free port
// (ROS_MASTER_URI=http://127.0.0.1:<port>, ROS_IP=127.0.0.1, logs under a temp dir) and the
// fake dVRK, each bounded in time; the destructor stops both (SIGTERM, then SIGKILL), and
// PR_SET_PDEATHSIG stops them too when the test process dies on a failure.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace tg_test {

inline int free_loopback_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    throw std::runtime_error("cannot bind a loopback port");
  }
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

inline bool port_open(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<uint16_t>(port));
  const bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  ::close(fd);
  return ok;
}

/// A child process that dies with us; stop() is bounded.
class Child {
 public:
  Child() = default;
  explicit Child(const std::vector<std::string>& argv) {
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      ::setpgid(0, 0);
      std::vector<char*> args;
      for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
      args.push_back(nullptr);
      ::execv(args[0], args.data());
      std::perror(args[0]);
      ::_exit(127);
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  Child(Child&& o) noexcept : pid_(o.pid_) { o.pid_ = -1; }
  Child& operator=(Child&& o) noexcept {
    stop();
    pid_ = o.pid_;
    o.pid_ = -1;
    return *this;
  }
  ~Child() { stop(); }
  bool running() const {
    if (pid_ <= 0) return false;
    return ::waitpid(pid_, nullptr, WNOHANG) == 0;
  }
  void stop() {
    if (pid_ <= 0) return;
    ::kill(-pid_, SIGTERM);
    ::kill(pid_, SIGTERM);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(3);
    while (::waitpid(pid_, nullptr, WNOHANG) == 0) {
      if (std::chrono::steady_clock::now() > deadline) {
        ::kill(-pid_, SIGKILL);
        ::kill(pid_, SIGKILL);
        ::waitpid(pid_, nullptr, 0);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    pid_ = -1;
  }

 private:
  pid_t pid_{-1};
};

/// Polls `ready` every 10 ms for at most `timeout_s`.
inline bool wait_until(const std::function<bool()>& ready, double timeout_s) {
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!ready()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

/// Runs a shell command (bounded by coreutils `timeout`) and returns its stdout.
inline std::string run_capture(const std::string& cmd, int timeout_s, int* status = nullptr) {
  const std::string full = "timeout -k 2 " + std::to_string(timeout_s) + " " + cmd + " 2>&1";
  FILE* p = ::popen(full.c_str(), "r");
  if (p == nullptr) throw std::runtime_error("popen failed: " + cmd);
  std::string out;
  std::array<char, 4096> buf{};
  size_t n = 0;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  const int rc = ::pclose(p);
  if (status != nullptr) *status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  return out;
}

class RosGraph {
 public:
  RosGraph() {
    port_ = free_loopback_port();
    uri_ = "http://127.0.0.1:" + std::to_string(port_);
    char tmpl[] = "/tmp/tg_ros_XXXXXX";
    if (::mkdtemp(tmpl) == nullptr) throw std::runtime_error("mkdtemp failed");
    dir_ = tmpl;
    ::setenv("ROS_MASTER_URI", uri_.c_str(), 1);
    ::setenv("ROS_IP", "127.0.0.1", 1);
    ::unsetenv("ROS_HOSTNAME");
    ::setenv("ROS_HOME", dir_.c_str(), 1);
    ::setenv("ROS_LOG_DIR", dir_.c_str(), 1);
    // rostopic/rosbag find the generated crtk_msgs Python modules here.
    std::string pp = TG_CRTK_PYTHONPATH;
    if (const char* old = std::getenv("PYTHONPATH")) pp += std::string(":") + old;
    ::setenv("PYTHONPATH", pp.c_str(), 1);
    master_ = Child({"/usr/bin/rosmaster", "--core", "-p", std::to_string(port_)});
    if (!wait_until([this] { return port_open(port_); }, 15.0)) {
      throw std::runtime_error("rosmaster did not open port " + std::to_string(port_) +
                               " within 15 s");
    }
  }
  ~RosGraph() {
    fake_.stop();
    master_.stop();
    std::system(("rm -rf '" + dir_ + "'").c_str());
  }

  /// (Re)starts the fake dVRK with these arguments (see fake_dvrk.cpp).
  void start_fake(std::vector<std::string> args) {
    fake_.stop();
    const std::string ready = dir_ + "/fake_ready";
    std::remove(ready.c_str());
    args.insert(args.begin(), TG_FAKE_DVRK);
    args.push_back("--ready-file");
    args.push_back(ready);
    fake_ = Child(args);
    // The fake writes the file once its publishers and subscribers are registered.
    const bool up = wait_until([&] { return ::access(ready.c_str(), F_OK) == 0; }, 15.0);
    if (!up) throw std::runtime_error("fake_dvrk did not come up within 15 s");
  }
  void stop_fake() { fake_.stop(); }

  const std::string& uri() const { return uri_; }
  const std::string& dir() const { return dir_; }

 private:
  int port_{0};
  std::string uri_;
  std::string dir_;
  Child master_;
  Child fake_;
};

/// The one graph of this test process (roscpp initialises once per process).
inline RosGraph& graph() {
  static RosGraph g;
  return g;
}

}  // namespace tg_test
