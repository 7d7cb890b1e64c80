// Rigid-body terms of a seven-joint serial arm from its links' inertial data (the robot
// model's joint placements, axes, masses, centres of mass and inertias, as pinocchio reads
// them from the URDF): joint-frame kinematics, recursive Newton-Euler (M(q) qdd + C qd + g(q))
// and the columns of M(q). Shared by the coupled arm emulator (arm.cpp) and the arm tracking
// loop's gravity view (tracking.hpp). SI units; nothing is allocated.
#pragma once

#include <cmath>
#include <cstring>

namespace lbrtrack::rigid {

constexpr int kN = 7;

struct V3 {
  double x, y, z;
};
inline V3 add(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline V3 scale(V3 a, double s) { return {a.x * s, a.y * s, a.z * s}; }
inline V3 cross(V3 a, V3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
struct M3 {
  double m[9];
};
inline V3 mul(const M3& R, V3 v) {
  return {R.m[0] * v.x + R.m[1] * v.y + R.m[2] * v.z, R.m[3] * v.x + R.m[4] * v.y + R.m[5] * v.z,
          R.m[6] * v.x + R.m[7] * v.y + R.m[8] * v.z};
}
inline V3 mulT(const M3& R, V3 v) {
  return {R.m[0] * v.x + R.m[3] * v.y + R.m[6] * v.z, R.m[1] * v.x + R.m[4] * v.y + R.m[7] * v.z,
          R.m[2] * v.x + R.m[5] * v.y + R.m[8] * v.z};
}
inline M3 matmul(const M3& A, const M3& B) {
  M3 C;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      C.m[3 * i + j] = A.m[3 * i] * B.m[j] + A.m[3 * i + 1] * B.m[3 + j] + A.m[3 * i + 2] * B.m[6 + j];
  return C;
}
// rotation by angle q about the unit axis a (Rodrigues)
inline M3 axis_rotation(V3 a, double q) {
  double c = std::cos(q), s = std::sin(q), t = 1.0 - c;
  return {{t * a.x * a.x + c, t * a.x * a.y - s * a.z, t * a.x * a.z + s * a.y,
           t * a.x * a.y + s * a.z, t * a.y * a.y + c, t * a.y * a.z - s * a.x,
           t * a.x * a.z - s * a.y, t * a.y * a.z + s * a.x, t * a.z * a.z + c}};
}

struct Link {
  V3 p;      // joint origin in the parent frame, m
  M3 R0;     // joint frame rotation in the parent frame at q = 0
  V3 axis;   // unit axis in the joint frame
  double m;  // kg
  V3 c;      // centre of mass in the joint frame, m
  M3 I;      // inertia about the centre of mass, joint frame, kg m^2
};

// Joint frame orientations in their parents' frames at q.
inline void kinematics(const Link* links, const double* q, M3* R) {
  for (int i = 0; i < kN; ++i) R[i] = matmul(links[i].R0, axis_rotation(links[i].axis, q[i]));
}

// The backward pass of recursive Newton-Euler: each link's force F and moment Nn (about its
// centre of mass, in its own frame) summed from the tip down, projected on each joint axis.
inline void backward_pass(const Link* links, const M3* R, const V3* F, const V3* Nn, double* tau) {
  V3 f{0, 0, 0}, n{0, 0, 0};
  for (int i = kN - 1; i >= 0; --i) {
    const Link& L = links[i];
    V3 fi = add(F[i], f);
    V3 ni = add(add(Nn[i], n), cross(L.c, F[i]));
    if (i + 1 < kN) ni = add(ni, cross(links[i + 1].p, f));
    tau[i] = dot(L.axis, ni);
    f = mul(R[i], fi);  // into the parent frame
    n = mul(R[i], ni);
  }
}

// Joint torques tau = M(q) qdd + C(q, qd) qd + grav * g(q) by recursive Newton-Euler, with the
// orientations R from kinematics(q). Base linear acceleration (0, 0, grav): gravity -grav z.
inline void rnea(const Link* links, const M3* R, const double* qd, const double* qdd, double grav,
          double* tau) {
  V3 F[kN], Nn[kN];
  V3 wp{0, 0, 0}, ap{0, 0, 0}, lp{0, 0, grav};
  for (int i = 0; i < kN; ++i) {
    const Link& L = links[i];
    V3 lin = add(lp, add(cross(ap, L.p), cross(wp, cross(wp, L.p))));
    V3 wpi = mulT(R[i], wp);
    V3 wi = add(wpi, scale(L.axis, qd[i]));
    V3 ai = add(add(mulT(R[i], ap), scale(L.axis, qdd[i])), cross(wpi, scale(L.axis, qd[i])));
    V3 li = mulT(R[i], lin);
    V3 ac = add(li, add(cross(ai, L.c), cross(wi, cross(wi, L.c))));
    F[i] = scale(ac, L.m);
    Nn[i] = add(mul(L.I, ai), cross(wi, mul(L.I, wi)));
    wp = wi;
    ap = ai;
    lp = li;
  }
  backward_pass(links, R, F, Nn, tau);
}

// Column j of M(q): the torques of a unit acceleration of joint j at rest without gravity (the
// links before j do not move, so the forward pass starts at j and carries no velocity terms).
inline void mass_column(const Link* links, const M3* R, int j, double* col) {
  V3 F[kN], Nn[kN];
  V3 ap{0, 0, 0}, lp{0, 0, 0};
  for (int i = 0; i < j; ++i) F[i] = Nn[i] = V3{0, 0, 0};
  for (int i = j; i < kN; ++i) {
    const Link& L = links[i];
    V3 ai = mulT(R[i], ap);
    if (i == j) ai = add(ai, L.axis);
    V3 li = i == j ? V3{0, 0, 0} : mulT(R[i], add(lp, cross(ap, L.p)));
    F[i] = scale(add(li, cross(ai, L.c)), L.m);
    Nn[i] = mul(L.I, ai);
    ap = ai;
    lp = li;
  }
  backward_pass(links, R, F, Nn, col);
}

// One link from a row of 28 numbers: joint origin (3), joint rotation at q = 0 (9, row-major),
// axis (3), mass, centre of mass (3), inertia about it (9) (lbrtrack.simulation.coupled).
inline Link link_from_row(const double* r) {
  Link L;
  L.p = {r[0], r[1], r[2]};
  std::memcpy(L.R0.m, r + 3, 9 * sizeof(double));
  L.axis = {r[12], r[13], r[14]};
  L.m = r[15];
  L.c = {r[16], r[17], r[18]};
  std::memcpy(L.I.m, r + 19, 9 * sizeof(double));
  return L;
}

// g(q): the joint torques that hold the arm still against gravity (N m), gravity `grav`
// m/s^2 along -z of the base (rnea at rest).
inline void gravity_torques(const Link* links, double grav, const double* q, double* g) {
  M3 R[kN];
  kinematics(links, q, R);
  const double zero[kN] = {0, 0, 0, 0, 0, 0, 0};
  rnea(links, R, zero, zero, grav, g);
}

}  // namespace lbrtrack::rigid
