// The saturation watchdog (lbrtrack.control.runtime.watchdog, the Python reference): per
// commanding cycle, after the command went out, trips on one joint's command limited for
// saturation_time s in a row (each joint its own run: bit i of `saturated` is joint i), on
// A1's link tracking error beyond error_bound (or not finite), or on a latched controller
// fault; it stays tripped. Same arithmetic, same order.
#pragma once

#include "lbrtrack/vocabulary.hpp"  // WatchdogReason (src/lbrtrack/core/vocabulary.py)

namespace lbrtrack {

// The joints the watchdog keeps a saturation run of (WATCHED_JOINTS).
constexpr int kWatchedJoints = 7;

struct WatchdogConfig {
  double saturation_time = 0.05, error_bound = 0.2;
  bool trip_on_fault = true, enabled = true;
};

struct WatchdogState {
  long saturated_cycles = 0, run = 0, longest_run = 0, trips = 0;
  long runs[kWatchedJoints] = {0, 0, 0, 0, 0, 0, 0};
  double t_runs[kWatchedJoints] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
  double t_run = 0.0, t_trip = 0.0, value = 0.0;
  int joint = -1, longest_joint = -1;
  int reason = kWdNone;
  void reset() { *this = WatchdogState(); }
};

inline int watch(const WatchdogConfig& c, WatchdogState& s, double t, int saturated,
                 double error, int fault) {
  if (saturated) s.saturated_cycles += 1;
  long run = 0;
  double t_run = t;
  int joint = -1;
  for (int i = 0; i < kWatchedJoints; ++i) {
    if ((saturated >> i) & 1) {
      long n = s.runs[i];
      if (n == 0) s.t_runs[i] = t;
      n += 1;
      s.runs[i] = n;
      if (n > run) {
        run = n;
        t_run = s.t_runs[i];
        joint = i;
      }
      if (n > s.longest_run) {
        s.longest_run = n;
        s.longest_joint = i;
      }
    } else {
      s.runs[i] = 0;
    }
  }
  s.run = run;
  s.t_run = t_run;
  s.joint = joint;
  if (s.reason || !c.enabled) return s.reason;
  int reason = kWdNone;
  double value = 0.0;
  if (fault && c.trip_on_fault) {
    reason = kWdFault;
    value = double(fault);
  } else if (!(-c.error_bound <= error && error <= c.error_bound)) {
    reason = kWdTrackingError;
    value = error;
  } else if (run && t - t_run >= c.saturation_time) {
    reason = kWdSaturation;
    value = t - t_run;
  }
  if (reason) {
    s.reason = reason;
    s.trips += 1;
    s.t_trip = t;
    s.value = value;
  }
  return s.reason;
}

}  // namespace lbrtrack
