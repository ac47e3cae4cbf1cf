#pragma once
// Small problem builders shared by the solver tests.
#include "formulation/problem.hpp"
#include "solvers/solver.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <initializer_list>
#include <random>

namespace nscd::test {

inline Vector vec(std::initializer_list<double> v) {
  Vector x(static_cast<int>(v.size()));
  int k = 0;
  for (double a : v) x[k++] = a;
  return x;
}

// A random dense 2D problem: W = B B^T / m + I (SPD) plus `skew` times a random
// antisymmetric matrix C - C^T scaled by 1/sqrt(m) (drawn only when skew != 0),
// q_T ~ N(0, 1) and q_N ~ N(-1, 1) (most contacts closing).
inline LocalProblem random_dense_problem(int contacts, double mu, double skew, std::mt19937& rng) {
  std::normal_distribution<double> normal;
  const int m = 2 * contacts;
  const Eigen::MatrixXd B = Eigen::MatrixXd::NullaryExpr(m, m, [&] { return normal(rng); });
  Eigen::MatrixXd W = B * B.transpose() / m + Eigen::MatrixXd::Identity(m, m);
  if (skew != 0.0) {
    const Eigen::MatrixXd C = Eigen::MatrixXd::NullaryExpr(m, m, [&] { return normal(rng); });
    W += skew * (C - C.transpose()) / std::sqrt(m);
  }
  LocalProblem p;
  p.dimension = 2;
  p.W = W.sparseView();
  p.q = Vector::NullaryExpr(m, [&] { return normal(rng); });
  for (int a = 0; a < contacts; ++a) p.q[2 * a] -= 1.0;
  p.mu = Vector::Constant(contacts, mu);
  return p;
}

// One 2D contact whose solution r_N = 1e600 no double holds (W = 1e-300, q_N = -1e300):
// a backend must answer with a status and finite impulses.
inline LocalProblem overflowing_problem() {
  LocalProblem p;
  p.dimension = 2;
  p.W = (1e-300 * Eigen::MatrixXd::Identity(2, 2)).sparseView();
  p.q = vec({-1e300, 0.0});
  p.mu = vec({0.5});
  return p;
}

// One solve with a backend from the registry at the given tolerance.
inline SolverReport solve_with(const char* backend, const LocalProblem& p, double tolerance, Solution& s,
                               int max_iterations = 100000) {
  SolverOptions options;
  options.tolerance = tolerance;
  options.max_iterations = max_iterations;
  return find_solver(backend)->make()->solve(p, options, s);
}

}  // namespace nscd::test
