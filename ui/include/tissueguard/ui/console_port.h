#pragma once
// What the console needs from a running session: a consistent snapshot to draw and the
// surgeon's commands. The real Session is adapted with SessionPort<Session>; tests drive
// the console with their own ConsolePort.
#include <Eigen/Core>
#include <string>

#include "tissueguard/loop/session.h"

namespace tissueguard::ui {

class ConsolePort {
 public:
  virtual ~ConsolePort() = default;
  virtual loop::SessionSnapshot snapshot() const = 0;  ///< cheap, never blocks on the policy
  virtual void acknowledge() = 0;
  virtual void hand_back() = 0;
  virtual void estop() = 0;
  virtual void resume() = 0;
  virtual void set_paused(bool paused) = 0;
  /// While held, autonomy commands nothing: the screen cannot show the state (too small,
  /// or a question covers it).
  virtual void set_screen_hold(bool held) = 0;
  virtual void jog(const Eigen::Vector3d& dpos_m, const Eigen::Vector3d& drot_rad) = 0;
  virtual void delegate_to_simulated_surgeon() = 0;
  virtual void stop() = 0;
  virtual std::string write_state_json(const std::string& path) const = 0;
};

/// Forwards every call to a session object with the same member functions.
template <class SessionLike>
class SessionPort final : public ConsolePort {
 public:
  explicit SessionPort(SessionLike& s) : s_(s) {}
  loop::SessionSnapshot snapshot() const override { return s_.snapshot(); }
  void acknowledge() override { s_.acknowledge(); }
  void hand_back() override { s_.hand_back(); }
  void estop() override { s_.estop(); }
  void resume() override { s_.resume(); }
  void set_paused(bool p) override { s_.set_paused(p); }
  void set_screen_hold(bool h) override { s_.set_screen_hold(h); }
  void jog(const Eigen::Vector3d& dp, const Eigen::Vector3d& dr) override { s_.jog(dp, dr); }
  void delegate_to_simulated_surgeon() override { s_.delegate_to_simulated_surgeon(); }
  void stop() override { s_.stop(); }
  std::string write_state_json(const std::string& path) const override {
    return s_.write_state_json(path);
  }

 private:
  SessionLike& s_;
};

}  // namespace tissueguard::ui
