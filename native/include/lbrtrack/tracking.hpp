// What the joints are asked to do, and the per-cycle tracking client (lbrtrack.live.desired,
// lbrtrack.live.client and lbrtrack.live.arm, the Python reference): a trajectory table played
// relative to the arm or a live target read from a lock-free slot, the bumpless re-anchoring
// blend, seven controllers (A1 follows and A2-A7 hold, or all seven follow their own live
// target with the gravity view), and the session log written into a preallocated ring.
#pragma once

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "lbrtrack/codec.hpp"
#include "lbrtrack/controller.hpp"
#include "lbrtrack/follower.hpp"
#include "lbrtrack/rigid.hpp"
#include "lbrtrack/schedule.hpp"
#include "lbrtrack/watchdog.hpp"

namespace lbrtrack {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Target status codes of the log's `target` column: the kTarget* of the generated vocabulary.
constexpr double kMaxBridge = 0.25;

// The latest conditioned target segment (t0, theta, omega, alpha, jerk, status): written by
// the Python target pump, read by the loop without waiting (a seqlock; a torn read is retried
// a few times, then the last consistent copy is used).
class TargetSlot {
 public:
  void publish(double t0, double th, double om, double al, double je, int status) {
    uint32_t s = seq_.load(std::memory_order_relaxed);
    seq_.store(s + 1, std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_release);
    t0_.store(t0, std::memory_order_relaxed);
    th_.store(th, std::memory_order_relaxed);
    om_.store(om, std::memory_order_relaxed);
    al_.store(al, std::memory_order_relaxed);
    je_.store(je, std::memory_order_relaxed);
    st_.store(status, std::memory_order_relaxed);
    seq_.store(s + 2, std::memory_order_release);
  }
  // Copy the segment; false if no consistent copy was seen in a few tries.
  bool read(double* seg, int& status) const {
    for (int tries = 0; tries < 4; ++tries) {
      uint32_t a = seq_.load(std::memory_order_acquire);
      if (a & 1u) continue;
      seg[0] = t0_.load(std::memory_order_relaxed);
      seg[1] = th_.load(std::memory_order_relaxed);
      seg[2] = om_.load(std::memory_order_relaxed);
      seg[3] = al_.load(std::memory_order_relaxed);
      seg[4] = je_.load(std::memory_order_relaxed);
      status = st_.load(std::memory_order_relaxed);
      std::atomic_thread_fence(std::memory_order_acquire);
      if (seq_.load(std::memory_order_relaxed) == a) return true;
    }
    return false;
  }
  uint32_t version() const { return seq_.load(std::memory_order_acquire); }

 private:
  std::atomic<uint32_t> seq_{0};
  std::atomic<double> t0_{-kInf}, th_{kNaN}, om_{0.0}, al_{0.0}, je_{0.0};
  std::atomic<int> st_{kTargetNotStarted};
};

// Rows of the session log (lbrtrack.live.client.LOG_EXTRA after t, tau_d, theta_m, tau_J):
// A1's 15 columns, then A2-A7's theta_m, tau_J and commanded torque (LOG_ARM, 6 each), then
// the whole arm's A2-A7 link estimates and targets (lbrtrack.live.arm.ARM_LOG_EXTRA, 6 each;
// zero in A1-only sessions).
// kLogA1Columns, kLogA1SessionColumns, kLogColumns: the generated vocabulary's.

// Single-producer (the loop) single-consumer (Python) ring of log rows, preallocated.
class LogRing {
 public:
  explicit LogRing(std::size_t capacity_pow2)
      : mask_(capacity_pow2 - 1), rows_(capacity_pow2 * kLogColumns) {}
  void push(const double* row) {
    uint64_t h = head_.load(std::memory_order_relaxed);
    uint64_t t = tail_.load(std::memory_order_acquire);
    if (h - t > mask_) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    std::copy(row, row + kLogColumns, &rows_[(h & mask_) * kLogColumns]);
    head_.store(h + 1, std::memory_order_release);
  }
  // Copy up to `max_rows` rows into `out` (row-major); returns the number copied.
  std::size_t pop(double* out, std::size_t max_rows) {
    uint64_t t = tail_.load(std::memory_order_relaxed);
    uint64_t h = head_.load(std::memory_order_acquire);
    std::size_t n = std::size_t(std::min<uint64_t>(h - t, max_rows));
    for (std::size_t k = 0; k < n; ++k)
      std::copy(&rows_[((t + k) & mask_) * kLogColumns],
                &rows_[((t + k) & mask_) * kLogColumns] + kLogColumns, out + k * kLogColumns);
    tail_.store(t + n, std::memory_order_release);
    return n;
  }
  std::size_t pending() const {
    return std::size_t(head_.load(std::memory_order_acquire) -
                       tail_.load(std::memory_order_acquire));
  }
  uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }

 private:
  uint64_t mask_;
  std::vector<double> rows_;
  std::atomic<uint64_t> head_{0}, tail_{0}, dropped_{0};
};

// ReanchorBlend (lbrtrack.live.desired): a quintic offset decaying to zero after a resync, in
// position and (quintic Hermite terms) in velocity and acceleration.
struct Blend {
  double min_time = 0.3, max_velocity = 0.3, max_acceleration = 2.0, start_acceleration = 0.15;
  bool active = false, joining = false;
  double p0 = 0.0, v0 = 0.0, a0 = 0.0, t0 = 0.0, duration = 0.3;
  JoinFollower follower;

  // join: commanding starts on a moving desired motion: the JoinFollower from the arm's state
  // within the joint's limits (lim_v, lim_a, lim_j), no offset
  void start(double t, double offset, double velocity, double acceleration, bool join = false,
             double lim_v = std::numeric_limits<double>::infinity(),
             double lim_a = std::numeric_limits<double>::infinity(),
             double lim_j = std::numeric_limits<double>::infinity()) {
    bool under_way = active && joining;
    active = offset != 0.0 || velocity != 0.0 || acceleration != 0.0;
    if (join && under_way) {  // a re-anchor during the join: from the arm, the same bounds
      follower.reseat(t, offset, velocity, acceleration);
      follower.active = active;
      return;
    }
    if (join) {
      joining = true;
      follower.max_velocity = max_velocity;
      follower.start_acceleration = start_acceleration;
      double a = std::fabs(offset);
      double T = std::max({min_time, 1.875 * a / max_velocity,
                           std::sqrt(10.0 / std::sqrt(3.0) * a / max_acceleration)});
      follower.start(t, offset, velocity, acceleration, lim_v, lim_a, lim_j,
                     2.0 * a / (T * T));
      follower.active = active;
      return;
    }
    double a = std::fabs(offset);
    double a_vel = max_acceleration;
    joining = false;
    p0 = offset;
    v0 = velocity;
    a0 = acceleration;
    t0 = t;
    duration = std::max({min_time, 1.875 * a / max_velocity,
                         std::sqrt(10.0 / std::sqrt(3.0) * a / max_acceleration),
                         3.94 * std::fabs(velocity) / a_vel});
  }
  void apply(double t, Reference& ref) {
    if (!active) return;
    if (joining) {
      follower.apply(t, ref);
      active = follower.active;
      return;
    }
    double T = duration;
    double s = (t - t0) / T;
    if (s >= 1.0) {
      active = false;
      return;
    }
    if (s < 0.0) s = 0.0;
    double s2 = s * s;
    ref.pos += p0 * (1.0 - s2 * s * (10.0 - 15.0 * s + 6.0 * s2));
    ref.vel -= p0 / T * s2 * (30.0 - 60.0 * s + 30.0 * s2);
    ref.acc -= p0 / (T * T) * s * (60.0 - 180.0 * s + 120.0 * s2);
    ref.jerk -= p0 / (T * T * T) * (60.0 - 360.0 * s + 360.0 * s2);
    ref.snap -= p0 / (T * T * T * T) * (-360.0 + 720.0 * s);
    if (v0 != 0.0) {
      ref.pos += v0 * T * (s - s2 * s * (6.0 - 8.0 * s + 3.0 * s2));
      ref.vel += v0 * (1.0 - s2 * (18.0 - 32.0 * s + 15.0 * s2));
      ref.acc += v0 / T * s * (-36.0 + 96.0 * s - 60.0 * s2);
      ref.jerk += v0 / (T * T) * (-36.0 + 192.0 * s - 180.0 * s2);
      ref.snap += v0 / (T * T * T) * (192.0 - 360.0 * s);
    }
    if (a0 != 0.0) {
      ref.pos += a0 * T * T * 0.5 * s2 * (1.0 - 3.0 * s + 3.0 * s2 - s2 * s);
      ref.vel += a0 * T * s * (1.0 - 4.5 * s + 6.0 * s2 - 2.5 * s2 * s);
      ref.acc += a0 * (1.0 - 9.0 * s + 18.0 * s2 - 10.0 * s2 * s);
      ref.jerk += a0 / T * (-9.0 + 36.0 * s - 30.0 * s2);
      ref.snap += a0 / (T * T) * (36.0 - 60.0 * s);
    }
  }
};

// The desired link motion of A1: a table played relative to the anchor (AnchoredTrajectory
// of lbrtrack.trajectories.TabulatedTrajectory) or the live target (LiveTarget).
struct Desired {
  bool live = false;
  // table (rows of pos, vel, acc, jerk, snap at spacing dt)
  std::vector<double> table;
  std::size_t rows = 0;
  double table_dt = 1e-3, inv_table_dt = 1e3, duration = 0.0, q0 = 0.0;
  // live target
  const TargetSlot* slot = nullptr;
  double max_age = 0.05;
  double seg[5] = {-kInf, kNaN, 0.0, 0.0, 0.0};
  int seg_status = kTargetNotStarted;
  // run state
  bool started = false;
  double t_start = 0.0, offset = 0.0, theta_anchor = 0.0;
  int status = kTargetNotStarted;

  void reset_run() {
    started = false;
    t_start = offset = theta_anchor = 0.0;
    status = kTargetNotStarted;
    seg[0] = -kInf;
    seg[1] = kNaN;
    seg[2] = seg[3] = seg[4] = 0.0;
    seg_status = kTargetNotStarted;
  }

  void table_sample(double u, Reference& ref) const {
    double k = std::floor(u * inv_table_dt + 0.5);
    std::size_t i = k <= 0.0 ? 0 : (k >= double(rows - 1) ? rows - 1 : std::size_t(k));
    const double* r = &table[i * 5];
    ref.pos = r[0];
    ref.vel = r[1];
    ref.acc = r[2];
    ref.jerk = r[3];
    ref.snap = r[4];
  }

  void anchor(double t, double theta_l) {
    started = true;
    t_start = t;
    if (live) {
      theta_anchor = theta_l;
    } else {
      offset = theta_l - q0;
      status = kTargetOk;
    }
  }

  // `local` is the local clock (s) for a live target; `t` robot time.
  void sample(double t, double local, Reference& ref) {
    if (!live) {
      double t0 = started ? t_start : t;
      double u = t - t0;
      table_sample(u, ref);
      ref.pos += offset;
      status = kTargetOk;  // "done" and "ok" share code 0
      return;
    }
    int st;
    double s[5];
    if (slot && slot->read(s, st)) {
      std::copy(s, s + 5, seg);
      seg_status = st;
    }
    double t0 = seg[0], th = seg[1], om = seg[2], al = seg[3], je = seg[4];
    int code = seg_status;
    double tau = local - t0;
    if (tau <= 0.0) {
      ref.pos = th;
      ref.vel = om;
      ref.acc = al;
      ref.jerk = je;
    } else if (tau > max_age) {
      double m = t0 == -kInf ? 0.0 : max_age;
      ref.pos = th + m * (om + m * (0.5 * al + m * je / 6.0));
      ref.vel = ref.acc = ref.jerk = 0.0;
      if (t0 != -kInf) code = kTargetPublisher;
    } else {
      ref.pos = th + tau * (om + tau * (0.5 * al + tau * je / 6.0));
      ref.vel = om + tau * (al + 0.5 * tau * je);
      ref.acc = al + tau * je;
      ref.jerk = je;
    }
    ref.snap = 0.0;
    status = code;
    if (ref.pos != ref.pos && t0 == -kInf) ref.set(theta_anchor);
  }

  // False only for a live target nothing has been published to yet (live.client._published).
  bool published() const { return !live || seg[0] != -kInf; }
};

// An identification experiment on one joint (lbrtrack.identification.excitation.ExperimentRun):
// the excitation table plus an optional weak position loop, safety bounds on position,
// velocity and torque, a 0.2 s ramp to the hold after a bound trips. Log rows: t, tau_d,
// theta_m, tau_J, tau_exc, run (the restart number: a resync restarts the experiment).
struct Excitation {
  std::vector<double> table;
  int joint = 0;
  double dt = 1e-3, max_position = 0.6, max_velocity = 2.0, max_torque = 40.0;
  double kp = 0.0, kd = 0.0, alpha = 1.0;
  // bias-velocity carrier of the weak loop (WeakPositionLoop.carrier): speed, half range, gain
  double bias_v = 0.0, bias_a = 1.0, kv = 0.0;
  int n_ramp = 200;
  // run state
  double theta0 = 0.0, theta_prev = 0.0, omega = 0.0, tau = 0.0, ramp_from = 0.0;
  std::size_t k = 0;
  int ramp_i = 0;
  int reason = 0;  // 0 none, 1 position bound, 2 velocity bound
  double reason_value = 0.0, reason_t = 0.0;
  bool done = false;
  long runs = 0;

  void start(double theta_m) {
    theta0 = theta_prev = theta_m;
    omega = 0.0;
    k = 0;
    ramp_i = 0;
    ramp_from = tau = 0.0;
    reason = 0;
    done = false;
    runs += 1;
  }
  double hold(double theta) const {
    double h = -kp * (theta - theta0);
    return h > max_torque ? max_torque : (h < -max_torque ? -max_torque : h);
  }
  // The command for this cycle; `row` gets the log row when one is recorded (returns true).
  bool step(double t, double theta_m, double tau_J, double& cmd, double* row) {
    omega += alpha * ((theta_m - theta_prev) / dt - omega);
    theta_prev = theta_m;
    if (done) {
      cmd = hold(theta_m);
      return false;
    }
    if (!reason) {
      if (k >= table.size()) {
        done = true;
        cmd = hold(theta_m);
        return false;
      }
      if (std::fabs(theta_m - theta0) > max_position) {
        reason = 1;
        reason_value = theta_m - theta0;
        reason_t = t;
      } else if (std::fabs(omega) > max_velocity) {
        reason = 2;
        reason_value = omega;
        reason_t = t;
      } else {
        double ref = table[k];
        double x;
        if (bias_v > 0.0) {
          double u = std::fmod(double(k) * dt * bias_v + bias_a, 4.0 * bias_a);
          double pos, vel;
          if (u < 2.0 * bias_a) {
            pos = u - bias_a;
            vel = bias_v;
          } else {
            pos = 3.0 * bias_a - u;
            vel = -bias_v;
          }
          x = ref - kp * (theta_m - theta0 - pos) - kd * omega - kv * (omega - vel);
        } else {
          x = ref - kp * (theta_m - theta0) - kd * omega;
        }
        x = x > max_torque ? max_torque : (x < -max_torque ? -max_torque : x);
        fill(row, t, x, theta_m, tau_J, ref);
        k += 1;
        tau = x;
        cmd = x;
        return true;
      }
      ramp_from = tau;
    }
    ramp_i += 1;
    double w = double(ramp_i) / double(n_ramp);
    cmd = (1.0 - w) * ramp_from + w * hold(theta_m);
    fill(row, t, cmd, theta_m, tau_J, 0.0);
    if (ramp_i >= n_ramp) done = true;
    return true;
  }
  void fill(double* row, double t, double cmd, double theta_m, double tau_J, double exc) const {
    std::fill(row, row + kLogColumns, 0.0);
    row[0] = t;
    row[1] = cmd;
    row[2] = theta_m;
    row[3] = tau_J;
    row[4] = exc;
    row[5] = double(runs);
  }
};

// What the tracking client reads of one accepted monitoring message.
struct CycleInput {
  double t = 0.0;
  double send_period_s = 1e-3;
  int session_state = 0, quality = 0;
  const double* theta_m = nullptr;      // 7
  const double* tau_J = nullptr;        // 7, torque sign applied
  const double* commanded = nullptr;    // 7 or nullptr
  const double* ipo = nullptr;          // 7 or nullptr
  bool confirmed = true;                // the measured state is confirmed (re-anchors wait)
  const double* anchor = nullptr;       // 7: the guard's torque anchor, or nullptr (0 N m)
};

// TrackingClient / PositionClient of lbrtrack.live.client: A1 follows `desired`, A2-A7 hold.
struct TrackingCycle {
  bool position_mode = false;
  bool excite = false;
  Excitation exc;
  ControllerConfig ctrl[kJoints];
  ControllerState st[kJoints];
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
  double last_error = 0.0, q_last = 0.0;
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
  // a live target nothing was published to at the anchor; the last desired motion
  bool awaiting_target = false;
  double prev_pos = 0.0, prev_vel = 0.0, prev_acc = 0.0;
  // whole arm (lbrtrack.live.arm.ArmTrackingClient): joint i follows arm_desired[i] (A1:
  // `desired`), each with its own blend; with the gravity view the controllers see
  // tau_J - g(theta_l) and theta_m - g(theta_l)/K, g from the load data's links.
  bool arm = false;
  Desired arm_desired[kJoints];
  Blend arm_blend[kJoints];
  Reference arm_ref[kJoints];
  double arm_est[kJoints] = {}, arm_des[kJoints] = {};
  bool gravity_view = false;
  rigid::Link grav_links[kJoints];
  double gravity = 9.81;
  double view_q[kJoints] = {}, view_tj[kJoints] = {}, grav_g[kJoints] = {};
  // gain scheduling on M(q) (schedule.hpp): the scheduled joints' gains in ctrl follow the pose
  std::unique_ptr<ArmSchedule> schedule;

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

  // The bookkeeping every re-anchor ends with: the first one starts the controllers' clock.
  void anchored(double t) {
    if (std::isnan(t_active)) t_active = t;
    anchors += 1;
    need_anchor = false;
  }

  void reset_run() {
    for (int i = 1; i < kJoints; ++i) arm_desired[i].reset_run();
    for (auto& b : arm_blend) b.active = false;
    for (auto& s : st) s.reset();
    for (auto& h : holds) h.set(0.0);
    desired.reset_run();
    blend.active = false;
    need_anchor = true;
    last_t = -1.0;
    std::fill(last_q, last_q + kJoints, 0.0);
    prev_t = -1.0;
    std::fill(prev_q, prev_q + kJoints, 0.0);
    std::fill(last_tau_J, last_tau_J + kJoints, 0.0);
    held_t = -1.0;
    held_span = 0.0;
    last_error = q_last = 0.0;
    tau_sent = 0.0;
    pending_row = awaiting_target = false;
    prev_pos = prev_vel = prev_acc = 0.0;
    anchors = active_cycles = 0;
    t_active = kNaN;
    wd.reset();
  }

  // After the guard (TrackingClient.sent): each controller learns the torque that went out
  // (anti-windup), then the watchdog judges the cycle.
  void sent(double t, const double* tau) {
    bool saturated = false;
    int fault = 0;
    for (int i = 0; i < kJoints; ++i) {
      lbrtrack::sent(ctrl[i], st[i], tau[i]);
      saturated = saturated || st[i].saturated;
      fault |= st[i].fault;
    }
    watch(wd_cfg, wd, t, saturated, last_error, fault);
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

  // The cycle's row: kept until flush(), tau_sent the last torque sent until sent() says.
  void record(const double* row) {
    std::copy(row, row + kLogColumns, pending);
    pending[kLogSentColumn] = tau_sent;
    pending_row = true;
  }
  // The command as it went out (after the guard): A1's torque (0 in position mode).
  void sent(double x) {
    tau_sent = x;
    if (pending_row) pending[kLogSentColumn] = x;
  }
  void flush() {
    if (pending_row && log) log->push(pending);
    pending_row = false;
  }

  void on_active() { need_anchor = true; }
  void resync(const CycleInput& in) {
    need_anchor = true;
    if (excite) exc.start(in.theta_m[exc.joint]);
  }

  // COMMANDING_ACTIVE of an experiment: the excited joint's command, 0 N m on the others.
  void command_excitation(const CycleInput& in, double* tau) {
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

  // A2-A7's measured theta_m, tau_J and command (`tau`, or 0 N m when null) after A1's columns.
  static void fill_arm(double* row, const CycleInput& in, const double* tau) {
    for (int i = 1; i < kJoints; ++i) {
      row[kLogA1Columns + i - 1] = in.theta_m[i];
      row[kLogA1Columns + 5 + i] = in.tau_J[i];
      row[kLogA1Columns + 11 + i] = tau ? tau[i] : 0.0;
    }
  }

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

  void record_idle(const CycleInput& in, double local) {
    remember(in);
    if (arm) {
      if (gravity_view && !position_mode) {  // remember the gravity-free view (rate priming)
        gravity_free(in);
        std::copy(view_q, view_q + kJoints, last_q);
        std::copy(view_tj, view_tj + kJoints, last_tau_J);
      }
      for (int i = 0; i < kJoints; ++i)
        arm_est[i] = arm_des[i] = in.theta_m[i] - in.tau_J[i] * inv_K[i];
    }
    last_error = 0.0;
    double q0 = in.theta_m[0], tj0 = in.tau_J[0];
    double est = q0 - tj0 * inv_K[0];
    snapshot(in, 0.0, est, est, st[0].fault);
    double row[kLogColumns] = {in.t,  0.0,  q0,   tj0, est, est, 0.0, double(st[0].fault), 0.0,
                               double(in.session_state), double(in.quality), 0.0,
                               double(desired.status), 0.0, local};
    fill_arm(row, in, nullptr);
    if (arm) fill_arm_extra(row);
    record(row);
  }

  // The whole arm's A2-A7 link estimates and targets after the A1 session's columns.
  void fill_arm_extra(double* row) const {
    for (int i = 1; i < kJoints; ++i) {
      row[kLogA1SessionColumns + i - 1] = arm_est[i];
      row[kLogA1SessionColumns + 5 + i] = arm_des[i];
    }
  }

  void anchor_torque_mode(const CycleInput& in, double local) {
    double t = in.t;
    const double* q = in.theta_m;
    const double* tj = in.tau_J;
    double span = t - last_t;
    double dt = in.send_period_s;
    bool bridge = last_t >= 0.0 && 0.0 < span && span <= kMaxBridge;
    double hs = held_t >= 0.0 ? t - held_t : 0.0;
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
    if (arm) {  // ArmTrackingClient._anchor_all: each joint onto its own link estimate
      for (int i = 0; i < kJoints; ++i) {
        double anchor_i = q[i] - tj[i] * inv_K[i];
        double vel_i = bridge ? gap_rate(i, q[i], span, dt) : 0.0;
        anchor_joint(i, t, local, anchor_i, vel_i);
      }
      anchored(t);
      return;
    }
    double theta_l = q[0] - tj[0] * inv_K[0];
    double carried = bridge ? last_error : 0.0;
    double omega_l = bridge ? gap_rate(0, q[0], span, dt) : 0.0;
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
    blend.start(t, theta_l + carried - ref.pos, omega_l - ref.vel, bridge ? 0.0 : -ref.acc, join,
                ctrl[0].lim_velocity, ctrl[0].lim_acceleration, ctrl[0].lim_jerk);
    awaiting_target = !desired.published();
    anchored(t);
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

  // A re-anchor is due but the state is not confirmed: hold the last commands, log the cycle
  // (TrackingClient._hold_unconfirmed; the arm keeps its joints' last estimates and targets).
  void hold_unconfirmed(const CycleInput& in, const CycleInput& raw, double local, double* tau) {
    for (int i = 0; i < kJoints; ++i) tau[i] = st[i].tau_d;
    held_t = in.t;  // not remembered (TrackingClient._hold_unconfirmed)
    std::copy(in.theta_m, in.theta_m + kJoints, held_q);
    std::copy(in.tau_J, in.tau_J + kJoints, held_tau_J);
    double est = in.theta_m[0] - in.tau_J[0] * inv_K[0];
    snapshot(in, tau[0], est, est, st[0].fault);
    double row[kLogColumns] = {in.t,  tau[0], raw.theta_m[0], raw.tau_J[0], est, est, 0.0,
                               double(st[0].fault), 0.0, double(in.session_state),
                               double(in.quality), 1.0, double(desired.status), 0.0, local};
    fill_arm(row, arm ? raw : in, tau);
    if (arm) fill_arm_extra(row);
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

  // COMMANDING_ACTIVE in torque mode: seven torques into `tau`.
  void command_torque(const CycleInput& in, double local, double* tau) {
    if (need_anchor) {
      if (!in.confirmed) {
        hold_unconfirmed(in, in, local, tau);
        return;
      }
      anchor_torque_mode(in, local);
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

  // COMMANDING_ACTIVE in torque mode, whole arm (ArmTrackingClient.command): seven torques.
  void command_arm(const CycleInput& raw, double local, double* tau) {
    CycleInput in = raw;
    if (gravity_view) {
      gravity_free(raw);
      in.theta_m = view_q;
      in.tau_J = view_tj;
    }
    if (need_anchor) {
      if (!in.confirmed) {
        hold_unconfirmed(in, raw, local, tau);
        return;
      }
      anchor_torque_mode(in, local);
    }
    remember(in);
    double t = in.t;
    for (int i = 0; i < kJoints; ++i) sample_joint(i, t, local);
    if (schedule) schedule->apply(raw.theta_m, raw.tau_J, inv_K, st, ctrl);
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

  // COMMANDING_ACTIVE in position mode: A1's joint position into `q_cmd` (A2-A7 keep the
  // pre-filled interpolated position).
  void command_position(const CycleInput& in, double local, double* q_cmd) {
    double t = in.t;
    if (need_anchor) {
      double anchor_pos = in.ipo ? in.ipo[0] : in.theta_m[0];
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

  // Whole arm in position mode (lbrtrack.live.arm.ArmPositionClient): the last joint position
  // command of each joint (rad), held while A1's fault is latched.
  double arm_q_cmd[kJoints] = {};

  // Re-anchor the seven live targets at the robot's interpolated (commanded) position, from
  // rest (ArmPositionClient._anchor_all with zero velocities): the command never steps.
  void anchor_arm_position(const CycleInput& in, double local) {
    double t = in.t;
    for (int i = 0; i < kJoints; ++i) {
      double anchor_i = in.ipo ? in.ipo[i] : in.theta_m[i];
      anchor_joint(i, t, local, anchor_i, 0.0);
      arm_q_cmd[i] = anchor_i;
    }
    anchored(t);
  }

  // COMMANDING_ACTIVE in position mode, whole arm (ArmPositionClient._command_position): each
  // joint's desired link position from its own slot into `q_cmd`; a non-finite target on any
  // joint latches kFaultRefNonFinite on A1 and every joint holds its last command. The
  // session's guard then limits each joint's step (max_joint_velocity * dt).
  void command_arm_position(const CycleInput& in, double local, double* q_cmd) {
    if (need_anchor) anchor_arm_position(in, local);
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
};

}  // namespace lbrtrack
