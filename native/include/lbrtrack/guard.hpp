// The command guard (lbrtrack.fri.guard): the last check between a controller and the robot.
// Torque mode: non-finite -> 0, clamp to +-max_torque, slew-limit from the previous guarded
// torque (anchors stay near the last command sent: a reported torque is believed only as far
// as the measured torque moved the same way, plus max_anchor_mismatch, within the slew of the
// elapsed time); the joint position sent with it stays within max_position_offset of the
// measured one. Position mode: at most max_joint_velocity * dt per cycle from the previous
// command. MeasurementCheck: the plausibility of each measured sample against the last
// accepted one (lbrtrack.fri.guard.MeasurementCheck, the same arithmetic).
#pragma once

#include <cmath>

#include "lbrtrack/codec.hpp"

namespace lbrtrack {

struct GuardLimits {
  double max_torque[kJoints];
  double max_torque_rate[kJoints];
  double max_position_offset[kJoints];
  double max_joint_velocity[kJoints];
  double max_anchor_mismatch[kJoints];
  double max_measured_velocity[kJoints];
  double max_measured_acceleration[kJoints];
  double max_measured_torque[kJoints];
  double max_measured_torque_rate[kJoints];
  double measured_position_noise[kJoints];
  double measured_torque_noise[kJoints];
};

struct GuardCounts {
  long non_finite = 0, torque_clamped = 0, rate_limited = 0, offset_clamped = 0,
       step_limited = 0;
};

struct Guard {
  GuardLimits lim{};
  double tau_prev[kJoints] = {};
  double tau_out[kJoints] = {};  // the last guarded torque: the anchors' centre
  double q_prev[kJoints] = {};
  bool q_anchored = false;
  GuardCounts n;

  double tau_J_sent[kJoints] = {};  // the measured torque when the last command was sent
  bool has_sent = false;

  // Restart the rate limiter after a gap near the last command sent (0 before any): the
  // report `tau` (or nullptr) moves it only within the measured torque's change since that
  // command (`measured`, or nullptr) widened by max_anchor_mismatch and within the slew of
  // `since_s` (< 0: nothing sent); then the torque limit.
  void anchor_torque(const double* tau, double since_s, const double* measured) {
    if (!(has_sent && since_s >= 0.0)) {  // nothing of ours is applied: start from zero
      for (int i = 0; i < kJoints; ++i) tau_prev[i] = 0.0;
      return;
    }
    for (int i = 0; i < kJoints; ++i) {
      double base = tau_out[i];
      double x = tau ? tau[i] : base;
      double d = std::isfinite(x) ? x - base : 0.0;
      double moved = 0.0;
      if (measured && std::isfinite(measured[i])) moved = measured[i] - tau_J_sent[i];
      double hi = (moved > 0.0 ? moved : 0.0) + lim.max_anchor_mismatch[i];
      double lo = (moved < 0.0 ? moved : 0.0) - lim.max_anchor_mismatch[i];
      double r = lim.max_torque_rate[i] * since_s;
      hi = hi < r ? hi : r;
      lo = lo > -r ? lo : -r;
      d = d > hi ? hi : (d < lo ? lo : d);
      x = base + d;
      double m = lim.max_torque[i];
      tau_prev[i] = x > m ? m : (x < -m ? -m : x);
    }
  }

  void anchor_position(const double* q) {
    for (int i = 0; i < kJoints; ++i) q_prev[i] = q[i];
    q_anchored = true;
  }

  void torque(double* tau, double dt, const double* measured) {
    for (int i = 0; i < kJoints; ++i) {
      double x = tau[i];
      if (!std::isfinite(x)) {
        n.non_finite += 1;
        x = 0.0;
      }
      double m = lim.max_torque[i];
      if (x > m) {
        x = m;
        n.torque_clamped += 1;
      } else if (x < -m) {
        x = -m;
        n.torque_clamped += 1;
      }
      double step = lim.max_torque_rate[i] * dt;
      double p = tau_prev[i];
      if (x > p + step) {
        x = p + step;
        n.rate_limited += 1;
      } else if (x < p - step) {
        x = p - step;
        n.rate_limited += 1;
      }
      tau[i] = x;
      tau_prev[i] = x;
      tau_out[i] = x;
    }
    has_sent = true;
    if (measured)
      for (int i = 0; i < kJoints; ++i) tau_J_sent[i] = measured[i];
  }

  void position_offset(double* q, const double* measured) {
    for (int i = 0; i < kJoints; ++i) {
      double x = q[i];
      double m = measured[i];
      if (!std::isfinite(x)) {
        n.non_finite += 1;
        x = m;
      }
      double d = lim.max_position_offset[i];
      if (x > m + d) {
        x = m + d;
        n.offset_clamped += 1;
      } else if (x < m - d) {
        x = m - d;
        n.offset_clamped += 1;
      }
      q[i] = x;
    }
  }

  void position_step(double* q, double dt) {
    if (!q_anchored) anchor_position(q);
    for (int i = 0; i < kJoints; ++i) {
      double x = q[i];
      double p = q_prev[i];
      if (!std::isfinite(x)) {
        n.non_finite += 1;
        x = p;
      }
      double step = lim.max_joint_velocity[i] * dt;
      if (x > p + step) {
        x = p + step;
        n.step_limited += 1;
      } else if (x < p - step) {
        x = p - step;
        n.step_limited += 1;
      }
      q[i] = x;
      q_prev[i] = x;
    }
  }
};

// Plausibility of each measured sample against the last accepted one (see the Python twin).
struct MeasurementCheck {
  const GuardLimits* lim = nullptr;
  double q[kJoints] = {}, tau[kJoints] = {}, v[kJoints] = {};
  double t = 0.0;
  bool has_last = false, has_v = false;
  long held = 0, implausible_run = 0, plausible_run = 0;
  int worst_joint = -1;
  int no_rate = 0;

  // A counter jump before the next sample: confirm afresh from it, no velocity across it or
  // from it (MeasurementCheck.jumped).
  void jumped() {
    plausible_run = -1;  // the jump's own sample does not count
    has_v = false;
    no_rate = 2;
  }

  void reset() {
    has_last = false;
    has_v = false;
    plausible_run = 0;
  }

  bool check(double t_now, const double* qn, const double* taun) {
    const GuardLimits& L = *lim;
    if (has_last) {
      double dt = t_now - t;
      if (!(dt > 0.0)) dt = 0.0;
      for (int i = 0; i < kJoints; ++i) {
        double x = taun[i];
        double dq = qn[i] - q[i];
        double tm = L.max_measured_torque[i], et = L.measured_torque_noise[i];
        double eq = L.measured_position_noise[i];
        bool ok = -tm - et <= x && x <= tm + et &&
                  std::fabs(x - tau[i]) <= L.max_measured_torque_rate[i] * dt + 2.0 * et &&
                  std::fabs(dq) <= L.max_measured_velocity[i] * dt + 2.0 * eq &&
                  (!has_v || std::fabs(dq - v[i] * dt) <=
                                 0.5 * L.max_measured_acceleration[i] * dt * dt + 2.0 * eq);
        if (!ok) {
          held += 1;
          implausible_run += 1;
          plausible_run = 0;
          worst_joint = i;
          return false;
        }
      }
      if (no_rate > 0) {
        no_rate -= 1;
        has_v = false;
      } else if (dt > 0.0) {
        for (int i = 0; i < kJoints; ++i) v[i] = (qn[i] - q[i]) / dt;
        has_v = true;
      }
    } else {
      for (int i = 0; i < kJoints; ++i) {
        double tm = L.max_measured_torque[i], et = L.measured_torque_noise[i];
        if (!(-tm - et <= taun[i] && taun[i] <= tm + et)) {
          held += 1;
          implausible_run += 1;
          worst_joint = i;
          return false;
        }
      }
    }
    for (int i = 0; i < kJoints; ++i) {
      q[i] = qn[i];
      tau[i] = taun[i];
    }
    t = t_now;
    has_last = true;
    implausible_run = 0;
    plausible_run += 1;
    return true;
  }
};

}  // namespace lbrtrack
