// The reference feedforward of every tracking law (lbrtrack.control.runtime.feedforward, the
// Python reference): the same arithmetic in the same order, so both paths give the same
// desired states and tau_ff to the last bit.
//
//   model            the series-elastic inverse of the identified joint (Table I, eq. 1-8):
//                    tau_J,des = Jl q'' + f(q'), theta_m,des = q + tau_J,des/K,
//                    tau_ff = tau_J,des + Jc K/(bc s + K) theta_m,des'' (half a sample ahead),
//                    desired rates through the measurement lag, states delayed by `delay`.
//   model-following  the inverse drives an internal copy of the joint (exact ZOH, link friction
//                    beyond bl as a held input) closed by u = u_inv + Kx (x_ref - x), u clamped
//                    to the torque limit and slew-limited (ff_limited counts the cycles cut);
//                    the feedback tracks the internal joint's measurable states, tau_ff = u.
// Included by controller.hpp after ControllerConfig / ControllerState; allocates nothing.
#pragma once

#include <cmath>

namespace lbrtrack {

struct Inverse {
  double tau, tau_dot, theta, omega, tau_ff;
};

// The series-elastic inverse at ref (filter memories in s.des_*, lag state in s.ff_state).
inline Inverse model_inverse(const ControllerConfig& c, ControllerState& s, const Reference& ref) {
  double v = ref.vel, a = ref.acc, j = ref.jerk;
  double ivs2 = c.inv_vs2, ie = c.inv_eps;
  double de = c.fd * std::exp(-v * v * ivs2);
  double g = c.fc + de;
  double g1 = -2.0 * v * ivs2 * de;
  double g2 = de * (4.0 * v * v * ivs2 * ivs2 - 2.0 * ivs2);
  double h = std::tanh(v * ie);
  double h1 = (1.0 - h * h) * ie;
  double h2 = -2.0 * h * h1 * ie;
  double f1 = g1 * h + g * h1 + c.bv;
  double f2 = g2 * h + 2.0 * g1 * h1 + g * h2;
  double jl = s.gains.Jl;  // in force (a gain schedule moves it)
  double tau = jl * a + g * h + c.bv * v;
  double tau_dot = jl * j + f1 * a;
  double tau_ddot = jl * ref.snap + f2 * a * a + f1 * j;
  double ik = c.inv_K;
  double theta_des = ref.pos + tau * ik;
  double hl = c.lead;
  double omega_raw = v + tau_dot * ik - hl * (a + tau_ddot * ik);
  double tau_dot_raw = tau_dot - hl * tau_ddot;
  if (s.des_primed) {
    s.des_omega_f += c.alpha_v * (omega_raw - s.des_omega_f);
    s.des_tau_dot_f += c.alpha_t * (tau_dot_raw - s.des_tau_dot_f);
  } else {
    s.des_primed = true;
    s.des_omega_f = omega_raw;
    s.des_tau_dot_f = tau_dot_raw;
  }
  double target = c.Jc * (a + tau_ddot * ik);
  if (s.ff_primed) {
    s.ff_state += c.beta * (target - s.ff_state);
  } else {
    s.ff_state = target;
    s.ff_primed = true;
  }
  double tau_ff = tau + hl * tau_dot + s.ff_state + hl * c.k_bc * (target - s.ff_state);
  return Inverse{tau, tau_dot, theta_des, v + tau_dot * ik, tau_ff};
}

// The feedback's desired states: those of `delay` cycles ago (ring buffer h_*).
inline void delayed_desired(const ControllerConfig& c, ControllerState& s, double theta,
                            double omega, double tau, double tau_dot) {
  if (c.delay == 0) {
    s.tau_J_des = tau;
    s.tau_J_dot_des = tau_dot;
    s.theta_m_des = theta;
    s.omega_m_des = omega;
    return;
  }
  int i = s.history_index;
  int n = c.delay + 1;
  if (s.steps <= 1) {
    for (int k = 0; k < n; ++k) {
      s.h_theta[k] = theta;
      s.h_omega[k] = omega;
      s.h_tau[k] = tau;
      s.h_tau_dot[k] = tau_dot;
    }
  }
  s.h_theta[i] = theta;
  s.h_omega[i] = omega;
  s.h_tau[i] = tau;
  s.h_tau_dot[i] = tau_dot;
  i += 1;
  if (i == n) i = 0;
  s.history_index = i;
  s.theta_m_des = s.h_theta[i];
  s.omega_m_des = s.h_omega[i];
  s.tau_J_des = s.h_tau[i];
  s.tau_J_dot_des = s.h_tau_dot[i];
}

inline void model_desired(const ControllerConfig& c, ControllerState& s, const Reference& ref) {
  Inverse inv = model_inverse(c, s, ref);
  delayed_desired(c, s, inv.theta, s.des_omega_f, inv.tau, s.des_tau_dot_f);
  s.tau_ff = inv.tau_ff;
}

inline void following_desired(const ControllerConfig& c, ControllerState& s,
                              const Reference& ref) {
  Inverse inv = model_inverse(c, s, ref);
  const double* ad = c.mf_Ad;
  const double* bu = c.mf_Bu;
  const double* bw = c.mf_Bw;
  const double* kx = c.mf_K;
  double* x = s.ff_x;
  double p_r = c.Jc * inv.omega - c.bc * c.inv_K * (inv.tau_ff - inv.tau);
  if (!s.mf_primed) {
    s.mf_primed = true;
    x[0] = inv.theta;
    x[1] = p_r;
    x[2] = ref.pos;
    x[3] = ref.vel;
    s.ff_u = inv.tau_ff;
  }
  double x0 = x[0], x1 = x[1], x2 = x[2], x3 = x[3];
  double u = inv.tau_ff + (kx[0] * (inv.theta - x0) + kx[1] * (p_r - x1) +
                           kx[2] * (ref.pos - x2) + kx[3] * (ref.vel - x3));
  bool limited = false;
  double tmax = c.lim_torque;
  if (u > tmax) {
    u = tmax;
    limited = true;
  } else if (u < -tmax) {
    u = -tmax;
    limited = true;
  }
  double prev = s.ff_u;
  double ds = c.slew;
  if (u > prev + ds) {
    u = prev + ds;
    limited = true;
  } else if (u < prev - ds) {
    u = prev - ds;
    limited = true;
  }
  if (limited) s.ff_limited += 1;
  s.ff_u = u;
  double tj = c.K * (x0 - x2);
  if (s.mf_steps) {
    s.mf_omega += c.alpha_v * ((x0 - s.mf_theta_prev) * c.inv_dt - s.mf_omega);
    s.mf_tau_dot += c.alpha_t * ((tj - s.mf_tau_prev) * c.inv_dt - s.mf_tau_dot);
  } else {
    s.mf_omega = inv.omega;
    s.mf_tau_dot = inv.tau_dot;
  }
  s.mf_steps += 1;
  s.mf_theta_prev = x0;
  s.mf_tau_prev = tj;
  delayed_desired(c, s, x0, s.mf_omega, tj, s.mf_tau_dot);
  s.tau_ff = u;
  double de = c.fd * std::exp(-x3 * x3 * c.inv_vs2);
  double w = -((c.fc + de) * std::tanh(x3 * c.inv_eps) + (c.bv - c.bl) * x3);
  x[0] = ad[0] * x0 + ad[1] * x1 + ad[2] * x2 + ad[3] * x3 + bu[0] * u + bw[0] * w;
  x[1] = ad[4] * x0 + ad[5] * x1 + ad[6] * x2 + ad[7] * x3 + bu[1] * u + bw[1] * w;
  x[2] = ad[8] * x0 + ad[9] * x1 + ad[10] * x2 + ad[11] * x3 + bu[2] * u + bw[2] * w;
  x[3] = ad[12] * x0 + ad[13] * x1 + ad[14] * x2 + ad[15] * x3 + bu[3] * u + bw[3] * w;
}

}  // namespace lbrtrack
