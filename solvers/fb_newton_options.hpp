#pragma once
// The options of the fb-newton backend (solvers/fb_newton.cpp): SolverOptions::fb_newton, of type
// SolverOptions::FbNewton. Defined and checked with the backend; ignored by the others.

#include <string>

#pragma GCC visibility push(default)  // the public API (built with -fvisibility=hidden)
namespace nscd {

// fb-newton: semismooth Newton on the Fischer-Burmeister function (solvers/fb_newton.cpp).
struct FbNewtonOptions {
  enum class LinearSolver { klu, umfpack };
  LinearSolver linear_solver = LinearSolver::klu;  // sparse LU of the Newton matrix (pattern analysed once)
  int warmup_sweeps = 20;                // nsgs sweeps before the first Newton step (hybrid start), >= 0
  // Proximal coefficient rho of the Newton matrix (W + rho W_NN I per contact): its first
  // value, then / 10 (and <= err) after a full step, x 4 after a short one, up to the cap.
  double regularization = 1e-5;          // dimensionless, >= 0
  double max_regularization = 1e-2;      // dimensionless, >= regularization
  int regularization_increases = 4;      // retries with rho x 10 when a direction fails, >= 0
  int max_line_search = 30;              // Armijo backtracking halvings per direction, >= 1
  double armijo = 1e-4;                  // sufficient decrease of 1/2 ||Phi||^2, in (0, 1)
  int fallback_sweeps = 10;              // nsgs sweeps when every retry fails, >= 1

  // Empty if valid, else one line naming the option (fb_newton.field) and what is wrong.
  std::string validate() const;
};

}  // namespace nscd
#pragma GCC visibility pop
