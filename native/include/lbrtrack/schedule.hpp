// Gain scheduling on M(q) in the whole-arm loop: the same arithmetic, in the same order, as
// lbrtrack.control.runtime.schedule (the Python reference), so both give the same gains to the
// last bit on the same link estimates.
//
// Every commanding cycle, at the eq. 3 link estimates theta_l = theta_m - tau_J/K of the raw
// measurement moved on by `lead` seconds at the controllers' filtered motor velocities (the
// pose of the coming sample: the measurement is a sample old and the command is held over the
// next one), the diagonal M_ii of the load data's mass matrix is computed for the
// scheduled joints (one Newton-Euler column each, rigid::mass_column), clamped to the joint's
// grid, and the joint's FSF gains Cp, Cd, Ct, Cu are evaluated from the cubic spline in
// log Jl (coefficients per interval, GainSchedule.place) and put in force in the joint's run
// state (ControllerState::gains of controller.hpp), with Jl (the feedforward's inertia; FSF's
// inertial feedforward gain too). pinocchio's Model/Data split: the schedule (ArmSchedule,
// JointSchedule) and the controller configs are frozen once the session is configured; what
// changes is run state (Gains, ScheduleState). The state's memories (filters, feedforward
// lag, delay ring) are not touched: a change of gains changes the command by exactly what the
// new gains give on the same state. A non-finite link estimate or inertia keeps the last
// gains. Nothing is allocated.
#pragma once

#include <cmath>

#include "lbrtrack/controller.hpp"
#include "lbrtrack/rigid.hpp"

namespace lbrtrack {

constexpr int kMaxScheduleGrid = 257;
constexpr int kScheduleGains = 4;  // Cp, Cd, Ct, Cu

// One joint's frozen schedule (JointGainTable).
struct JointSchedule {
  bool on = false;           // this joint follows M_ii
  bool gains = false;        // Cp, Cd, Ct, Cu from the spline (FSF laws); else Jl only
  bool ff_inertial = false;  // FSF with the inertial feedforward: ff_gain = Jl
  int n = 0;                 // grid points (>= 2 when gains)
  double grid[kMaxScheduleGrid] = {};
  double log_grid[kMaxScheduleGrid] = {};
  // per interval k, per gain g: the cubic's coefficients in u = log Jl - log grid[k], highest
  // power first, at coef[k][4 g + p]
  double coef[kMaxScheduleGrid - 1][4 * kScheduleGains] = {};

  // Jl clamped to the grid.
  double clamp(double jl) const {
    double lo = grid[0], hi = grid[n - 1];
    return jl < lo ? lo : (jl > hi ? hi : jl);
  }

  // Python's bisect_right(grid, x) - 1, limited to the intervals.
  int interval(double x) const {
    int lo = 0, hi = n;
    while (lo < hi) {
      int mid = (lo + hi) / 2;
      if (x < grid[mid])
        hi = mid;
      else
        lo = mid + 1;
    }
    int k = lo - 1;
    if (k > n - 2) k = n - 2;
    if (k < 0) k = 0;
    return k;
  }

  // The gains at Jl = x (already clamped) into out[4].
  void evaluate(double x, double* out) const {
    int k = interval(x);
    double u = std::log(x) - log_grid[k];
    const double* c = coef[k];
    for (int g = 0; g < kScheduleGains; ++g) {
      const double* q = c + 4 * g;
      out[g] = ((q[0] * u + q[1]) * u + q[2]) * u + q[3];
    }
  }

  // Put the gains (and Jl) for M_ii = jl in force in `g`; false (g unchanged) for a
  // non-finite or non-positive inertia.
  bool apply(double jl, Gains& g, double& used) const {
    if (!(std::isfinite(jl) && jl > 0.0)) return false;
    double x = clamp(jl);
    if (gains) {
      double v[kScheduleGains];
      evaluate(x, v);
      g.Cp = v[0];
      g.Cd = v[1];
      g.Ct = v[2];
      g.Cu = v[3];
      if (g.gov_inv_cp != 0.0 && v[0] > 0.0) g.gov_inv_cp = 1.0 / v[0];
    }
    g.Jl = x;
    if (ff_inertial) g.ff_gain = x;
    used = x;
    return true;
  }
};

// The schedule's run state (LiveSchedule's jl, updates, held).
struct ScheduleState {
  double jl[kJoints] = {};  // the Jl in use, kg m^2 (0 until the first evaluation)
  long updates = 0;         // cycles whose gains were set
  long held = 0;            // cycles that kept the last gains (non-finite estimate)
};

// The whole arm's frozen schedule and the links M(q) is computed from (the load data's).
struct ArmSchedule {
  JointSchedule joint[kJoints];
  rigid::Link links[kJoints];
  double lead = 0.0;  // s: M(q) at theta_l + lead * omega_m (the coming sample's pose)

  // Cycle: the link estimates of the raw measurement, moved on by `lead` at the controllers'
  // filtered motor velocities of the last cycle (st) -> the scheduled joints' gains in force
  // in st[i].gains; the counts and Jl in use into `run`.
  void apply(const double* theta_m, const double* tau_J, const double* inv_K,
             ControllerState* st, ScheduleState& run) const {
    double q[kJoints];
    for (int i = 0; i < kJoints; ++i) {
      q[i] = theta_m[i] - tau_J[i] * inv_K[i];
      q[i] = q[i] + lead * st[i].omega_m;
      if (!std::isfinite(q[i])) {
        run.held += 1;
        return;
      }
    }
    rigid::M3 R[rigid::kN];
    rigid::kinematics(links, q, R);
    double col[rigid::kN];
    bool ok = true;
    for (int i = 0; i < kJoints; ++i) {
      if (!joint[i].on) continue;
      rigid::mass_column(links, R, i, col);
      ok = joint[i].apply(col[i], st[i].gains, run.jl[i]) && ok;
    }
    if (ok)
      run.updates += 1;
    else
      run.held += 1;
  }
};

// M_ii(q) of the joints in `which` (others 0) from seven links: the loop's computation (tests).
inline void mass_diagonal(const rigid::Link* links, const double* q, const bool* which,
                          double* out) {
  rigid::M3 R[rigid::kN];
  rigid::kinematics(links, q, R);
  double col[rigid::kN];
  for (int i = 0; i < rigid::kN; ++i) {
    out[i] = 0.0;
    if (!which[i]) continue;
    rigid::mass_column(links, R, i, col);
    out[i] = col[i];
  }
}

}  // namespace lbrtrack
