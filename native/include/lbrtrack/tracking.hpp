// What the joints are asked to do and the pieces every command mode's cycle is built from
// (lbrtrack.live.desired, lbrtrack.live.client and lbrtrack.live.arm, the Python reference): a
// trajectory table played relative to the arm or a live target read from a lock-free slot, the
// bumpless re-anchoring blend, an identification experiment's excitation, the session log
// written into a preallocated ring, and what a cycle reads of one monitoring message. The
// cycles themselves, one type per command mode, are in cycles.hpp.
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

}  // namespace lbrtrack
