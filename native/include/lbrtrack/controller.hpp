// The run-time tracking controllers of Sec. V (eq. 11-14) and the model-based extension, one
// joint each: the same arithmetic, in the same order, as lbrtrack.control.runtime (the Python
// reference), so both give the same tau_d to the last bit on the same inputs.
//
//   tau_d = Cp (theta_m,des - theta_m) + Cd (omega_m,des - omega_m)
//         + Ct (tau_J,des - tau_J) - Cu (tau_J_dot,des - tau_J_dot) + tau_ff
//
// clamped to +-torque and slew-limited. A desired state that is non-finite or outside the
// limits latches a fault and the joint holds at its link estimate (eq. 3).
// Anti-windup (lbrtrack.control.runtime.controller, "Saturation"): a command limited by the
// clamp, the slew or the FRI guard (sent()) is absorbed into the governed offset gov_pos of
// the desired motor position, gov_pos += (tau_sent - u) / Cp, which returns to zero as a
// critically damped second-order motion once the command is free again.
// ControllerConfig is the immutable description (filled from the frozen Python dataclass),
// ControllerState the run state; step() allocates nothing. The gains in force (Gains: Cp, Cd,
// Ct, Cu, the feedforward's Jl, FSF's ff_gain, the back-calculation's 1/Cp) are run state too,
// as pinocchio keeps Data apart from Model: set from the description by design_gains(), moved
// by a gain schedule (schedule.hpp) every cycle, kept by reset(); the config is never written
// while a session runs (lbrtrack.control.runtime.ControllerState, the same fields).
//
// Ripple compensation (ripple_mode, lbrtrack.control.runtime.controller): 1 = position-indexed
// feedforward evaluated at theta_m + omega_m * horizon through the eq. 6 lag, 2 = spatial LMS
// notch on tau_J with sin/cos(k_h theta_m) references.
#pragma once

#include <cmath>

#include "lbrtrack/vocabulary.hpp"  // Law, the kFault* bits (src/lbrtrack/core/vocabulary.py)

namespace lbrtrack {

constexpr int kMaxDelay = 100;
constexpr int kMaxRippleHarmonics = 8;
// limited cycles in a row before the governed offset absorbs (RECOVERY_ONSET_CYCLES)
constexpr int kRecoveryOnsetCycles = 4;

struct Reference {
  double pos = 0.0, vel = 0.0, acc = 0.0, jerk = 0.0, snap = 0.0;
  void set(double p) {
    pos = p;
    vel = acc = jerk = snap = 0.0;
  }
};

struct ControllerConfig {
  int law = kFSF;
  double Jc = 1.0, bc = 1.0, Jl = 1.0, bl = 0.0, K = 1.0;
  double Cp = 0.0, Cd = 0.0, Ct = 0.0, Cu = 0.0;
  double alpha_v = 1.0, alpha_t = 1.0, inv_dt = 1000.0, inv_K = 1.0, slew = 1.0;
  double lim_position = 1.0, lim_velocity = 1.0, lim_acceleration = 1.0, lim_jerk = 1.0,
         lim_snap = 1.0, lim_torque = 1.0;
  int ff_mode = kFFInertial;
  double lim_torque_rate = 1.0;  // N m/s (the re-anchor's bound on the measured torque rate)
  double ff_gain = 0.0;  // FSF: Jl (inertial feedforward) or 0
  // model-following: internal joint x' = Ad x + Bu u + Bw w (row-major), gains Kx
  double mf_Ad[16] = {}, mf_Bu[4] = {}, mf_Bw[4] = {}, mf_K[4] = {};
  // model-based: friction f(v) = (fc + fd exp(-v^2 inv_vs2)) tanh(v inv_eps) + bv v
  double fc = 0.0, fd = 0.0, inv_vs2 = 1.0, inv_eps = 1.0, bv = 0.0;
  double beta = 0.0, lead = 0.0, k_bc = 0.0;
  int delay = 0;
  // ripple compensation: mode 0 none, 1 feedforward, 2 spatial notch
  int ripple_mode = 0, ripple_n = 0;
  double ripple_k[kMaxRippleHarmonics] = {}, ripple_a[kMaxRippleHarmonics] = {},
         ripple_p[kMaxRippleHarmonics] = {};
  double ripple_horizon = 0.0, ripple_lag = 0.0, notch_mu = 0.0, notch_alpha = 0.0,
         notch_min_rate = 0.0;
  // governed offset (recovery): 1/Cp (0: off), w^2 dt, 2 w dt, dt
  // an offset within +-gov_lin returns at the loop's bandwidth (gov_w2dt_hi, gov_2wdt_hi)
  double gov_inv_cp = 0.0, gov_w2dt = 0.0, gov_2wdt = 0.0, gov_dt = 0.0, gov_lin = 0.0,
         gov_w2dt_hi = 0.0, gov_2wdt_hi = 0.0;
};

// The gains in force of one joint (ControllerState::gains): the design's (design_gains) or a
// gain schedule's.
struct Gains {
  double Cp = 0.0, Cd = 0.0, Ct = 0.0, Cu = 0.0;  // N m/rad, N m s/rad, 1, s
  double Jl = 1.0;                                 // the feedforward's link inertia, kg m^2
  double ff_gain = 0.0;                            // FSF's inertial feedforward gain, kg m^2
  double gov_inv_cp = 0.0;                         // 1/Cp of the back-calculation (0: off)
};

// The description's design gains (what a run starts from).
inline Gains design_gains(const ControllerConfig& c) {
  Gains g;
  g.Cp = c.Cp;
  g.Cd = c.Cd;
  g.Ct = c.Ct;
  g.Cu = c.Cu;
  g.Jl = c.Jl;
  g.ff_gain = c.ff_gain;
  g.gov_inv_cp = c.gov_inv_cp;
  return g;
}

struct ControllerState {
  Gains gains;  // in force; not touched by reset()
  double t = 0.0;
  bool primed = false;
  double theta_m_prev = 0.0, tau_J_prev = 0.0;
  double omega_m = 0.0, tau_J_dot = 0.0, theta_l_est = 0.0;
  double theta_m_des = 0.0, omega_m_des = 0.0, tau_J_des = 0.0, tau_J_dot_des = 0.0;
  double tau_ff = 0.0, tau_d = 0.0;
  int fault = 0;
  long bad_samples = 0, steps = 0;
  double ff_state = 0.0;
  bool ff_primed = false;
  int history_index = 0;
  bool des_primed = false;
  double des_omega_f = 0.0, des_tau_dot_f = 0.0;
  Reference hold;
  double notch[2 * kMaxRippleHarmonics] = {};
  double notch_lp = 0.0, ripple_ff = 0.0;
  bool notch_primed = false;
  double gov_pos = 0.0, gov_vel = 0.0, u = 0.0;
  bool saturated = false;
  long sat_run = 0;
  double h_theta[kMaxDelay + 1], h_omega[kMaxDelay + 1], h_tau[kMaxDelay + 1],
      h_tau_dot[kMaxDelay + 1];
  // model-following feedforward (feedforward.hpp)
  double ff_x[4] = {}, ff_u = 0.0;
  long ff_limited = 0, mf_steps = 0;
  bool mf_primed = false;
  double mf_omega = 0.0, mf_tau_dot = 0.0, mf_theta_prev = 0.0, mf_tau_prev = 0.0;

  void reset() {
    t = 0.0;
    primed = false;
    theta_m_prev = tau_J_prev = omega_m = tau_J_dot = theta_l_est = 0.0;
    theta_m_des = omega_m_des = tau_J_des = tau_J_dot_des = tau_ff = tau_d = 0.0;
    fault = 0;
    bad_samples = steps = 0;
    ff_state = 0.0;
    ff_primed = false;
    history_index = 0;
    des_primed = false;
    des_omega_f = des_tau_dot_f = 0.0;
    notch_lp = ripple_ff = 0.0;
    notch_primed = false;
    gov_pos = gov_vel = u = 0.0;
    saturated = false;
    sat_run = 0;
    for (double& v : notch) v = 0.0;
    for (double& v : ff_x) v = 0.0;
    ff_u = 0.0;
    ff_limited = mf_steps = 0;
    mf_primed = false;
    mf_omega = mf_tau_dot = mf_theta_prev = mf_tau_prev = 0.0;
    hold.set(0.0);
  }
};

inline void latch(const ControllerConfig& c, ControllerState& s, int code, double theta_m,
                  double tau_J) {
  s.fault = code;
  double hold = theta_m - tau_J * c.inv_K;
  double pmax = c.lim_position;
  hold = hold > pmax ? pmax : (hold < -pmax ? -pmax : hold);
  s.hold.set(hold);
}

// The spatial notch: tau_J without its motor-position-periodic part (same order as Python).
inline double notch_filter(const ControllerConfig& c, ControllerState& s, double theta_m,
                           double tau_J) {
  if (s.notch_primed) {
    s.notch_lp += c.notch_alpha * (tau_J - s.notch_lp);
  } else {
    s.notch_lp = tau_J;
    s.notch_primed = true;
  }
  double est = 0.0;
  for (int h = 0; h < c.ripple_n; ++h) {
    double x = c.ripple_k[h] * theta_m;
    est += s.notch[2 * h] * std::sin(x) + s.notch[2 * h + 1] * std::cos(x);
  }
  double w = s.omega_m;
  if (w < 0.0) w = -w;
  if (w * c.ripple_k[0] > c.notch_min_rate) {
    double g = c.notch_mu * (tau_J - s.notch_lp - est);
    for (int h = 0; h < c.ripple_n; ++h) {
      double x = c.ripple_k[h] * theta_m;
      s.notch[2 * h] += g * std::sin(x);
      s.notch[2 * h + 1] += g * std::cos(x);
    }
  }
  return tau_J - est;
}

// The ripple the joint feels over the coming sample, as a tau_d (N m).
inline double ripple_feedforward(const ControllerConfig& c, const ControllerState& s,
                                 double theta_m) {
  double w = s.omega_m;
  double th = theta_m + w * c.ripple_horizon;
  double wl = w * c.ripple_lag;
  double ff = 0.0;
  for (int h = 0; h < c.ripple_n; ++h) {
    double k = c.ripple_k[h];
    double psi = k * th + c.ripple_p[h];
    double x = k * wl;
    ff += c.ripple_a[h] * (std::sin(psi) - x * std::cos(psi)) / (1.0 + x * x);
  }
  return ff;
}

}  // namespace lbrtrack

#include "lbrtrack/feedforward.hpp"

namespace lbrtrack {

inline void desired(const ControllerConfig& c, ControllerState& s, const Reference& ref) {
  if (c.ff_mode == kFFModel) {
    model_desired(c, s, ref);
    return;
  }
  if (c.ff_mode == kFFFollowing) {
    following_desired(c, s, ref);
    return;
  }
  switch (c.law) {
    case kPDInertial:
      s.theta_m_des = ref.pos;
      s.omega_m_des = ref.vel;
      s.tau_J_des = 0.0;
      s.tau_J_dot_des = 0.0;
      s.tau_ff = c.ff_mode ? s.gains.Jl * ref.acc : 0.0;
      return;
    default: {  // pd-stiffness, fsf (and model-based with none/inertial)
      double jl = s.gains.Jl;
      double tau = jl * ref.acc + c.bl * ref.vel;
      double tau_dot = jl * ref.jerk + c.bl * ref.acc;
      s.tau_J_des = tau;
      s.tau_J_dot_des = tau_dot;
      s.theta_m_des = ref.pos + tau * c.inv_K;
      s.omega_m_des = ref.vel + tau_dot * c.inv_K;
      if (c.law == kPDStiffness)
        s.tau_ff = c.ff_mode ? jl * ref.acc : 0.0;
      else
        s.tau_ff = s.gains.ff_gain * ref.acc;
      return;
    }
  }
}

// One control cycle: measurements (rad, N m) and the desired link motion -> tau_d (N m).
inline double step(const ControllerConfig& c, ControllerState& s, double t, double theta_m,
                   double tau_J, const Reference& ref) {
  s.t = t;
  s.steps += 1;
  if (std::isfinite(theta_m) && std::isfinite(tau_J)) {
    if (s.primed) {
      double a = c.alpha_v;
      s.omega_m += a * ((theta_m - s.theta_m_prev) * c.inv_dt - s.omega_m);
      a = c.alpha_t;
      if (c.ripple_mode == 2) tau_J = notch_filter(c, s, theta_m, tau_J);
      s.tau_J_dot += a * ((tau_J - s.tau_J_prev) * c.inv_dt - s.tau_J_dot);
    } else {
      s.primed = true;
    }
    s.theta_m_prev = theta_m;
    s.tau_J_prev = tau_J;
  } else {
    theta_m = s.theta_m_prev;
    tau_J = s.tau_J_prev;
    s.bad_samples += 1;
    if (!s.fault)
      latch(c, s, kFaultMeasurement, theta_m, tau_J);
    else
      s.fault |= kFaultMeasurement;
  }
  s.theta_l_est = theta_m - tau_J * c.inv_K;

  int code = 0;
  if (!std::isfinite(ref.pos + ref.vel + ref.acc + ref.jerk + ref.snap)) {
    code = kFaultRefNonFinite;
  } else {
    if (ref.pos > c.lim_position || ref.pos < -c.lim_position) code = kFaultRefPosition;
    if (ref.vel > c.lim_velocity || ref.vel < -c.lim_velocity) code |= kFaultRefVelocity;
    if (std::fabs(ref.acc) > c.lim_acceleration || std::fabs(ref.jerk) > c.lim_jerk ||
        std::fabs(ref.snap) > c.lim_snap)
      code |= kFaultRefAcceleration;
  }
  if (code) {
    s.bad_samples += 1;
    if (!s.fault)
      latch(c, s, code, theta_m, tau_J);
    else
      s.fault |= code;
  }
  desired(c, s, s.fault ? s.hold : ref);

  const Gains& k = s.gains;
  double tau = k.Cp * (s.theta_m_des + s.gov_pos - theta_m) +
               k.Cd * (s.omega_m_des + s.gov_vel - s.omega_m) +
               k.Ct * (s.tau_J_des - tau_J) - k.Cu * (s.tau_J_dot_des - s.tau_J_dot) + s.tau_ff;
  if (c.ripple_mode == 1) {
    double ff = ripple_feedforward(c, s, theta_m);
    s.ripple_ff = ff;
    tau -= ff;
  }
  double u = tau;
  s.u = u;
  double tmax = c.lim_torque;
  if (tau > tmax)
    tau = tmax;
  else if (tau < -tmax)
    tau = -tmax;
  double prev = s.tau_d;
  double ds = c.slew;
  if (tau > prev + ds)
    tau = prev + ds;
  else if (tau < prev - ds)
    tau = prev - ds;
  s.tau_d = tau;
  if (tau != u) {
    s.saturated = true;
    s.sat_run += 1;
    if (s.sat_run > kRecoveryOnsetCycles) s.gov_pos += (tau - u) * k.gov_inv_cp;
  } else {
    s.saturated = false;
    s.sat_run = 0;
    double g = s.gov_pos, v = s.gov_vel;
    if (g != 0.0 || v != 0.0) {
      if (-c.gov_lin <= g && g <= c.gov_lin)
        v -= c.gov_w2dt_hi * g + c.gov_2wdt_hi * v;
      else
        v -= c.gov_w2dt * g + c.gov_2wdt * v;
      s.gov_vel = v;
      s.gov_pos = g + v * c.gov_dt;
    }
  }
  return tau;
}

// The torque actually sent this cycle (after the FRI guard): a difference from the law's
// command is absorbed into the governed offset and the slew limiter continues from it.
inline void sent(const ControllerConfig&, ControllerState& s, double tau_sent) {
  double d = tau_sent - s.tau_d;
  if (d != 0.0 && std::isfinite(tau_sent)) {
    s.gov_pos += d * s.gains.gov_inv_cp;
    s.tau_d = tau_sent;
    s.saturated = true;
  }
}

}  // namespace lbrtrack
