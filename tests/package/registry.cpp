// The backend registry as a program that uses the installed package sees it (the
// package tests, tests/package.cmake). Built twice: linked with nscd::core alone
// (NSCD_EXPECT_NLOPT=0) it lists the backends that need only Eigen and SuiteSparse, and
// asking for nlopt is the library's one-line error; linked with nscd::nlopt too
// (NSCD_EXPECT_NLOPT=1) it lists nlopt as well. Every listed backend that takes 2D
// problems then solves one contact with a known answer: W = I, q = (-1, 0.5), mu = 0.3,
// whose solution is r = (1, -0.3) (the contact closes and slides, |r_T| = mu r_N).
#include <nscd/solvers.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

int main() {
  const std::vector<std::string> names = nscd::solver_list();
  std::string listed;
  for (const std::string& name : names) listed += (listed.empty() ? "" : " ") + name;
  std::printf("registered: %s\n", listed.c_str());
  const bool has_nlopt = std::find(names.begin(), names.end(), "nlopt") != names.end();
  if (has_nlopt != bool(NSCD_EXPECT_NLOPT)) {
    std::fprintf(stderr, "nlopt is %s the registry, expected %s\n", has_nlopt ? "in" : "not in",
                 NSCD_EXPECT_NLOPT ? "in it" : "not");
    return 1;
  }
  if (!has_nlopt) {
    try {
      nscd::solver_entry("nlopt");
      std::fprintf(stderr, "solver_entry(\"nlopt\") did not throw\n");
      return 1;
    } catch (const std::invalid_argument& error) {
      std::printf("without nscd::nlopt: %s\n", error.what());
    }
  }

  nscd::LocalProblem problem;
  problem.dimension = 2;
  problem.W.resize(2, 2);
  problem.W.setIdentity();
  problem.q = nscd::Vector(2);
  problem.q << -1.0, 0.5;
  problem.mu = nscd::Vector::Constant(1, 0.3);
  nscd::SolverOptions options;
  options.tolerance = 1e-9;
  int failures = 0;
  for (const std::string& name : names) {
    if (!nscd::solver_entry(name).supports_2d) continue;
    const nscd::SolveResult result = nscd::solve(problem, name, options);
    const nscd::Vector& r = result.solution.r;
    const bool right = result.report.converged() && r.size() == 2 && std::abs(r[0] - 1.0) <= 1e-6 &&
                       std::abs(r[1] + 0.3) <= 1e-6;
    std::printf("%-10s %-16s r = (%.6f, %.6f)\n", name.c_str(), nscd::to_string(result.report.status),
                r.size() == 2 ? r[0] : NAN, r.size() == 2 ? r[1] : NAN);
    failures += !right;
  }
  return failures == 0 ? 0 : 1;
}
