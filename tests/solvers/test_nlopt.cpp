// nlopt: the Tresca fixed point with NLopt's L-BFGS per subproblem
// (solvers/nlopt_tresca.cpp). Agreement with lemke where the solution is unique,
// frictional, non-symmetric and rank-deficient problems, and its statuses.
#include <catch2/catch.hpp>

#include "formulation/error.hpp"
#include "solvers/solver.hpp"
#include "problems.hpp"

#include <random>

using namespace nscd;
using nscd::test::solve_with;
using nscd::test::vec;

TEST_CASE("nlopt agrees with lemke where the solution is unique (mu = 0, SPD W)", "[nlopt]") {
  std::mt19937 rng(21);
  for (int contacts : {1, 3, 10, 30}) {
    INFO(contacts << " contacts");
    const LocalProblem p = zoo::random_dense(contacts, 0.0, 0.0, rng);
    Solution nlopt, lemke;
    const SolverReport report = solve_with("nlopt", p, 1e-12, nlopt, 10000);
    CHECK(report.status == SolverStatus::converged);
    CHECK(report.error <= 1e-12);
    REQUIRE(solve_with("lemke", p, 1e-13, lemke, 10000).converged());
    CHECK((nlopt.r - lemke.r).norm() <= 1e-8 * (1.0 + lemke.r.norm()));
  }
}

TEST_CASE("nlopt: frictional SPD problems converge - the error is recomputed", "[nlopt]") {
  std::mt19937 rng(22);
  for (double mu : {0.1, 0.3, 0.6}) {
    for (int contacts : {2, 10, 40}) {
      INFO(contacts << " contacts, mu " << mu);
      const LocalProblem p = zoo::random_dense(contacts, mu, 0.0, rng);
      Solution s;
      const SolverReport report = solve_with("nlopt", p, 1e-10, s, 10000);
      CHECK(report.status == SolverStatus::converged);
      CHECK(report.error <= 1e-10);
      CHECK(report.error == Approx(local_error(p, s.r).error).margin(1e-15));
      // One history entry per outer iteration, from 0.
      REQUIRE(report.history.size() == static_cast<std::size_t>(report.iterations) + 1);
      CHECK(report.history.back().error == Approx(report.error).margin(1e-15));
    }
  }
}

TEST_CASE("nlopt: a non-symmetric W is solved with W itself, not its symmetric part", "[nlopt]") {
  // The skew part enters as a splitting (q + N r^k), so the fixed point solves the
  // true problem: the frictionless one has a unique solution (positive definite
  // symmetric part), the one lemke finds.
  std::mt19937 rng(23);
  for (double mu : {0.0, 0.3}) {
    INFO("mu " << mu);
    const LocalProblem p = zoo::random_dense(8, mu, 0.1, rng);
    Solution nlopt, lemke;
    const SolverReport report = solve_with("nlopt", p, 1e-11, nlopt, 10000);
    CHECK(report.status == SolverStatus::converged);
    CHECK(local_error(p, nlopt.r).error <= 1e-11);
    if (mu == 0.0) {
      REQUIRE(solve_with("lemke", p, 1e-13, lemke, 10000).converged());
      CHECK((nlopt.r - lemke.r).norm() <= 1e-8 * (1.0 + lemke.r.norm()));
    }
  }
}

TEST_CASE("nlopt: duplicate contacts (rank-deficient W) converge", "[nlopt]") {
  // A box on the ground at two corners, each contact listed twice: W has rank 3 of 8.
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(3, 8);
  for (int a = 0; a < 4; ++a) {
    const double cx = a % 2 == 0 ? -0.5 : 0.5, cy = -0.5;
    H.col(2 * a) << 0.0, 1.0, cx;       // normal n = (0, 1)
    H.col(2 * a + 1) << -1.0, 0.0, cy;  // tangent t = (-1, 0)
  }
  const Eigen::MatrixXd W = H.transpose() * Eigen::Vector3d(1.0, 1.0, 6.0).asDiagonal() * H;
  LocalProblem p;
  p.dimension = 2;
  p.W = W.sparseView();
  p.q = H.transpose() * Eigen::Vector3d(0.3, -1.0, 0.0);
  for (double mu : {0.0, 0.2, 0.8}) {
    INFO("mu " << mu);
    p.mu = Vector::Constant(4, mu);
    Solution s;
    const SolverReport report = solve_with("nlopt", p, 1e-10, s, 10000);
    CHECK(report.status == SolverStatus::converged);
    CHECK(report.error <= 1e-10);
  }
}

TEST_CASE("nlopt: ways to stop are statuses, never exceptions", "[nlopt]") {
  Solution s;
  SECTION("the outer iteration cap is max_iterations") {
    std::mt19937 rng(24);
    const LocalProblem p = zoo::random_dense(10, 0.5, 0.0, rng);
    SolverOptions options;
    options.max_iterations = 2;
    const SolverReport report = find_solver("nlopt")->make()->solve(p, options, s);
    CHECK(report.status == SolverStatus::max_iterations);
    CHECK(report.iterations == 2);
  }
  SECTION("an overflowing problem is diverged, never non-finite impulses") {
    const LocalProblem p = zoo::overflowing();
    SolverReport report;
    REQUIRE_NOTHROW(report = solve_with("nlopt", p, 1e-8, s, 10000));
    CHECK(report.status == SolverStatus::diverged);
    CHECK_FALSE(report.message.empty());
    CHECK(s.r.allFinite());
    CHECK(s.u.allFinite());
  }
}

TEST_CASE("nlopt options: validate() names the option", "[nlopt][options]") {
  SolverOptions o;
  o.nlopt.max_evaluations = 0;
  CHECK_THAT(o.validate(), Catch::Matchers::Contains("nlopt.max_evaluations"));
  o = SolverOptions{};
  o.nlopt.proximal = -1.0;
  CHECK_THAT(o.validate(), Catch::Matchers::Contains("nlopt.proximal"));
  o = SolverOptions{};
  o.nlopt.subproblem_tolerance = 0.0;
  CHECK_THAT(o.validate(), Catch::Matchers::Contains("nlopt.subproblem_tolerance"));
  o = SolverOptions{};
  o.nlopt.vector_storage = 0;
  CHECK_THAT(o.validate(), Catch::Matchers::Contains("nlopt.vector_storage"));
  o = SolverOptions{};
  o.nlopt.ftol_rel = -1.0;
  CHECK_THAT(o.validate(), Catch::Matchers::Contains("nlopt.xtol_rel and nlopt.ftol_rel"));
}
