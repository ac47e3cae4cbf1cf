#pragma once
// Small helpers shared by the solver tests; the synthetic problems come from the
// problem zoo (formulation/zoo/zoo.hpp: zoo::random_dense, zoo::overflowing).
#include "formulation/fclib.hpp"
#include "formulation/problem.hpp"
#include "formulation/zoo/zoo.hpp"
#include "solvers/solver.hpp"

#include <initializer_list>
#include <string>
#include <random>

namespace nscd::test {

inline Vector vec(std::initializer_list<double> v) {
  Vector x(static_cast<int>(v.size()));
  int k = 0;
  for (double a : v) x[k++] = a;
  return x;
}

// One solve with a backend from the registry at the given tolerance.
inline SolverReport solve_with(const char* backend, const LocalProblem& p, double tolerance, Solution& s,
                               int max_iterations = 100000) {
  SolverOptions options;
  options.tolerance = tolerance;
  options.max_iterations = max_iterations;
  return find_solver(backend)->make()->solve(p, options, s);
}

// Solves a file's problem, local or global, with `solver`.
inline SolverReport solve_file(const FclibFile& file, Solver& solver, const SolverOptions& options,
                               Solution& solution) {
  return file.kind == FclibKind::global ? solver.solve_global(file.global, options, solution)
                                        : solver.solve(file.local, options, solution);
}
// The same with a backend from the registry.
inline SolverReport solve_file(const FclibFile& file, const std::string& backend, const SolverOptions& options,
                               Solution& solution) {
  return solve_file(file, *find_solver(backend)->make(), options, solution);
}

}  // namespace nscd::test
