#pragma once
// The one error measure every backend reports (formulation.md §4).
//
//   F(r)   = r - P_K( r - (u + s) )          natural map, s_a = (mu_a ||u_T,a||, 0, ...)
//   err(r) = ||F||_2 / max(||q||, ||r||, ||u||)   (unnormalised when that max < eps)
//
// plus the per-contact maximum of ||F_a||_2 (a small 2-norm can hide one bad
// contact) and, for global problems, ||M v - H r - f|| / ||f||.

#include "formulation/problem.hpp"

#pragma GCC visibility push(default)  // the public API (built with -fvisibility=hidden)
namespace nscd {

struct ErrorMeasure {
  double error = 0.0;              // err(r), normalised as above
  double max_contact = 0.0;        // max_a ||F_a||_2, unnormalised
  double equation_residual = 0.0;  // global problems: ||M v - H r - f|| / ||f|| (0 for local)
};

// ||F(r)||_2^2 and max_a ||F_a||_2 for given r and u (no normalisation).
// d: contact dimension (1 = normal only); mu: nc coefficients; r, u: d*nc.
// threads: of the loop over contacts (0 = all cores); the sum is made of blocks of
// 2048 contacts added in block order, so the result does not depend on it.
struct NaturalMap {
  double squared_norm = 0.0;
  double max_contact = 0.0;
};
NaturalMap natural_map_residual(int d, const Vector& mu, const Vector& r, const Vector& u, int threads = 1);

// u = W r + q, or H^T (G r) + q when W is not assembled and the problem carries its
// factors (LocalProblem::factors).
Vector local_velocities(const LocalProblem& problem, const Vector& r);

// err for a local problem at r, with u = W r + q computed here (local_velocities).
ErrorMeasure local_error(const LocalProblem& problem, const Vector& r);
// err for a local problem at (r, u) as given (u is trusted to be W r + q), on `threads`
// threads (as natural_map_residual).
ErrorMeasure local_error(const LocalProblem& problem, const Vector& r, const Vector& u, int threads = 1);

// err for a global problem at (r, v): u = H^T v + w, and q_reduced = H^T M^-1 f + w
// (from the Delassus assembly) in the normalisation; also the equation residual.
ErrorMeasure global_error(const GlobalProblem& problem, const Vector& q_reduced,
                          const Vector& r, const Vector& v);

}  // namespace nscd
#pragma GCC visibility pop
