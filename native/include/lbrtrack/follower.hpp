// JoinFollower (lbrtrack.live.desired.JoinFollower): the jerk-limited tracking filter that
// joins a moving desired motion from the arm's state when commanding starts. A cascade of
// rate-limited loops (approach curve -> velocity -> acceleration -> jerk) with the target's
// derivatives fed forward; bounds: speed max_velocity + |r'|, acceleration start_acceleration
// + max |r''|, jerk kJoinJerk + max |r'''| (maxima over the join), each within the joint's
// limit. Done (the target passed on exactly) once within kJoinDone* of the target. The same
// arithmetic, operation for operation, as the Python reference (bit-for-bit).
#pragma once

#include <cmath>
#include <limits>

#include "lbrtrack/controller.hpp"

namespace lbrtrack {

constexpr double kJoinJerk = 20.0;   // rad/s^3 beyond the target's largest (JOIN_JERK)
constexpr double kJoinGain = 20.0;   // 1/s, position loop (velocity 4x, acceleration 16x)
constexpr double kJoinBrake = 0.7;   // fraction of the room left that the approach brakes with
constexpr double kJoinJerkCurve = 0.6;  // of the jerk-limited stopping speed (JOIN_JERK_CURVE)
constexpr double kJoinDonePos = 1e-5, kJoinDoneVel = 1e-4, kJoinDoneAcc = 1e-2;

inline double join_clamp(double x, double bound) {
  if (x > bound) return bound;
  if (x < -bound) return -bound;
  return x;
}

struct JoinFollower {
  double max_velocity = 0.3, start_acceleration = 0.15, base_acceleration = 0.15;
  double limit_velocity = std::numeric_limits<double>::infinity();
  double limit_acceleration = std::numeric_limits<double>::infinity();
  double limit_jerk = std::numeric_limits<double>::infinity();
  bool active = false, fresh = false;
  double pos = 0.0, vel = 0.0, acc = 0.0, t_last = 0.0;
  double max_acc_seen = 0.0, max_jerk_seen = 0.0, max_vel_seen = 0.0;

  void start(double t, double offset, double velocity, double acceleration, double lim_v,
             double lim_a, double lim_j, double offset_acceleration) {
    base_acceleration = start_acceleration + offset_acceleration;
    pos = offset;
    vel = velocity;
    acc = acceleration;
    t_last = t;
    limit_velocity = lim_v;
    limit_acceleration = lim_a;
    limit_jerk = lim_j;
    max_acc_seen = 0.0;
    max_jerk_seen = 0.0;
    max_vel_seen = 0.0;
    fresh = true;
    active = true;
  }

  // A re-anchor while the join is under way: restart from the arm's state, the same bounds.
  void reseat(double t, double offset, double velocity, double acceleration) {
    pos = offset;
    vel = velocity;
    acc = acceleration;
    t_last = t;
    fresh = true;
    active = true;
  }

  void apply(double t, Reference& ref) {
    if (!active) return;
    if (fresh) {
      fresh = false;
      pos += ref.pos;
      vel += ref.vel;
      acc += ref.acc;
      t_last = t;
    } else {
      double dt = t - t_last;
      if (dt > 0.0) {
        t_last = t;
        advance(dt, ref);
      }
    }
    if (std::fabs(ref.pos - pos) < kJoinDonePos && std::fabs(ref.vel - vel) < kJoinDoneVel &&
        std::fabs(ref.acc - acc) < kJoinDoneAcc) {
      active = false;
      return;
    }
    ref.pos = pos;
    ref.vel = vel;
    ref.acc = acc;
  }

  void advance(double dt, Reference& ref) {
    double ra = std::fabs(ref.acc);
    if (ra > max_acc_seen) max_acc_seen = ra;
    double rj = std::fabs(ref.jerk);
    if (rj > max_jerk_seen) max_jerk_seen = rj;
    double vmax = max_velocity + std::fabs(ref.vel);
    if (vmax > limit_velocity) vmax = limit_velocity;
    double amax = base_acceleration + max_acc_seen;
    if (amax > limit_acceleration) amax = limit_acceleration;
    double jmax = kJoinJerk + max_jerk_seen;
    if (jmax > limit_jerk) jmax = limit_jerk;
    double p = pos, v = vel, a = acc;
    double v_at = v + a * dt;
    double e = ref.pos - (p + (v + 0.5 * a * dt) * dt);
    double d = std::fabs(e);
    double rv = std::fabs(ref.vel);
    if (rv > max_vel_seen) max_vel_seen = rv;
    double reserve = max_acc_seen - ra;
    if (rv < max_vel_seen) reserve = reserve * rv / max_vel_seen;
    double room = amax - ra - reserve;
    if (room < 0.0) room = 0.0;
    double w = std::sqrt(2.0 * kJoinBrake * room * d);
    double lin = kJoinGain * d;
    if (lin < w) w = lin;
    double cur = kJoinJerkCurve * std::pow(d * std::sqrt(jmax), 2.0 / 3.0);
    if (cur < w) w = cur;
    double v_ask = join_clamp(e > 0.0 ? ref.vel + w : ref.vel - w, vmax);
    double rel = a - ref.acc;
    double v_end = v_at + 0.5 * rel * std::fabs(rel) / jmax;
    double a_ask = join_clamp(ref.acc + 4.0 * kJoinGain * (v_ask - v_end), amax);
    double jerk = join_clamp(ref.jerk + 16.0 * kJoinGain * (a_ask - a), jmax);
    double a_new = join_clamp(a + jerk * dt, amax);
    double v_new = join_clamp(v + 0.5 * (a + a_new) * dt, vmax);
    pos = p + 0.5 * (v + v_new) * dt;
    vel = v_new;
    acc = a_new;
    ref.jerk = (a_new - a) / dt;
  }
};

}  // namespace lbrtrack
