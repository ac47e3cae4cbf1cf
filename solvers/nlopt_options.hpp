#pragma once
// The options of the nlopt backend (solvers/nlopt_tresca.cpp): SolverOptions::nlopt, of type
// SolverOptions::Nlopt, ignored by the other backends. They are part of nscd::core
// (checked in solvers/nlopt_options.cpp, without NLopt); the backend is nscd::nlopt.

#include <string>

#pragma GCC visibility push(default)  // the public API (built with -fvisibility=hidden)
namespace nscd {

struct NloptOptions {
  // Tresca fixed point (solvers/nlopt_tresca.cpp). Per subproblem (one outer iteration):
  // NLopt's relative tolerances on the change of x and of the objective (0: Luksan's
  // defaults, 1e-16 and 1e-14), its cap on objective evaluations, and L-BFGS's number
  // of stored correction pairs.
  double xtol_rel = 1e-15;               // dimensionless, >= 0
  double ftol_rel = 1e-15;               // dimensionless, >= 0
  int max_evaluations = 100000;          // >= 1
  int vector_storage = 10;               // >= 1
  // The subproblem's projected-gradient stop, as a fraction of `tolerance` (relative to
  // max |D^-1 q|, D = diag(sqrt(W_ii))).
  double subproblem_tolerance = 0.1;     // dimensionless, > 0
  // Proximal weight rho of the term rho/2 |D (r - r^k)|^2 (0: the plain fixed point).
  double proximal = 1e-2;                // dimensionless, >= 0

  // Empty if valid, else one line naming the option (nlopt.field) and what is wrong.
  std::string validate() const;
};

}  // namespace nscd
#pragma GCC visibility pop
