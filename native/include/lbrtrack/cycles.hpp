// One cycle type per command mode (as a robot driver has one command interface per mode):
//
//   A1Torque     A1 follows `desired` with its controller, A2-A7 hold (TrackingClient)
//   A1Position   A1's desired position through the robot's interpolator (PositionClient)
//   ArmTorque    seven joints follow seven live targets, the gravity view, the live gain
//                schedule on M(q) (ArmTrackingClient)
//   ArmPosition  seven live targets through the robot's interpolator (ArmPositionClient)
//   Excitation   an identification experiment on one joint (ExperimentRun)
//
// of lbrtrack.live.client, lbrtrack.live.arm and lbrtrack.identification.excitation (the
// Python reference: the same arithmetic in the same order, so both give the same commands and
// log rows to the last bit). The mode is lbrtrack.core.vocabulary.CycleMode (kMode* of the
// generated vocabulary), fixed when the session is made; `Cycle` is a std::variant of the five
// whose alternative index is the mode, and `visit_cycle` calls the mode's member functions
// through a switch on that index: no virtual dispatch and no allocation per cycle.
//
// The common interface every mode type has (static, checked below):
//   void command(const CycleInput&, double local, double* tau, double* q)  COMMANDING_ACTIVE:
//        the torques (torque modes) or joint positions (position modes) of this cycle
//   void idle(const CycleInput&, double local)     any other commanding or monitoring cycle
//   void sent(double t, const double* tau)         the torques after the guard (torque modes:
//        each controller's anti-windup, then the watchdog; the others: nothing)
//   void resync(const CycleInput&)                 after a gap or a new entry into commanding
//   bool done() const                              the mode's own end (the experiment's)
// and the state they share is their base CycleBase (the controllers' configs and run states,
// A1's desired motion and blend, re-anchoring bookkeeping, watchdog, snapshot, the log row).
#pragma once

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <type_traits>
#include <variant>

#include "lbrtrack/controller.hpp"
#include "lbrtrack/rigid.hpp"
#include "lbrtrack/schedule.hpp"
#include "lbrtrack/tracking.hpp"
#include "lbrtrack/watchdog.hpp"

namespace lbrtrack {

// What every command mode's cycle keeps.
struct CycleBase {
  ControllerConfig ctrl[kJoints];  // frozen once the session is configured
  ControllerState st[kJoints];     // run state, the gains in force included
  double inv_K[kJoints] = {};
  Desired desired;
  Blend blend;
  Reference ref, holds[kJoints];
  bool need_anchor = true;
  double last_t = -1.0, last_q[kJoints] = {}, last_tau_J[kJoints] = {};
  double prev_t = -1.0, prev_q[kJoints] = {};  // the sample before the last (gap_rate)
  // the last sample held unconfirmed (not remembered: a stale copy stays out of the rates)
  // and, at a re-anchor one period after it, the span the rates are taken over (else 0)
  double held_t = -1.0, held_q[kJoints] = {}, held_tau_J[kJoints] = {}, held_span = 0.0;
  double last_error = 0.0;
  long anchors = 0, active_cycles = 0;
  double t_active = kNaN;  // NaN until the first COMMANDING_ACTIVE cycle
  WatchdogConfig wd_cfg;
  WatchdogState wd;
  // live snapshot
  double snap_t = 0.0, snap_tau = 0.0, snap_est = 0.0, snap_des = 0.0;
  int snap_state = 0, snap_quality = 0, snap_fault = 0;
  LogRing* log = nullptr;
  // the row of this cycle, pushed by flush() once the command as sent is known (tau_sent)
  double pending[kLogColumns] = {};
  bool pending_row = false;
  double tau_sent = 0.0;

  // The bookkeeping every re-anchor ends with: the first one starts the controllers' clock.
  void anchored(double t) {
    if (std::isnan(t_active)) t_active = t;
    anchors += 1;
    need_anchor = false;
  }

  double elapsed() const { return std::isnan(t_active) ? 0.0 : snap_t - t_active; }

  void remember(const CycleInput& in) {
    held_t = -1.0;
    held_span = 0.0;
    prev_t = last_t;
    std::copy(last_q, last_q + kJoints, prev_q);
    last_t = in.t;
    std::copy(in.theta_m, in.theta_m + kJoints, last_q);
    std::copy(in.tau_J, in.tau_J + kJoints, last_tau_J);
  }

  void snapshot(const CycleInput& in, double tau, double est, double des, int fault) {
    snap_t = in.t;
    snap_tau = tau;
    snap_est = est;
    snap_des = des;
    snap_state = in.session_state;
    snap_quality = in.quality;
    snap_fault = fault;
  }

  // The cycle's row: kept until flush(), tau_sent the last torque sent until record_sent().
  void record(const double* row) {
    std::copy(row, row + kLogColumns, pending);
    pending[kLogSentColumn] = tau_sent;
    pending_row = true;
  }
  // The command as it went out (after the guard): A1's torque (0 in position mode).
  void record_sent(double x) {
    tau_sent = x;
    if (pending_row) pending[kLogSentColumn] = x;
  }
  void flush() {
    if (pending_row && log) log->push(pending);
    pending_row = false;
  }

  void on_active() { need_anchor = true; }
  void resync(const CycleInput&) { need_anchor = true; }
  bool done() const { return false; }

  // A2-A7's measured theta_m, tau_J and command (`tau`, or 0 N m when null) after A1's columns.
  static void fill_arm(double* row, const CycleInput& in, const double* tau) {
    for (int i = 1; i < kJoints; ++i) {
      row[kLogA1Columns + i - 1] = in.theta_m[i];
      row[kLogA1Columns + 5 + i] = in.tau_J[i];
      row[kLogA1Columns + 11 + i] = tau ? tau[i] : 0.0;
    }
  }

  // A cycle outside COMMANDING_ACTIVE (after remember()): A1's row at rest, into `row`.
  void idle_row(const CycleInput& in, double local, double* row) {
    last_error = 0.0;
    double q0 = in.theta_m[0], tj0 = in.tau_J[0];
    double est = q0 - tj0 * inv_K[0];
    snapshot(in, 0.0, est, est, st[0].fault);
    double r[kLogColumns] = {in.t,  0.0,  q0,   tj0, est, est, 0.0, double(st[0].fault), 0.0,
                             double(in.session_state), double(in.quality), 0.0,
                             double(desired.status), 0.0, local};
    std::copy(r, r + kLogColumns, row);
    fill_arm(row, in, nullptr);
  }

  // Joint i's velocity across a short gap ending at q (rad) span s after the last sample:
  // the mean rate across the gap within the speed limit; when cycles were missed (span above
  // the send period dt) also within lim_acceleration * span of the rate over the period
  // before the gap (a stale sample at the gap's end is no instant stop)
  // (TrackingClient.gap_rate).
  double gap_rate(int i, double q, double span, double dt) const {
    double omega = held_span > 0.0 ? (q - held_q[i]) / held_span : (q - last_q[i]) / span;
    double period = last_t - prev_t;
    if (span > 1.5 * dt && prev_t >= 0.0 && period > 0.0) {
      double before = (last_q[i] - prev_q[i]) / period;
      double dv = ctrl[i].lim_acceleration * span;
      double lo = before - dv;
      double hi = before + dv;
      omega = omega > hi ? hi : (omega < lo ? lo : omega);
    }
    return clamp_rate(omega, ctrl[i].lim_velocity);
  }

  // x within +-limit (a non-finite x becomes 0): live.client._clamp
  static double clamp_rate(double x, double limit) {
    if (!std::isfinite(x)) return 0.0;
    return x > limit ? limit : (x < -limit ? -limit : x);
  }

  // The torque modes' re-anchor of the seven controllers (TrackingClient._anchor): each state
  // reset with its slew limiter starting from the torque the robot applies (the guard's
  // anchor), rate filters primed across a short gap, A2-A7's holds at their link estimates.
  // Returns whether the gap was bridged; its span (s) into `span`.
  bool anchor_controllers(const CycleInput& in, double& span) {
    const double* q = in.theta_m;
    const double* tj = in.tau_J;
    span = in.t - last_t;
    double dt = in.send_period_s;
    bool bridge = last_t >= 0.0 && 0.0 < span && span <= kMaxBridge;
    double hs = held_t >= 0.0 ? in.t - held_t : 0.0;
    held_span = hs > 0.0 && hs <= 1.5 * dt ? hs : 0.0;  // TrackingClient._anchor
    for (int i = 0; i < kJoints; ++i) {
      ControllerState& s = st[i];
      s.reset();
      double applied = in.anchor ? in.anchor[i] : 0.0;
      double m = ctrl[i].lim_torque;
      s.tau_d = applied > m ? m : (applied < -m ? -m : applied);
      if (bridge) {
        double omega = gap_rate(i, q[i], span, dt);
        double rate = held_span > 0.0 ? (tj[i] - held_tau_J[i]) / held_span
                                      : (tj[i] - last_tau_J[i]) / span;
        rate = clamp_rate(rate, ctrl[i].lim_torque_rate);
        s.primed = true;
        s.omega_m = omega;
        s.tau_J_dot = rate;
        s.theta_m_prev = q[i] - omega * dt;
        s.tau_J_prev = tj[i] - rate * dt;
      }
      holds[i].set(q[i] - tj[i] * inv_K[i]);
    }
    return bridge;
  }

  // A re-anchor is due but the state is not confirmed: hold the last commands, A1's row into
  // `row` (TrackingClient._hold_unconfirmed); `in` what the controllers see, `raw` the
  // measurement (the same but for the arm's gravity view).
  void hold_unconfirmed(const CycleInput& in, const CycleInput& raw, double local, double* tau,
                        double* row) {
    for (int i = 0; i < kJoints; ++i) tau[i] = st[i].tau_d;
    held_t = in.t;  // not remembered (TrackingClient._hold_unconfirmed)
    std::copy(in.theta_m, in.theta_m + kJoints, held_q);
    std::copy(in.tau_J, in.tau_J + kJoints, held_tau_J);
    double est = in.theta_m[0] - in.tau_J[0] * inv_K[0];
    snapshot(in, tau[0], est, est, st[0].fault);
    double r[kLogColumns] = {in.t,  tau[0], raw.theta_m[0], raw.tau_J[0], est, est, 0.0,
                             double(st[0].fault), 0.0, double(in.session_state),
                             double(in.quality), 1.0, double(desired.status), 0.0, local};
    std::copy(r, r + kLogColumns, row);
    fill_arm(row, raw, tau);
  }

  // After the guard (TrackingClient.sent): each controller learns the torque that went out
  // (anti-windup), then the watchdog judges the cycle.
  void sent_controllers(double t, const double* tau) {
    int saturated = 0;  // bit i: joint i's command was limited (each joint's own run)
    int fault = 0;
    for (int i = 0; i < kJoints; ++i) {
      lbrtrack::sent(ctrl[i], st[i], tau[i]);
      if (st[i].saturated) saturated |= 1 << i;
      fault |= st[i].fault;
    }
    watch(wd_cfg, wd, t, saturated, last_error, fault);
  }
};

// TrackingClient of lbrtrack.live.client: A1 follows `desired`, A2-A7 hold; torque mode.
struct A1Torque : CycleBase {
  static constexpr int kMode = kModeA1Torque;
  // a live target nothing was published to at the anchor; the last desired motion
  bool awaiting_target = false;
  double prev_pos = 0.0, prev_vel = 0.0, prev_acc = 0.0;

  void idle(const CycleInput& in, double local) {
    remember(in);
    double row[kLogColumns];
    idle_row(in, local, row);
    record(row);
  }

  void anchor(const CycleInput& in, double local) {
    double span;
    bool bridge = anchor_controllers(in, span);
    double t = in.t;
    const double* q = in.theta_m;
    const double* tj = in.tau_J;
    double theta_l = q[0] - tj[0] * inv_K[0];
    double carried = bridge ? last_error : 0.0;
    double omega_l = bridge ? gap_rate(0, q[0], span, in.send_period_s) : 0.0;
    // TrackingClient._anchor: a trajectory that moves at its start is joined from the arm's
    // state by the blend, as at a re-entry
    bool started = desired.started;
    if (!started) desired.anchor(t, theta_l);
    desired.sample(t, local, ref);
    if (!desired.live && !started) {
      carried = 0.0;
      theta_l = ref.pos;
    }
    bool join = !started || (blend.active && blend.joining);  // a start, or during one
    // the arm's acceleration: the desired motion's across a gap in commanding, at rest at the
    // start from the monitoring cycles (TrackingClient._anchor)
    blend.start(t, theta_l + carried - ref.pos, omega_l - ref.vel,
                bridge && started ? 0.0 : -ref.acc, join,
                ctrl[0].lim_velocity, ctrl[0].lim_acceleration, ctrl[0].lim_jerk);
    awaiting_target = !desired.published();
    anchored(t);
  }

  // COMMANDING_ACTIVE: seven torques into `tau`.
  void command(const CycleInput& in, double local, double* tau, double*) {
    if (need_anchor) {
      if (!in.confirmed) {
        double row[kLogColumns];
        hold_unconfirmed(in, in, local, tau, row);
        record(row);
        return;
      }
      anchor(in, local);
    }
    remember(in);
    double t = in.t;
    desired.sample(t, local, ref);
    if (awaiting_target && desired.published()) {  // TrackingClient._join_target
      awaiting_target = false;
      blend.start(t, prev_pos - ref.pos, prev_vel - ref.vel, prev_acc - ref.acc, true,
                  ctrl[0].lim_velocity, ctrl[0].lim_acceleration, ctrl[0].lim_jerk);
    }
    double base = ref.pos;
    blend.apply(t, ref);
    prev_pos = ref.pos;
    prev_vel = ref.vel;
    prev_acc = ref.acc;
    double u = t - t_active;
    ControllerState& s0 = st[0];
    tau[0] = step(ctrl[0], s0, u, in.theta_m[0], in.tau_J[0], ref);
    int other = 0;
    for (int i = 1; i < kJoints; ++i) {
      tau[i] = step(ctrl[i], st[i], u, in.theta_m[i], in.tau_J[i], holds[i]);
      other |= st[i].fault;
    }
    active_cycles += 1;
    double offset = ref.pos - base;
    double des = s0.fault ? s0.hold.pos : ref.pos;
    last_error = des - s0.theta_l_est;
    snapshot(in, tau[0], s0.theta_l_est, des, s0.fault);
    double row[kLogColumns] = {t,
                               tau[0],
                               in.theta_m[0],
                               in.tau_J[0],
                               s0.theta_l_est,
                               des,
                               s0.fault ? 0.0 : ref.vel,
                               double(s0.fault),
                               double(other),
                               double(in.session_state),
                               double(in.quality),
                               1.0,
                               double(desired.status),
                               offset == offset ? offset : 0.0,
                               local};
    fill_arm(row, in, tau);
    record(row);
  }

  void sent(double t, const double* tau) { sent_controllers(t, tau); }
};

// PositionClient of lbrtrack.live.client: A1's desired position through the robot's
// interpolator (A2-A7 keep the pre-filled interpolated position); position mode.
struct A1Position : CycleBase {
  static constexpr int kMode = kModeA1Position;
  double q_last = 0.0;  // A1's last position command, rad
  // a command went out in this COMMANDING_ACTIVE period (PositionClient._continuing)
  bool continuing = false;

  void idle(const CycleInput& in, double local) {
    continuing = false;
    remember(in);
    double row[kLogColumns];
    idle_row(in, local, row);
    record(row);
  }

  // Anchor the desired motion at `anchor_pos` (+ the carried error) moving at `omega` (rad/s);
  // `at_rest`: the arm's acceleration is zero (after a stop), else the trajectory's is kept.
  void start_desired(double t, double anchor_pos, double carried, double local, double omega,
                     bool at_rest) {
    if (!desired.live && !desired.started) {
      desired.anchor(t, anchor_pos);
      blend.active = false;
    } else {
      if (!desired.started) desired.anchor(t, anchor_pos);
      desired.sample(t, local, ref);
      blend.start(t, anchor_pos + carried - ref.pos, omega - ref.vel, at_rest ? -ref.acc : 0.0);
    }
    anchored(t);
  }

  // COMMANDING_ACTIVE: A1's joint position into `q_cmd`.
  void command(const CycleInput& in, double local, double*, double* q_cmd) {
    double t = in.t;
    if (need_anchor) {
      double anchor_pos = continuing ? q_last : (in.ipo ? in.ipo[0] : in.theta_m[0]);
      start_desired(t, anchor_pos, 0.0, local, 0.0, true);
      q_last = anchor_pos;
    }
    remember(in);
    desired.sample(t, local, ref);
    double base = ref.pos;
    blend.apply(t, ref);
    ControllerState& s0 = st[0];
    double pos = ref.pos;
    if (!(std::isfinite(pos) && std::isfinite(ref.vel))) s0.fault |= kFaultRefNonFinite;
    double vel;
    if (s0.fault) {
      pos = q_last;
      vel = 0.0;
    } else {
      vel = ref.vel;
    }
    q_cmd[0] = pos;
    q_last = pos;
    continuing = true;
    active_cycles += 1;
    double est = in.theta_m[0] - in.tau_J[0] * inv_K[0];
    last_error = pos - est;
    double offset = pos - base;
    snapshot(in, 0.0, est, pos, s0.fault);
    double row[kLogColumns] = {t,
                               0.0,
                               in.theta_m[0],
                               in.tau_J[0],
                               est,
                               pos,
                               vel,
                               double(s0.fault),
                               0.0,
                               double(in.session_state),
                               double(in.quality),
                               1.0,
                               double(desired.status),
                               std::isfinite(offset) ? offset : 0.0,
                               local};
    fill_arm(row, in, nullptr);
    record(row);
  }

  void sent(double, const double*) {}
};

// What the two seven-joint modes share (lbrtrack.live.arm): joint i follows arm_desired[i]
// (A1: `desired`), each with its own blend; the arm's extra log columns.
struct ArmCycle : CycleBase {
  Desired arm_desired[kJoints];
  Blend arm_blend[kJoints];
  Reference arm_ref[kJoints];
  double arm_est[kJoints] = {}, arm_des[kJoints] = {};

  Desired& joint_desired(int i) { return i ? arm_desired[i] : desired; }

  // Joint i's blended reference at `t` into arm_ref[i] (the arm clients' per-joint target read).
  void sample_joint(int i, double t, double local) {
    joint_desired(i).sample(t, local, arm_ref[i]);
    arm_blend[i].apply(t, arm_ref[i]);
  }

  // Re-anchor joint i's desired motion at `anchor_pos` (rad) moving at `omega` (rad/s), the
  // blend removing the reference's acceleration (the arm clients' _anchor_all, one joint).
  void anchor_joint(int i, double t, double local, double anchor_pos, double omega) {
    Desired& d = joint_desired(i);
    if (!d.started) d.anchor(t, anchor_pos);
    d.sample(t, local, arm_ref[i]);
    arm_blend[i].start(t, anchor_pos - arm_ref[i].pos, omega - arm_ref[i].vel, -arm_ref[i].acc);
  }

  // The whole arm's A2-A7 link estimates and targets after the A1 session's columns.
  void fill_arm_extra(double* row) const {
    for (int i = 1; i < kJoints; ++i) {
      row[kLogA1SessionColumns + i - 1] = arm_est[i];
      row[kLogA1SessionColumns + 5 + i] = arm_des[i];
    }
  }

  // Every joint's eq. 3 link estimate as its estimate and target (a cycle at rest).
  void rest_estimates(const CycleInput& in) {
    for (int i = 0; i < kJoints; ++i)
      arm_est[i] = arm_des[i] = in.theta_m[i] - in.tau_J[i] * inv_K[i];
  }
};

// ArmTrackingClient of lbrtrack.live.arm: seven joints follow their own live targets with
// their controllers; torque mode. With the gravity view the controllers see
// tau_J - g(theta_l) and theta_m - g(theta_l)/K, g from the load data's links; with a gain
// schedule the scheduled joints' gains in force follow M(q) (schedule.hpp).
struct ArmTorque : ArmCycle {
  static constexpr int kMode = kModeArmTorque;
  bool gravity_view = false;
  rigid::Link grav_links[kJoints];
  double gravity = 9.81;
  double view_q[kJoints] = {}, view_tj[kJoints] = {}, grav_g[kJoints] = {};
  std::unique_ptr<ArmSchedule> schedule;  // frozen once configured (null: no schedule)
  ScheduleState schedule_run;             // its run state

  // g(theta_l) at the eq. 3 link estimates of `in` into grav_g, and the gravity-free view.
  void gravity_free(const CycleInput& in) {
    double q_l[kJoints];
    for (int i = 0; i < kJoints; ++i) q_l[i] = in.theta_m[i] - in.tau_J[i] * inv_K[i];
    rigid::gravity_torques(grav_links, gravity, q_l, grav_g);
    for (int i = 0; i < kJoints; ++i) {
      view_q[i] = in.theta_m[i] - grav_g[i] * inv_K[i];
      view_tj[i] = in.tau_J[i] - grav_g[i];
    }
  }

  void idle(const CycleInput& in, double local) {
    remember(in);
    if (gravity_view) {  // remember the gravity-free view (rate priming)
      gravity_free(in);
      std::copy(view_q, view_q + kJoints, last_q);
      std::copy(view_tj, view_tj + kJoints, last_tau_J);
    }
    rest_estimates(in);
    double row[kLogColumns];
    idle_row(in, local, row);
    fill_arm_extra(row);
    record(row);
  }

  // ArmTrackingClient._anchor_all: each joint onto its own link estimate.
  void anchor(const CycleInput& in, double local) {
    double span;
    bool bridge = anchor_controllers(in, span);
    double t = in.t;
    const double* q = in.theta_m;
    const double* tj = in.tau_J;
    for (int i = 0; i < kJoints; ++i) {
      double anchor_i = q[i] - tj[i] * inv_K[i];
      double vel_i = bridge ? gap_rate(i, q[i], span, in.send_period_s) : 0.0;
      anchor_joint(i, t, local, anchor_i, vel_i);
    }
    anchored(t);
  }

  // COMMANDING_ACTIVE (ArmTrackingClient.command): seven torques into `tau`.
  void command(const CycleInput& raw, double local, double* tau, double*) {
    CycleInput in = raw;
    if (gravity_view) {
      gravity_free(raw);
      in.theta_m = view_q;
      in.tau_J = view_tj;
    }
    if (need_anchor) {
      if (!in.confirmed) {
        double row[kLogColumns];
        hold_unconfirmed(in, raw, local, tau, row);
        fill_arm_extra(row);
        record(row);
        return;
      }
      anchor(in, local);
    }
    remember(in);
    double t = in.t;
    for (int i = 0; i < kJoints; ++i) sample_joint(i, t, local);
    if (schedule) schedule->apply(raw.theta_m, raw.tau_J, inv_K, st, schedule_run);
    double u = t - t_active;
    int other = 0;
    for (int i = 0; i < kJoints; ++i) {
      ControllerState& s = st[i];
      tau[i] = step(ctrl[i], s, u, in.theta_m[i], in.tau_J[i], arm_ref[i]);
      arm_des[i] = s.fault ? s.hold.pos : arm_ref[i].pos;
      arm_est[i] = s.theta_l_est;
      if (i) other |= s.fault;
    }
    active_cycles += 1;
    ControllerState& s0 = st[0];
    last_error = arm_des[0] - s0.theta_l_est;
    snapshot(in, tau[0], s0.theta_l_est, arm_des[0], s0.fault);
    double row[kLogColumns] = {t,
                               tau[0],
                               raw.theta_m[0],
                               raw.tau_J[0],
                               s0.theta_l_est,
                               arm_des[0],
                               s0.fault ? 0.0 : arm_ref[0].vel,
                               double(s0.fault),
                               double(other),
                               double(in.session_state),
                               double(in.quality),
                               1.0,
                               double(desired.status),
                               0.0,
                               local};
    fill_arm(row, raw, tau);
    fill_arm_extra(row);
    record(row);
  }

  void sent(double t, const double* tau) { sent_controllers(t, tau); }
};

// ArmPositionClient of lbrtrack.live.arm: seven live targets through the robot's
// interpolator; position mode. The session's guard limits each joint's step
// (max_joint_velocity * dt).
struct ArmPosition : ArmCycle {
  static constexpr int kMode = kModeArmPosition;
  // the last joint position command of each joint (rad), held while A1's fault is latched
  double arm_q_cmd[kJoints] = {};
  bool continuing = false;  // ArmPositionClient._continuing

  void idle(const CycleInput& in, double local) {
    continuing = false;
    remember(in);
    rest_estimates(in);
    double row[kLogColumns];
    idle_row(in, local, row);
    fill_arm_extra(row);
    record(row);
  }

  // Re-anchor the seven live targets at the robot's interpolated (commanded) position, from
  // rest (ArmPositionClient._anchor_all with zero velocities): the command never steps.
  void anchor(const CycleInput& in, double local) {
    double t = in.t;
    for (int i = 0; i < kJoints; ++i) {
      double anchor_i = continuing ? arm_q_cmd[i] : (in.ipo ? in.ipo[i] : in.theta_m[i]);
      anchor_joint(i, t, local, anchor_i, 0.0);
      arm_q_cmd[i] = anchor_i;
    }
    anchored(t);
  }

  // COMMANDING_ACTIVE (ArmPositionClient._command_position): each joint's desired link
  // position from its own slot into `q_cmd`; a non-finite target on any joint latches
  // kFaultRefNonFinite on A1 and every joint holds its last command.
  void command(const CycleInput& in, double local, double*, double* q_cmd) {
    if (need_anchor) anchor(in, local);
    remember(in);
    double t = in.t;
    bool finite = true;
    for (int i = 0; i < kJoints; ++i) {
      sample_joint(i, t, local);
      if (!(std::isfinite(arm_ref[i].pos) && std::isfinite(arm_ref[i].vel))) finite = false;
    }
    ControllerState& s0 = st[0];
    if (!finite) s0.fault |= kFaultRefNonFinite;
    for (int i = 0; i < kJoints; ++i) {
      if (!s0.fault) arm_q_cmd[i] = arm_ref[i].pos;
      q_cmd[i] = arm_q_cmd[i];
      arm_des[i] = arm_q_cmd[i];
      arm_est[i] = in.theta_m[i] - in.tau_J[i] * inv_K[i];
    }
    continuing = true;
    active_cycles += 1;
    double est = arm_est[0], pos = arm_q_cmd[0];
    last_error = pos - est;
    snapshot(in, 0.0, est, pos, s0.fault);
    double row[kLogColumns] = {t,
                               0.0,
                               in.theta_m[0],
                               in.tau_J[0],
                               est,
                               pos,
                               s0.fault ? 0.0 : arm_ref[0].vel,
                               double(s0.fault),
                               0.0,
                               double(in.session_state),
                               double(in.quality),
                               1.0,
                               double(desired.status),
                               0.0,
                               local};
    fill_arm(row, in, nullptr);
    fill_arm_extra(row);
    record(row);
  }

  void sent(double, const double*) {}
};

// ExperimentRun of lbrtrack.identification.excitation: the excited joint's command, 0 N m on
// the others; torque mode. A resync restarts the experiment from the measured position.
struct ExcitationCycle : CycleBase {
  static constexpr int kMode = kModeExcitation;
  Excitation exc;

  void idle(const CycleInput&, double) {}

  void command(const CycleInput& in, double, double* tau, double*) {
    for (int i = 0; i < kJoints; ++i) tau[i] = 0.0;
    int j = exc.joint;
    double row[kLogColumns];
    double cmd = 0.0;
    if (exc.step(in.t, in.theta_m[j], in.tau_J[j], cmd, row)) record(row);
    tau[j] = cmd;
    snap_t = in.t;
    snap_tau = cmd;
    snap_state = in.session_state;
    snap_quality = in.quality;
    if (std::isnan(t_active)) t_active = in.t;
  }

  void sent(double, const double*) {}
  void resync(const CycleInput& in) {
    need_anchor = true;
    exc.start(in.theta_m[exc.joint]);
  }
  bool done() const { return exc.done; }
};

// The five, in CycleMode order (the alternative's index is the mode).
using Cycle = std::variant<A1Torque, A1Position, ArmTorque, ArmPosition, ExcitationCycle>;
constexpr int kCycleModes = int(std::variant_size_v<Cycle>);

template <int M>
constexpr bool is_mode_type() {
  using T = std::variant_alternative_t<std::size_t(M), Cycle>;
  return T::kMode == M && std::is_base_of_v<CycleBase, T>;
}
static_assert(is_mode_type<kModeA1Torque>() && is_mode_type<kModeA1Position>() &&
                  is_mode_type<kModeArmTorque>() && is_mode_type<kModeArmPosition>() &&
                  is_mode_type<kModeExcitation>() && kCycleModes == kModeExcitation + 1,
              "Cycle's alternatives must be the CycleMode values in order");

// Call f on the session's mode type (a switch on the mode: static calls, no virtual dispatch).
template <class F>
inline decltype(auto) visit_cycle(Cycle& c, F&& f) {
  switch (c.index()) {
    case kModeA1Torque:
      return f(*std::get_if<kModeA1Torque>(&c));
    case kModeA1Position:
      return f(*std::get_if<kModeA1Position>(&c));
    case kModeArmTorque:
      return f(*std::get_if<kModeArmTorque>(&c));
    case kModeArmPosition:
      return f(*std::get_if<kModeArmPosition>(&c));
    default:
      return f(*std::get_if<kModeExcitation>(&c));
  }
}

// The session's cycle of `mode` (a CycleMode value; std::invalid_argument otherwise).
inline Cycle make_cycle(int mode) {
  switch (mode) {
    case kModeA1Torque:
      return Cycle(std::in_place_index<kModeA1Torque>);
    case kModeA1Position:
      return Cycle(std::in_place_index<kModeA1Position>);
    case kModeArmTorque:
      return Cycle(std::in_place_index<kModeArmTorque>);
    case kModeArmPosition:
      return Cycle(std::in_place_index<kModeArmPosition>);
    case kModeExcitation:
      return Cycle(std::in_place_index<kModeExcitation>);
    default:
      throw std::invalid_argument("cycle mode must be a CycleMode (0..4)");
  }
}

// Whether `mode` commands joint positions (else torques).
constexpr bool is_position_cycle(int mode) {
  return mode == kModeA1Position || mode == kModeArmPosition;
}

inline CycleBase& cycle_base(Cycle& c) {
  return visit_cycle(c, [](auto& m) -> CycleBase& { return m; });
}
inline ArmCycle* arm_cycle(Cycle& c) {
  return visit_cycle(c, [](auto& m) -> ArmCycle* {
    if constexpr (std::is_base_of_v<ArmCycle, std::decay_t<decltype(m)>>)
      return &m;
    else
      return nullptr;
  });
}

}  // namespace lbrtrack
