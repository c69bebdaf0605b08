#pragma once
// The session's clock, and how a world that runs only when asked (the simulator and the
// replay in fast mode) advances. A robot's world runs on its own: advance() and settle() do
// nothing there.
namespace tissueguard::hw {

class WorldClock {
 public:
  virtual ~WorldClock() = default;
  /// The session clock [s]: every stamp the backend gives is on it.
  virtual double now_s() const = 0;
  /// Runs the world for dt_s [s] (fast mode; real-time simulation: one control period).
  virtual void advance(double dt_s) { (void)dt_s; }
  /// Fast mode, after a command: runs the world until the tissue rests, at most max_s [s].
  /// Returns false when it did not come to rest.
  virtual bool settle(double max_s) {
    (void)max_s;
    return true;
  }
};

}  // namespace tissueguard::hw
