// lemke: Lemke's method on the 2D LCP (solvers/lemke.cpp). Exact answers on random
// problems (unique frictionless ones compared with nsgs), termination on degenerate
// problems (duplicate contacts; a problem on which Lemke's method cycles without the
// lexicographic rule), and the statuses of its ways to stop.
#include <catch2/catch.hpp>

#include "formulation/error.hpp"
#include "solvers/solver.hpp"
#include "problems.hpp"

#include <random>

using namespace nscd;
using nscd::test::solve_with;
using nscd::test::vec;

TEST_CASE("lemke: frictionless SPD problems have one solution, the one nsgs finds", "[lemke]") {
  std::mt19937 rng(11);
  for (int contacts : {1, 2, 5, 12, 30}) {
    INFO(contacts << " contacts");
    const LocalProblem p = zoo::random_dense(contacts, 0.0, 0.0, rng);
    Solution lemke, nsgs;
    const SolverReport report = solve_with("lemke", p, 1e-12, lemke);
    CHECK(report.status == SolverStatus::converged);
    CHECK(report.error <= 1e-12);
    REQUIRE(solve_with("nsgs", p, 1e-13, nsgs).converged());
    CHECK((lemke.r - nsgs.r).norm() <= 1e-9 * (1.0 + nsgs.r.norm()));
  }
}

TEST_CASE("lemke: frictional SPD problems are solved to round-off", "[lemke]") {
  std::mt19937 rng(12);
  for (double mu : {0.1, 0.5, 1.0}) {
    for (int contacts : {3, 10, 40}) {
      INFO(contacts << " contacts, mu " << mu);
      const LocalProblem p = zoo::random_dense(contacts, mu, 0.0, rng);
      Solution s;
      const SolverReport report = solve_with("lemke", p, 1e-12, s);
      CHECK(report.status == SolverStatus::converged);
      CHECK(report.error <= 1e-12);
      CHECK(report.error == Approx(local_error(p, s.r).error).margin(1e-15));
      CHECK(report.iterations > 0);  // pivots
      // History: the start (iteration 0) first, the returned solution last.
      REQUIRE(report.history.size() >= 2);
      CHECK(report.history.front().iteration == 0);
      CHECK(report.history.back().iteration == report.iterations);
      CHECK(report.history.back().error == Approx(report.error).margin(1e-15));
    }
  }
}

TEST_CASE("lemke: duplicate contacts (rank-deficient W) terminate at a solution", "[lemke]") {
  // A box (m = 1, I = 1/6) resting on the ground at two corners, each contact listed
  // twice: W = H^T M^-1 H is 8 x 8 of rank 3. Gravity and a sideways push in q.
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(3, 8);
  const double corner_x[2] = {-0.5, 0.5};
  for (int a = 0; a < 4; ++a) {
    const double cx = corner_x[a % 2], cy = -0.5;  // contact point relative to the centre
    H.col(2 * a) << 0.0, 1.0, cx;                  // normal n = (0, 1): u_N = v_y + omega cx
    H.col(2 * a + 1) << -1.0, 0.0, cy;             // tangent t = (-1, 0): u_T = -v_x + omega cy
  }
  const Eigen::Vector3d inverse_mass(1.0, 1.0, 6.0);
  const Eigen::MatrixXd W = H.transpose() * inverse_mass.asDiagonal() * H;
  const Eigen::Vector3d free_velocity(0.3, -1.0, 0.0);
  LocalProblem p;
  p.dimension = 2;
  p.W = W.sparseView();
  p.q = H.transpose() * free_velocity;
  for (double mu : {0.0, 0.2, 0.8}) {
    INFO("mu " << mu);
    p.mu = Vector::Constant(4, mu);
    Solution s;
    const SolverReport report = solve_with("lemke", p, 1e-12, s);
    CHECK(report.status == SolverStatus::converged);
    CHECK(report.error <= 1e-12);
    CHECK(report.iterations <= 50);
  }
}

TEST_CASE("lemke: the lexicographic rule ends a problem on which Lemke's method cycles", "[lemke]") {
  // Two contacts, W = B B^T (PSD, integer), q with a zero and ties: its LCP is
  // degenerate, and with the largest-index tie break in the ratio test Lemke's method
  // returns to the same basis after 8 pivots (checked in exact rational arithmetic).
  // The lexicographic rule reaches the solution r = (1/4, -1/4, 5/4, 5/4) in 8 pivots.
  Eigen::MatrixXd W(4, 4);
  W << 7, 2, 1, -2, 2, 3, 2, 0, 1, 2, 2, -1, -2, 0, -1, 3;
  LocalProblem p;
  p.dimension = 2;
  p.W = W.sparseView();
  p.q = vec({0.0, -2.0, -1.0, -2.0});
  p.mu = vec({1.0, 2.0});
  Solution s;
  const SolverReport report = solve_with("lemke", p, 1e-12, s);
  CHECK(report.status == SolverStatus::converged);
  CHECK(report.error <= 1e-14);
  CHECK(report.iterations == 8);
  CHECK((s.r - vec({0.25, -0.25, 1.25, 1.25})).norm() <= 1e-14);
}

TEST_CASE("lemke: ways to stop are statuses", "[lemke]") {
  Solution s;
  SECTION("no solution: a secondary ray is diverged") {
    // W = 0 and q_N < 0: u_N = q_N < 0 whatever r.
    LocalProblem p;
    p.dimension = 2;
    p.W.resize(2, 2);
    p.q = vec({-1.0, 0.0});
    p.mu = vec({0.5});
    const SolverReport report = solve_with("lemke", p, 1e-12, s);
    CHECK(report.status == SolverStatus::diverged);
    CHECK(report.message == "Lemke: secondary ray (no solution found; the LCP matrix is not copositive-plus)");
    CHECK(s.r.allFinite());
  }
  SECTION("the pivot cap is max_iterations") {
    std::mt19937 rng(13);
    const LocalProblem p = zoo::random_dense(10, 0.5, 0.0, rng);
    SolverOptions options;
    options.max_iterations = 3;
    const SolverReport report = find_solver("lemke")->make()->solve(p, options, s);
    CHECK(report.status == SolverStatus::max_iterations);
    CHECK(report.iterations == 3);
  }
  SECTION("an overflowing problem is diverged, never non-finite impulses") {
    const LocalProblem p = zoo::overflowing();
    const SolverReport report = solve_with("lemke", p, 1e-12, s);
    CHECK(report.status == SolverStatus::diverged);
    CHECK(s.r.allFinite());
    CHECK(s.u.allFinite());
  }
  SECTION("more contacts than the dense tableau allows are refused") {
    const SolverEntry& entry = *find_solver("lemke");
    const int contacts = entry.max_contacts + 1;
    LocalProblem p;
    p.dimension = 2;
    p.W.resize(2 * contacts, 2 * contacts);
    p.W.setIdentity();
    p.q = Vector::Ones(2 * contacts);
    p.mu = Vector::Constant(contacts, 0.5);
    const SolverReport report = entry.make()->solve(p, SolverOptions{}, s);
    CHECK(report.status == SolverStatus::invalid_input);
    CHECK(report.message == unsupported_reason(entry, 2, contacts));
  }
}

TEST_CASE("lemke options: validate() names the option", "[lemke][options]") {
  SolverOptions o;
  o.lemke.zero_tolerance = 0.0;
  CHECK_THAT(o.validate(), Catch::Matchers::Contains("lemke.zero_tolerance"));
  o.lemke.zero_tolerance = 0.1;
  CHECK_THAT(o.validate(), Catch::Matchers::Contains("lemke.zero_tolerance"));
}
