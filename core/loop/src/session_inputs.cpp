// The surgeon's inputs to a session: the queued keys and script actions, the foot pedals'
// gestures and the operator-present signal, each gated and recorded, applied at the start
// of a tick on the thread that ticks.
#include "session_impl.h"

namespace tissueguard::loop {

using S = SupervisorState;
using E = SupervisorEvent;

// The backend's console (dVRK: the foot-pedal and head-sensor topics), after the scripted
// samples: both go through the same gates.
void Session::Impl::drain_console_inputs(std::deque<PedalSample>& samples,
                                         std::deque<bool>& presence) {
  if (!be.console_inputs) return;
  for (const hw::ConsoleInput& c : be.console_inputs->drain()) {
    using K = hw::ConsoleInput::Kind;
    if (c.kind == K::kOperatorPresent)
      presence.push_back(c.value);
    else if (c.kind == K::kTissueReady || c.kind == K::kVerdict)
      continue;  // a protocol's answers between episodes: nothing to do in one
    else
      samples.push_back(
          {c.kind == K::kAcknowledgePedal ? PedalAction::kAcknowledge : PedalAction::kHandBack,
           c.value, c.stamp_s,
           InputOrigin{c.source.empty() ? "pedal" : c.source, c.topic, c.publisher}});
  }
}

void Session::Impl::apply_presence(const std::deque<bool>& presence) {
  for (bool present : presence) {
    if (operator_present == present) continue;  // every change, not every sample
    operator_present = present;
    const std::string text =
        present ? "operator present at the console"
                : std::string("operator left the console") +
                      (state() == S::kTeleop
                           ? " during TELEOP (the dVRK console decides what its teleoperation does)"
                           : "");
    on_event(text);
    write_record({{"kind", "presence"},
                  {"time_s", now()},
                  {"step", cycle->step()},
                  {"present", present},
                  {"state", to_string(state())}});
    std::lock_guard<std::mutex> lock(mutex);
    snap.operator_present = present;
  }
}

// Pedal samples and the operator-present signal, before the queued inputs.
void Session::Impl::apply_pedals_and_presence() {
  std::deque<PedalSample> samples;
  std::deque<bool> presence;
  {
    std::lock_guard<std::mutex> lock(mutex);
    samples.swap(pedal_samples);
    presence.swap(presence_samples);
  }
  drain_console_inputs(samples, presence);
  apply_presence(presence);
  // A gesture is credited to where its press came from.
  auto fired = [&](const PedalSample& p) {
    const bool ack = p.action == PedalAction::kAcknowledge;
    PedalGesture& g = ack ? acknowledge_pedal : hand_back_pedal;
    if (p.pressed) (ack ? acknowledge_press : hand_back_press) = p.origin;
    if (g.update(p.pressed, p.stamp_s >= 0 ? p.stamp_s : now())) return true;
    if (g.refused()) {
      const char* name = ack ? "acknowledge" : "hand_back";
      on_event(p.origin.source + " " + name + " not counted: " + g.last_refusal());
      record_input(p.origin, name, false, g.last_refusal());
    }
    return false;
  };
  std::vector<QueuedInput> gestures;
  for (const PedalSample& p : samples)
    if (fired(p))
      gestures.push_back(p.action == PedalAction::kAcknowledge
                             ? QueuedInput{Input::kAcknowledge, acknowledge_press}
                             : QueuedInput{Input::kHandBack, hand_back_press});
  if (acknowledge_pedal.poll(now())) gestures.push_back({Input::kAcknowledge, acknowledge_press});
  if (hand_back_pedal.poll(now())) gestures.push_back({Input::kHandBack, hand_back_press});
  for (const QueuedInput& q : gestures) apply_input(q);
}

void Session::Impl::apply_inputs() {
  std::deque<QueuedInput> todo;
  {
    std::lock_guard<std::mutex> lock(mutex);
    todo.swap(inputs);
  }
  for (const QueuedInput& q : todo) apply_input(q);
}

void Session::Impl::apply_hand_back(const QueuedInput& q, const std::string& by) {
  if (state() != S::kTeleop) return;
  if (!q.retry) {
    if (auto why = operator_absent()) {
      on_event("hand_back not counted: " + *why + "; the arm stays with the surgeon");
      record_input(q.origin, "hand_back", false, *why);
      hand_back_pedal.arm(now());  // the surgeon may still hand back
      return;
    }
  }
  if (!cycle->release_teleop()) {
    // The backend is still taking the arm back: retry at the next tick.
    std::lock_guard<std::mutex> lock(mutex);
    inputs.push_back({Input::kHandBack, q.origin, true});
    return;
  }
  if (transition(E::kHandBack, "surgeon handed the arm back to autonomy" + by))
    record_input(q.origin, "hand_back", true, "");
}

// One surgeon input, with where it came from. Every input that hands the arm over (a key, a
// pedal, an acting topic) counts only while the operator is at the console when
// servo.surgeon.presence_required is on.
void Session::Impl::apply_input(const QueuedInput& q) {
  const InputOrigin& from = q.origin;
  const std::string by = from.source == "console" ? "" : " (" + from.source + ")";
  switch (q.input) {
    case Input::kAcknowledge: {
      if (state() != S::kRequested && state() != S::kHold) break;
      if (auto why = operator_absent()) {
        on_event("acknowledge not counted: " + *why + "; the arm stays held");
        record_input(from, "acknowledge", false, *why);
        acknowledge_pedal.arm(now());  // the question is still open
        break;
      }
      if (transition(E::kAcknowledge, "surgeon took over" + by)) {
        record_input(from, "acknowledge", true, "");
        cycle->engage_teleop(&keyboard, opt.keyboard_teleop);
      }
      break;
    }
    case Input::kHandBack:
      apply_hand_back(q, by);
      break;
    case Input::kEstop:
      transition(E::kEstop, "surgeon e-stop");
      break;
    case Input::kResume:
      // Resuming hands the arm to autonomy: gated as a hand-back is. An e-stop never is.
      if (auto why = operator_absent()) {
        on_event("resume not counted: " + *why + "; the arm stays held");
        record_input(from, "resume", false, *why);
        break;
      }
      if (transition(E::kResume, "surgeon resumed autonomy" + by))
        record_input(from, "resume", true, "");
      break;
    case Input::kDelegate:
      if (cycle->delegate_to_simulated_surgeon())
        on_event("the simulated surgeon finishes the task");
      break;
  }
}

}  // namespace tissueguard::loop
