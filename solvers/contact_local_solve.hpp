#pragma once
// Exact solution of one contact's Coulomb problem with the others frozen, the
// kernel of nonlinear Gauss-Seidel (formulation.md §3):
//
//   u = A r + b,   r in K,  u + s in K*,  r . (u + s) = 0
//
// A: the d x d diagonal block W_aa (row-major, possibly non-symmetric); b: the
// local free velocity q_a + sum_{c != a} W_ac r_c. Three cases, tried in order:
// separation (r = 0 if b_N >= 0), sticking (u = 0, r = -A^-1 b inside K),
// sliding (u_N = 0, ||r_T|| = mu r_N, r_T opposite to u_T).
//
// 2D: closed form; sliding in either direction sigma = +-1 gives
//   r_N = -b_N / (A_NN - sigma mu A_NT),  u_T = (A_TN - sigma mu A_TT) r_N + b_T,
// valid when r_N >= 0 and sigma u_T >= 0.
// 3D: sliding parametrised by the slip direction e = (cos phi, sin phi):
//   r = r_N (1, -mu e),  r_N = -b_N / (A_N . (1, -mu e)),  u_T = r_N A_T (1, -mu e) + b_T,
// and phi solves g(phi) = u_T x e = 0 with u_T . e >= 0: Newton from the current
// slip direction, then a bracketing search over phi (robust for any A) if Newton fails.

#include "formulation/cone.hpp"
#include "solvers/options.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <limits>

namespace nscd {

// Residual of the natural map for one contact, ||r - P_K(r - (u + s))||.
template <int D>
inline double contact_residual(const double* r, const double* u, double mu) {
  double ut = (D == 2) ? std::abs(u[1]) : std::hypot(u[1], u[2]);
  double z[D];
  z[0] = r[0] - (u[0] + mu * ut);
  for (int k = 1; k < D; ++k) z[k] = r[k] - u[k];
  friction_cone_projection<D>(z, mu);
  double sq = 0.0;
  for (int k = 0; k < D; ++k) sq += (r[k] - z[k]) * (r[k] - z[k]);
  return std::sqrt(sq);
}

template <int D>
inline void local_velocity(const double* A, const double* b, const double* r, double* u) {
  for (int i = 0; i < D; ++i) {
    double acc = b[i];
    for (int j = 0; j < D; ++j) acc += A[i * D + j] * r[j];
    u[i] = acc;
  }
}

// 2D exact local solve. Writes r (2). Returns true when an exact case was found;
// false when A is degenerate and no case is consistent (r then holds the candidate
// of smallest local residual).
[[gnu::noinline]] inline bool contact_local_solve_2d(const double* A, const double* b, double mu, double* r) {
  const double a_nn = A[0], a_nt = A[1], a_tn = A[2], a_tt = A[3];
  const double bn = b[0], bt = b[1];
  // Separation.
  if (bn >= 0.0) {
    r[0] = 0.0;
    r[1] = 0.0;
    return true;
  }
  if (mu == 0.0) {  // frictionless: normal impulse only
    r[1] = 0.0;
    r[0] = a_nn > 0.0 ? -bn / a_nn : 0.0;
    return a_nn > 0.0;
  }
  const double scale = std::abs(a_nn) + std::abs(a_nt) + std::abs(a_tn) + std::abs(a_tt);
  const double tiny = 1e-14 * scale;
  // Sticking: u = 0.
  const double det = a_nn * a_tt - a_nt * a_tn;
  const bool have_stick = std::abs(det) > tiny * scale;
  double stick[2] = {0.0, 0.0};
  if (have_stick) {
    stick[0] = (-a_tt * bn + a_nt * bt) / det;
    stick[1] = (a_tn * bn - a_nn * bt) / det;
    if (stick[0] >= 0.0 && std::abs(stick[1]) <= mu * stick[0]) {
      r[0] = stick[0];
      r[1] = stick[1];
      return true;
    }
  }
  // Sliding with u_T of sign sigma, r_T = -sigma mu r_N.
  const double sigmas[2] = {1.0, -1.0};
  double slide_rn[2] = {0.0, 0.0};
  bool have_slide[2] = {false, false};
  for (int k = 0; k < 2; ++k) {
    const double sigma = sigmas[k];
    const double den = a_nn - sigma * mu * a_nt;
    if (den <= tiny) continue;
    const double rn = -bn / den;
    const double ut = (a_tn - sigma * mu * a_tt) * rn + bt;
    if (sigma * ut >= 0.0) {
      r[0] = rn;
      r[1] = -sigma * mu * rn;
      return true;
    }
    have_slide[k] = true;
    slide_rn[k] = rn;
  }
  // No consistent case (round-off at the stick-slip boundary, or a degenerate A): the
  // candidate of smallest local residual among the sticking one projected onto K, the
  // two sliding ones and r = 0. Computed only here, off the common path.
  double best[2] = {0.0, 0.0};
  double best_residual = std::numeric_limits<double>::infinity();
  auto consider = [&](const double* cand) {
    double u[2];
    local_velocity<2>(A, b, cand, u);
    const double res = contact_residual<2>(cand, u, mu);
    if (res < best_residual) {
      best_residual = res;
      best[0] = cand[0];
      best[1] = cand[1];
    }
  };
  if (have_stick) {
    friction_cone_projection<2>(stick, mu);
    consider(stick);
  }
  for (int k = 0; k < 2; ++k)
    if (have_slide[k]) {
      const double cand[2] = {slide_rn[k], -sigmas[k] * mu * slide_rn[k]};
      consider(cand);
    }
  const double zero[2] = {0.0, 0.0};
  if (contact_residual<2>(zero, b, mu) < best_residual) {
    best[0] = best[1] = 0.0;
  }
  r[0] = best[0];
  r[1] = best[1];
  return false;
}

// The parts of the 2D local solve that depend on A only, computed once per solve for
// each contact (nsgs sweeps update a contact hundreds of times with the same W_aa): the
// sticking inverse and the two sliding denominators, so that an update has no division.
struct LocalSolve2dFactors {
  double inverse[4];    // A^-1 row-major; NaN when A is singular (|det A| <= tiny * scale):
                        // the sticking candidate is then NaN and fails its test
  double slide_inv[2];  // 1 / (A_NN - sigma mu A_NT) for sigma = +1, -1 when > tiny, else 0 (unusable)
};

inline LocalSolve2dFactors local_solve_2d_factors(const double* A, double mu) {
  LocalSolve2dFactors f{};
  const double a_nn = A[0], a_nt = A[1], a_tn = A[2], a_tt = A[3];
  const double scale = std::abs(a_nn) + std::abs(a_nt) + std::abs(a_tn) + std::abs(a_tt);
  const double tiny = 1e-14 * scale;
  const double det = a_nn * a_tt - a_nt * a_tn;
  if (std::abs(det) > tiny * scale) {
    f.inverse[0] = a_tt / det;
    f.inverse[1] = -a_nt / det;
    f.inverse[2] = -a_tn / det;
    f.inverse[3] = a_nn / det;
  } else {
    for (double& x : f.inverse) x = std::numeric_limits<double>::quiet_NaN();
  }
  for (int k = 0; k < 2; ++k) {
    const double sigma = k == 0 ? 1.0 : -1.0;
    const double den = a_nn - sigma * mu * a_nt;
    f.slide_inv[k] = den > tiny ? 1.0 / den : 0.0;
  }
  return f;
}

// contact_local_solve_2d with the factors above (of the same A and mu): the same cases
// in the same order, with products by the precomputed inverses in place of the
// divisions (equal to round-off). The rare inconsistent case falls back to
// contact_local_solve_2d's search. Forced inline (and that search kept out of line):
// left to GCC's heuristics it was a call per nsgs update; inlined, the engine's shear
// steps run 10-20 % faster (docs/results/engine.md, the sweep kernels).
[[gnu::always_inline]] inline bool contact_local_solve_2d(const LocalSolve2dFactors& f, const double* A, const double* b, double mu,
                                   double* r) {
  const double bn = b[0], bt = b[1];
  if (bn >= 0.0) {
    r[0] = 0.0;
    r[1] = 0.0;
    return true;
  }
  if (mu == 0.0) {
    r[1] = 0.0;
    r[0] = A[0] > 0.0 ? -bn / A[0] : 0.0;
    return A[0] > 0.0;
  }
  const double rn = -(f.inverse[0] * bn + f.inverse[1] * bt);
  const double rt = -(f.inverse[2] * bn + f.inverse[3] * bt);
  if (rn >= 0.0 && std::abs(rt) <= mu * rn) {  // false when A is singular (NaN)
    r[0] = rn;
    r[1] = rt;
    return true;
  }
  for (int k = 0; k < 2; ++k) {
    if (!(f.slide_inv[k] > 0.0)) continue;
    const double sigma = k == 0 ? 1.0 : -1.0;
    const double rn_slide = -bn * f.slide_inv[k];
    const double ut = (A[2] - sigma * mu * A[3]) * rn_slide + bt;
    if (sigma * ut >= 0.0) {
      r[0] = rn_slide;
      r[1] = -sigma * mu * rn_slide;
      return true;
    }
  }
  return contact_local_solve_2d(A, b, mu, r);
}

namespace detail {

inline bool g_sign_change(double a, double b) { return std::isfinite(a) && std::isfinite(b) && (a == 0.0 || b == 0.0 || (a > 0.0) != (b > 0.0)); }

// Sliding state of a 3D contact for slip angle phi: fills r and returns g = u_T x e;
// `valid` says whether r_N > 0 and u_T . e >= 0.
inline double sliding_3d(const double* A, const double* b, double mu, double phi, double* r,
                         bool& valid) {
  const double c = std::cos(phi), s = std::sin(phi);
  const double dir[3] = {1.0, -mu * c, -mu * s};
  const double den = A[0] * dir[0] + A[1] * dir[1] + A[2] * dir[2];
  if (!(den > 0.0)) {
    valid = false;
    return std::numeric_limits<double>::quiet_NaN();
  }
  const double rn = -b[0] / den;
  r[0] = rn;
  r[1] = rn * dir[1];
  r[2] = rn * dir[2];
  const double ut1 = A[3] * r[0] + A[4] * r[1] + A[5] * r[2] + b[1];
  const double ut2 = A[6] * r[0] + A[7] * r[1] + A[8] * r[2] + b[2];
  valid = rn >= 0.0 && ut1 * c + ut2 * s >= 0.0;
  return ut1 * s - ut2 * c;
}

}  // namespace detail

// 3D exact local solve (up to round-off in the slip angle). Writes r (3); r on
// input is the current impulse, used to start the slip-direction Newton.
// Returns true when a consistent case was found.
inline bool contact_local_solve_3d(const double* A, const double* b, double mu, double* r,
                                   int max_iterations = 60) {
  const double bn = b[0];
  if (bn >= 0.0) {
    r[0] = r[1] = r[2] = 0.0;
    return true;
  }
  if (mu == 0.0) {
    r[1] = r[2] = 0.0;
    r[0] = A[0] > 0.0 ? -bn / A[0] : 0.0;
    return A[0] > 0.0;
  }
  // Sticking: solve A r = -b by Cramer's rule.
  const double c00 = A[4] * A[8] - A[5] * A[7];
  const double c01 = A[5] * A[6] - A[3] * A[8];
  const double c02 = A[3] * A[7] - A[4] * A[6];
  const double det = A[0] * c00 + A[1] * c01 + A[2] * c02;
  double scale = 0.0;
  for (int k = 0; k < 9; ++k) scale = std::max(scale, std::abs(A[k]));
  double rs[3] = {0.0, 0.0, 0.0};
  bool have_stick = false;
  if (std::abs(det) > 1e-13 * scale * scale * scale) {
    const double inv[9] = {c00 / det, (A[2] * A[7] - A[1] * A[8]) / det, (A[1] * A[5] - A[2] * A[4]) / det,
                           c01 / det, (A[0] * A[8] - A[2] * A[6]) / det, (A[2] * A[3] - A[0] * A[5]) / det,
                           c02 / det, (A[1] * A[6] - A[0] * A[7]) / det, (A[0] * A[4] - A[1] * A[3]) / det};
    for (int i = 0; i < 3; ++i) rs[i] = -(inv[i * 3] * b[0] + inv[i * 3 + 1] * b[1] + inv[i * 3 + 2] * b[2]);
    have_stick = true;
    if (rs[0] >= 0.0 && std::hypot(rs[1], rs[2]) <= mu * rs[0]) {
      r[0] = rs[0];
      r[1] = rs[1];
      r[2] = rs[2];
      return true;
    }
  }
  // Sliding. Start from the slip direction opposite to the current r_T, else from
  // the direction of the tangential velocity of the sticking-free trial.
  constexpr double pi = 3.14159265358979323846;
  double phi = (std::hypot(r[1], r[2]) > 0.0) ? std::atan2(-r[2], -r[1]) : std::atan2(b[2], b[1]);
  double cand[3];
  bool valid = false;
  const double gscale = std::abs(b[0]) + std::abs(b[1]) + std::abs(b[2]);
  const double gtol = 1e-14 * gscale;
  for (int it = 0; it < max_iterations; ++it) {
    const double g = detail::sliding_3d(A, b, mu, phi, cand, valid);
    if (!std::isfinite(g)) break;
    if (std::abs(g) <= gtol && valid) {
      r[0] = cand[0];
      r[1] = cand[1];
      r[2] = cand[2];
      return true;
    }
    const double h = 1e-7;
    bool vp = false, vm = false;
    double tmp[3];
    const double gp = detail::sliding_3d(A, b, mu, phi + h, tmp, vp);
    const double gm = detail::sliding_3d(A, b, mu, phi - h, tmp, vm);
    const double dg = (gp - gm) / (2.0 * h);
    if (!std::isfinite(dg) || dg == 0.0) break;
    double step = -g / dg;
    if (std::abs(step) > 0.5) step = step > 0 ? 0.5 : -0.5;
    phi += step;
    if (std::abs(step) < 1e-15 && valid) {
      r[0] = cand[0];
      r[1] = cand[1];
      r[2] = cand[2];
      return true;
    }
  }
  // Bracketing search: sample phi, bisect every sign change of g.
  // Every candidate is judged by its local residual: near the stick-slip boundary
  // round-off can make both the sticking test and the sliding sign test fail.
  constexpr int samples = 72;
  double best[3] = {0.0, 0.0, 0.0};
  double best_residual = contact_residual<3>(best, b, mu);  // r = 0 candidate
  auto consider = [&](const double* c) {
    if (!(c[0] >= 0.0) || !std::isfinite(c[1]) || !std::isfinite(c[2])) return;
    double u[3];
    local_velocity<3>(A, b, c, u);
    const double res = contact_residual<3>(c, u, mu);
    if (res < best_residual) {
      best_residual = res;
      best[0] = c[0];
      best[1] = c[1];
      best[2] = c[2];
    }
  };
  if (have_stick) {
    friction_cone_projection<3>(rs, mu);
    consider(rs);
  }
  // g is continuous where A_N . (1, -mu e) > 0 and tends to +-infinity at the edges of
  // that set: brackets are taken between samples and at the edges themselves.
  auto bracket = [&](double lo, double glo, double hi, double ghi) {
    if (detail::g_sign_change(glo, ghi)) {
      for (int it = 0; it < 200 && hi - lo > 1e-16; ++it) {
        const double mid = 0.5 * (lo + hi);
        bool v = false;
        const double gmid = detail::sliding_3d(A, b, mu, mid, cand, v);
        if (!std::isfinite(gmid)) break;
        if ((gmid > 0.0) == (glo > 0.0)) {
          lo = mid;
          glo = gmid;
        } else {
          hi = mid;
        }
      }
      bool v = false;
      detail::sliding_3d(A, b, mu, 0.5 * (lo + hi), cand, v);
      consider(cand);
    }
  };
  bool v = false;
  double prev_phi = 0.0, prev_g = detail::sliding_3d(A, b, mu, 0.0, cand, v);
  for (int k = 1; k <= samples; ++k) {
    const double ph = 2.0 * pi * k / samples;
    const double g = detail::sliding_3d(A, b, mu, ph, cand, v);
    const bool prev_finite = std::isfinite(prev_g), finite = std::isfinite(g);
    if (prev_finite && finite) {
      bracket(prev_phi, prev_g, ph, g);
    } else if (prev_finite != finite) {
      // Locate the edge of the finite set between the two samples, then bracket up to it.
      double in = prev_finite ? prev_phi : ph, out = prev_finite ? ph : prev_phi;
      for (int it = 0; it < 100 && std::abs(out - in) > 1e-15; ++it) {
        const double mid = 0.5 * (in + out);
        if (std::isfinite(detail::sliding_3d(A, b, mu, mid, cand, v))) in = mid;
        else out = mid;
      }
      const double g_edge = detail::sliding_3d(A, b, mu, in, cand, v);
      if (prev_finite) bracket(prev_phi, prev_g, in, g_edge);
      else bracket(in, g_edge, ph, g);
    }
    prev_phi = ph;
    prev_g = g;
  }
  r[0] = best[0];
  r[1] = best[1];
  r[2] = best[2];
  const double accept = 1e-10 * (gscale + scale * (std::abs(best[0]) + std::abs(best[1]) + std::abs(best[2])));
  return best_residual <= accept;
}

// Per-contact step rho of the projected local update for a step rule other than exact
// (SolverOptions::Nsgs::step_rule), from the block A = W_aa, stored in all D entries:
//   spectral: rho = 1 / lambda_max((A + A^T) / 2),  trace: rho = D / trace(A),
//   normal: rho = 1 / A_NN.
// A scalar step keeps the fixed points of r = P_K(r - rho (u + s)) the Coulomb solutions
// (-rho (u + s) in N_K(r) <=> -(u + s) in N_K(r) only for rho > 0 scalar).
// A non-positive or non-finite curvature gives rho = 0 (the contact is left as it is).
template <int D>
inline void contact_step_lengths(const double* A, NsgsStepRule rule, double* rho) {
  auto inverse = [](double x) { return (x > 0.0 && std::isfinite(x)) ? 1.0 / x : 0.0; };
  double curvature = 0.0;
  if (rule == NsgsStepRule::normal) {
    curvature = A[0];
  } else if (rule == NsgsStepRule::trace) {
    for (int i = 0; i < D; ++i) curvature += A[i * D + i];
    curvature /= D;
  } else {
    Eigen::Matrix<double, D, D> S;
    for (int i = 0; i < D; ++i)
      for (int j = 0; j < D; ++j) S(i, j) = 0.5 * (A[i * D + j] + A[j * D + i]);
    if (!S.allFinite()) {
      curvature = std::numeric_limits<double>::quiet_NaN();
    } else {
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, D, D>> eig;
      eig.computeDirect(S, Eigen::EigenvaluesOnly);
      curvature = eig.eigenvalues()(D - 1);
    }
  }
  for (int i = 0; i < D; ++i) rho[i] = inverse(curvature);
}

// `steps` projected steps of one contact's De Saxce fixed point (formulation.md §3),
//   u = A r + b,  s = (mu |u_T|, 0),  r <- P_K(r - rho * (u + s)),
// starting from and writing r (D). Its fixed points are the local Coulomb solutions.
template <int D>
inline void contact_projected_steps(const double* A, const double* b, double mu, const double* rho,
                                    int steps, double* r) {
  for (int step = 0; step < steps; ++step) {
    double u[D];
    local_velocity<D>(A, b, r, u);
    double z[D];
    if constexpr (D == 1) {
      z[0] = r[0] - rho[0] * u[0];
    } else {
      const double ut = (D == 2) ? std::abs(u[1]) : std::hypot(u[1], u[2]);
      z[0] = r[0] - rho[0] * (u[0] + mu * ut);
      for (int k = 1; k < D; ++k) z[k] = r[k] - rho[k] * u[k];
    }
    friction_cone_projection<D>(z, mu);
    for (int k = 0; k < D; ++k) r[k] = z[k];
  }
}

// Exact solution of the joint Coulomb problem of two 2D contacts a, c with all other
// contacts frozen (nsgs.pair_correlation: the two point contacts of a side-to-side
// contact, whose nearly parallel normal rows make Gauss-Seidel between them converge at
// the rate of their squared correlation):
//
//   u_p = W_pp r_p + b_p,   r_p = (r_a, r_c),   u_p = (u_a, u_c)   (4 unknowns)
//
// W_pp: the 4 x 4 block [[W_aa, W_ac], [W_ca, W_cc]] (row-major); b_p: the pair's free
// velocity (q plus the other contacts' W r). Coulomb's law in De Saxce form at both
// contacts (formulation.md §3) means each contact is in one of four states, each giving
// two linear equations:
//   separated:   r_N = 0,  r_T = 0                 valid when u_N >= 0
//   sticking:    u_N = 0,  u_T = 0                 valid when r_N >= 0, |r_T| <= mu r_N
//   sliding s:   u_N = 0,  r_T + s mu r_N = 0      valid when r_N >= 0, s u_T >= 0 (s = +-1)
// so the 16 combinations are 16 linear 4 x 4 systems (Gaussian elimination with partial
// pivoting; a pivot below 1e-12 of its row's size marks a singular combination, solved
// then for its solution closest to `current`, when it is consistent). Each
// solution is checked against its inequalities (to a relative 1e-12 of the impulses and
// velocities: a solution at a state boundary passes both neighbouring states); the valid
// one closest to `current` (Euclidean) is written to r, projected on the cones against
// that round-off. This is the enumeration of the LCP of formulation.md §3 restricted to
// two contacts (Murty 1988, Linear Complementarity, ch. 1: a complementary basis per
// state). Returns false, leaving r unchanged, when no combination is valid (round-off at
// a boundary, or no consistent system): the caller then falls back to the two point
// updates.
inline bool contact_pair_solve_2d(const double* W, const double* b, double mu_a, double mu_c, const double* current,
                                  double* r) {
  // Separated at both from zero impulses: the common case of an open pair, a valid
  // combination at distance 0, no system to solve.
  if (b[0] >= 0.0 && b[2] >= 0.0 && current[0] == 0.0 && current[1] == 0.0 && current[2] == 0.0 &&
      current[3] == 0.0) {
    for (int i = 0; i < 4; ++i) r[i] = 0.0;
    return true;
  }
  double w_scale = 0.0, b_scale = 0.0;
  for (int i = 0; i < 16; ++i) w_scale = std::max(w_scale, std::abs(W[i]));
  for (int i = 0; i < 4; ++i) b_scale = std::max(b_scale, std::abs(b[i]));
  const double mu[2] = {mu_a, mu_c};
  double best[4] = {0.0, 0.0, 0.0, 0.0};
  double best_distance = std::numeric_limits<double>::infinity();
  for (int pattern = 0; pattern < 16; ++pattern) {
    const int state[2] = {pattern & 3, pattern >> 2};  // 0 separated, 1 sticking, 2 sliding +, 3 sliding -
    double E[4][5];  // the system and its right-hand side
    for (int k = 0; k < 2; ++k) {
      const int n = 2 * k, t = n + 1;
      for (int j = 0; j < 4; ++j) {
        E[n][j] = state[k] == 0 ? (j == n ? 1.0 : 0.0) : W[n * 4 + j];
        E[t][j] = state[k] == 0 ? (j == t ? 1.0 : 0.0) : state[k] == 1 ? W[t * 4 + j] : 0.0;
      }
      E[n][4] = state[k] == 0 ? 0.0 : -b[n];
      E[t][4] = state[k] == 1 ? -b[t] : 0.0;
      if (state[k] >= 2) {
        E[t][n] = (state[k] == 2 ? 1.0 : -1.0) * mu[k];
        E[t][t] = 1.0;
      }
    }
    Eigen::Matrix4d system;  // kept for the singular case
    Eigen::Vector4d rhs;
    for (int i = 0; i < 4; ++i) {
      for (int j = 0; j < 4; ++j) system(i, j) = E[i][j];
      rhs[i] = E[i][4];
    }
    double row_size[4];
    for (int i = 0; i < 4; ++i) {
      row_size[i] = 0.0;
      for (int j = 0; j < 4; ++j) row_size[i] = std::max(row_size[i], std::abs(E[i][j]));
    }
    bool singular = false;
    for (int col = 0; col < 4 && !singular; ++col) {
      int pivot = col;
      for (int i = col + 1; i < 4; ++i)
        if (std::abs(E[i][col]) > std::abs(E[pivot][col])) pivot = i;
      if (!(std::abs(E[pivot][col]) > 1e-12 * row_size[pivot])) {
        singular = true;
        break;
      }
      if (pivot != col) {
        for (int j = 0; j < 5; ++j) std::swap(E[col][j], E[pivot][j]);
        std::swap(row_size[col], row_size[pivot]);
      }
      for (int i = col + 1; i < 4; ++i) {
        const double f = E[i][col] / E[col][col];
        for (int j = col; j < 5; ++j) E[i][j] -= f * E[col][j];
      }
    }
    double x[4];
    if (!singular) {
      for (int i = 3; i >= 0; --i) {
        double s = E[i][4];
        for (int j = i + 1; j < 4; ++j) s -= E[i][j] * x[j];
        x[i] = s / E[i][i];
      }
    } else {
      // A singular combination (the two contacts' tangential rows coincide for two
      // points on one side: W_pp has rank 3 and the split of r_T between them is free):
      // the solution of the system closest to `current`,
      //   x = current + E^T z,   (E E^T) z = e - E current
      // (x - current in the row space of E: the least-norm correction), z by Eigen's
      // pivoted LDL^T of the semi-definite E E^T, whose solve drops the zero pivots; kept
      // only when E x = e holds to 1e-10 (a consistent system).
      const Eigen::Vector4d c(current[0], current[1], current[2], current[3]);
      const Eigen::Matrix4d normal = system * system.transpose();
      const Eigen::LDLT<Eigen::Matrix4d> ldlt(normal);
      const Eigen::Vector4d solution = c + system.transpose() * ldlt.solve(rhs - system * c);
      const double size = std::sqrt(normal.diagonal().maxCoeff());
      const double mismatch = (system * solution - rhs).lpNorm<Eigen::Infinity>();
      if (!(mismatch <= 1e-10 * (size * solution.lpNorm<Eigen::Infinity>() + rhs.lpNorm<Eigen::Infinity>())))
        continue;
      for (int i = 0; i < 4; ++i) x[i] = solution[i];
    }
    double u[4], r_scale = 0.0;
    for (int i = 0; i < 4; ++i) {
      u[i] = b[i];
      for (int j = 0; j < 4; ++j) u[i] += W[i * 4 + j] * x[j];
      r_scale = std::max(r_scale, std::abs(x[i]));
    }
    if (!std::isfinite(r_scale)) continue;
    const double tol_r = 1e-12 * r_scale, tol_u = 1e-12 * (b_scale + w_scale * r_scale);
    bool valid = true;
    for (int k = 0; k < 2 && valid; ++k) {
      const int n = 2 * k, t = n + 1;
      switch (state[k]) {
        case 0: valid = u[n] >= -tol_u; break;
        case 1: valid = x[n] >= -tol_r && std::abs(x[t]) <= mu[k] * x[n] + tol_r; break;
        case 2: valid = x[n] >= -tol_r && u[t] >= -tol_u; break;
        default: valid = x[n] >= -tol_r && u[t] <= tol_u; break;
      }
    }
    if (!valid) continue;
    double distance = 0.0;
    for (int i = 0; i < 4; ++i) distance += (x[i] - current[i]) * (x[i] - current[i]);
    if (distance < best_distance) {
      best_distance = distance;
      for (int i = 0; i < 4; ++i) best[i] = x[i];
    }
  }
  if (!std::isfinite(best_distance)) return false;
  friction_cone_projection<2>(best, mu_a);
  friction_cone_projection<2>(best + 2, mu_c);
  for (int i = 0; i < 4; ++i) r[i] = best[i];
  return true;
}

}  // namespace nscd
