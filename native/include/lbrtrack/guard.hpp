// The command guard (lbrtrack.fri.guard): the last check between a controller and the robot.
// Torque mode: non-finite -> 0, clamp to +-max_torque, slew-limit from the previous guarded
// torque (anchors are clamped too, so no anchor can carry a command past the limit); the joint
// position sent with it stays within max_position_offset of the measured one. Position mode:
// at most max_joint_velocity * dt per cycle from the previous command.
#pragma once

#include <cmath>

#include "lbrtrack/codec.hpp"

namespace lbrtrack {

struct GuardLimits {
  double max_torque[kJoints];
  double max_torque_rate[kJoints];
  double max_position_offset[kJoints];
  double max_joint_velocity[kJoints];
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

  // Restart the rate limiter from the robot's reported torque (or 0), clamped to the limit
  // and, when a command was sent `since_s` seconds ago (>= 0), to what the slew limit allows
  // from it: a forged report moves the command by at most max_torque_rate * since_s.
  void anchor_torque(const double* tau, double since_s) {
    for (int i = 0; i < kJoints; ++i) {
      double x = tau ? tau[i] : 0.0;
      if (!std::isfinite(x)) x = 0.0;
      if (since_s >= 0.0) {
        double hi = tau_out[i] + lim.max_torque_rate[i] * since_s;
        double lo = tau_out[i] - lim.max_torque_rate[i] * since_s;
        x = x > hi ? hi : (x < lo ? lo : x);
      }
      double m = lim.max_torque[i];
      tau_prev[i] = x > m ? m : (x < -m ? -m : x);
    }
  }

  void anchor_position(const double* q) {
    for (int i = 0; i < kJoints; ++i) q_prev[i] = q[i];
    q_anchored = true;
  }

  void torque(double* tau, double dt) {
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

}  // namespace lbrtrack
