#pragma once
// The options of the pg backend (solvers/pg.cpp): SolverOptions::pg, of type
// SolverOptions::Pg. Defined and checked with the backend; ignored by the others.

#include <string>

#pragma GCC visibility push(default)  // the public API (built with -fvisibility=hidden)
namespace nscd {

// pg: accelerated projected gradient (APGD) on the cones, for the Coulomb problem.
struct PgOptions {
  bool accelerate = true;                // Nesterov momentum (false: plain projected gradient)
  bool restart = true;                   // adaptive restart when g.(x+ - x) > 0 or the objective increases
  bool contact_scaling = true;           // per-contact Jacobi scaling from the diagonal blocks W_aa
  int power_iterations = 20;             // power iterations for the initial Lipschitz estimate L, >= 1
  double lipschitz_decrease = 0.9;       // L <- factor * L before each step (backtracking doubles it), in (0, 1]
  bool outer_loop = true;                // freeze s between updates (false: update s at every step)
  double outer_ratio = 1.0;              // update s when the frozen-s residual <= ratio * ||s(u) - s||, > 0

  // Empty if valid, else one line naming the option (pg.field) and what is wrong.
  std::string validate() const;
};

}  // namespace nscd
#pragma GCC visibility pop
