#pragma once
// One Options per solve, shared by every backend (Ceres' Solver::Options style).
// Every field has an in-class default and a unit; validate() explains what is wrong.
// Backend-specific knobs live in their own sub-struct, declared with the backend, and are
// ignored by the others.

#include "formulation/problem.hpp"
#include "solvers/fb_newton_options.hpp"
#include "solvers/ipm_options.hpp"
#include "solvers/lemke_options.hpp"
#include "solvers/nlopt_options.hpp"
#include "solvers/nsgs_options.hpp"
#include "solvers/pg_options.hpp"

#include <cstdint>
#include <functional>
#include <limits>
#include <string>

#pragma GCC visibility push(default)  // the public API (built with -fvisibility=hidden)
namespace nscd {

// The threads a `threads` option stands for: itself when > 0, else OMP_NUM_THREADS when it
// is set, else 1 (formulation/parallel.hpp says why).
int resolved_threads(int threads);

struct SolverOptions {
  // Stop when err (formulation.md §4, the same measure for every backend) <= tolerance.
  double tolerance = 1e-8;                 // dimensionless, > 0
  int max_iterations = 10000;              // iterations of the backend's outer loop, >= 1
  double time_limit = std::numeric_limits<double>::infinity();  // seconds of wall time, > 0
  bool record_history = true;              // keep (iteration, seconds, err) per iteration
  int verbosity = 0;                       // 0 silent, 1 summary, 2 every iteration (stderr)
  // Check the error (and record history) every k iterations (>= 1); a backend may
  // evaluate it more often. Costs one W r product per check for Gauss-Seidel.
  int check_every = 1;
  // Global problems (Solver::solve_global): how an M stored as one triangle is read
  // (formulation/problem.hpp); the report's message says how M was read.
  TriangularMassReading triangular_mass = TriangularMassReading::symmetric_half;
  // Threads of the backend's parallel loops (OpenMP): the error evaluation, nsgs' coloured
  // sweep, the matrix-vector products of pg and fb-newton. 0 = OMP_NUM_THREADS when it is
  // set, else 1 (resolved_threads()). The result does not depend on it: every
  // parallel sum is made of fixed blocks added in block order.
  int threads = 0;                         // >= 0
  // Called at each error evaluation (every check_every iterations, or wherever the backend
  // evaluates err) with the iteration count, err and the iterate it was measured at (d *
  // contacts impulses, the problem's units), after the tolerance, divergence and time
  // checks; returning true stops the solve with status `stopped`, and the solve returns
  // its best iterate as for any other stop. Empty (the default): never called. A cold
  // path, once per evaluation (Ceres' IterationCallback). The stepper's hybrid policy
  // uses it to try a second backend from the first one's iterate without interrupting
  // it (StepOptions::fallback_after).
  std::function<bool(int iteration, double error, const Vector& r)> on_evaluation;

  // Each backend's own options, declared and checked next to it (solvers/<backend>_options.hpp,
  // solvers/<backend>.cpp); a backend ignores the others'.
  using Nsgs = NsgsOptions;
  using FbNewton = FbNewtonOptions;
  using Lemke = LemkeOptions;
  using Nlopt = NloptOptions;
  using Pg = PgOptions;
  using Ipm = IpmOptions;
  Nsgs nsgs;
  FbNewton fb_newton;
  Lemke lemke;
  Nlopt nlopt;  // used only when nscd is built with NLopt
  Pg pg;
  Ipm ipm;

  // Empty if the options are valid, else one line naming the option and what is wrong:
  // the fields above, then each registered backend's own options (SolverEntry::validate_options).
  // The impulses a solve starts from are not an option: they are an argument of the solve
  // (Solver::solve, ContactSolver::solve, nscd::solve).
  std::string validate() const;
};

}  // namespace nscd
#pragma GCC visibility pop
