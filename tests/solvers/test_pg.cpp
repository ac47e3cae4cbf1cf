// pg (solvers/pg.cpp): what acceleration and restart buy on the shared problems,
// both De Saxce update modes, the frictionless LCP against nsgs, and the
// non-finite guard. The generic contracts are in test_backends.cpp.
#include <catch2/catch.hpp>

#include "formulation/error.hpp"
#include "formulation/fclib.hpp"
#include "formulation/zoo/zoo.hpp"
#include "solvers/solver.hpp"
#include "problems.hpp"
#include "support.hpp"

#include <cstdint>
#include <random>
#include <vector>

using namespace nscd;

namespace {

// Uniform numbers in [-1, 1) from a fixed 64-bit LCG (reproducible everywhere).
struct Uniform {
  std::uint64_t state;
  double operator()() {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return 2.0 * static_cast<double>(state >> 11) * 0x1.0p-53 - 1.0;
  }
};

// mu = 0, W = A A^T / m + 0.1 I (dense SPD, so the LCP in r_N has one solution), q random.
LocalProblem random_frictionless_problem(int d, int contacts, std::uint64_t seed) {
  Uniform uniform{seed};
  const int m = d * contacts;
  Eigen::MatrixXd A(m, m);
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < m; ++i) A(i, j) = uniform();
  const Eigen::MatrixXd W = A * A.transpose() / m + 0.1 * Eigen::MatrixXd::Identity(m, m);
  LocalProblem p;
  p.dimension = d;
  p.W = W.sparseView();
  p.q.resize(m);
  for (int i = 0; i < m; ++i) p.q[i] = uniform();
  p.mu = Vector::Zero(contacts);
  return p;
}

}  // namespace

TEST_CASE("pg: acceleration with restart takes fewer iterations than plain PG to 1e-6", "[pg][shared]") {
  // Plain PG is run for as many iterations as the accelerated solve took: it must
  // still be above the tolerance (so it needs more), with a larger error.
  for (const std::string& name : test::shared_problem_files()) {
    INFO(name);
    const FclibFile file = read_fclib(test::shared_problem(name));
    SolverOptions options;
    options.tolerance = 1e-6;
    options.max_iterations = 5000;  // about 13 times what the hardest needs (fc2d_02020: 388)
    options.time_limit = 30.0;      // a guard for sanitizer builds; a Release run takes 0.2 s
    options.record_history = false;
    Solution accelerated_solution, plain_solution;
    const SolverReport accelerated = test::solve_file(file, "pg", options, accelerated_solution);
    INFO("accelerated: " << accelerated.iterations << " iterations, err " << accelerated.error);
    REQUIRE(accelerated.converged());
    if (accelerated.iterations == 0) continue;  // the start already solves it
    options.pg.accelerate = false;
    options.max_iterations = accelerated.iterations;
    const SolverReport plain = test::solve_file(file, "pg", options, plain_solution);
    INFO("plain after as many iterations: err " << plain.error << " (" << to_string(plain.status) << ")");
    CHECK_FALSE(plain.converged());
    CHECK(plain.error > accelerated.error);
  }
}

TEST_CASE("pg: De Saxce's correction updated at every step also reaches 1e-6", "[pg][shared]") {
  for (const std::string& name : test::shared_problem_files()) {
    INFO(name);
    const FclibFile file = read_fclib(test::shared_problem(name));
    SolverOptions options;
    options.tolerance = 1e-6;
    options.max_iterations = 5000;  // fc2d_02020 needs 311
    options.time_limit = 30.0;
    options.pg.outer_loop = false;
    Solution s;
    const SolverReport report = test::solve_file(file, "pg", options, s);
    INFO(to_string(report.status) << ", " << report.iterations << " iterations, err " << report.error);
    CHECK(report.converged());
    CHECK(s.r.allFinite());
  }
}

TEST_CASE("pg solves a frictionless SPD LCP to 1e-10 and agrees with nsgs", "[pg]") {
  for (int d : {2, 3}) {
    INFO("d = " << d);
    const LocalProblem p = random_frictionless_problem(d, 40, 7 + d);
    SolverOptions options;
    options.tolerance = 1e-10;
    options.max_iterations = 20000;
    options.time_limit = 30.0;
    Solution pg_solution, nsgs_solution;
    const SolverReport pg = find_solver("pg")->make()->solve(p, options, pg_solution);
    options.tolerance = 1e-13;
    const SolverReport nsgs = find_solver("nsgs")->make()->solve(p, options, nsgs_solution);
    INFO("pg " << pg.iterations << " iterations, err " << pg.error << "; nsgs err " << nsgs.error);
    REQUIRE(pg.converged());
    REQUIRE(nsgs.converged());
    CHECK(pg.error <= 1e-10);
    // Some contacts must be active, or the comparison says little.
    int active = 0;
    for (int a = 0; a < p.contacts(); ++a) active += nsgs_solution.r[a * d] > 0.0;
    CHECK(active >= 5);
    CHECK(active <= p.contacts() - 5);
    CHECK((pg_solution.r - nsgs_solution.r).norm() <= 1e-8 * (1.0 + nsgs_solution.r.norm()));
    for (int a = 0; a < p.contacts(); ++a)
      for (int k = 1; k < d; ++k) CHECK(pg_solution.r[a * d + k] == 0.0);
  }
}

TEST_CASE("pg: an overflowing problem is diverged, never non-finite impulses", "[pg]") {
  const LocalProblem p = zoo::overflowing();
  for (bool scaling : {true, false}) {
    INFO("contact_scaling " << scaling);
    SolverOptions options;
    options.pg.contact_scaling = scaling;
    Solution s;
    const SolverReport report = find_solver("pg")->make()->solve(p, options, s);
    CHECK(report.status == SolverStatus::diverged);
    CHECK_FALSE(report.message.empty());
    CHECK(s.r.allFinite());
    CHECK(s.u.allFinite());
  }
}

TEST_CASE("pg options: validate() names the option", "[pg][options]") {
  SolverOptions o;
  o.pg.power_iterations = 0;
  CHECK_THAT(o.validate(), Catch::Matchers::Contains("pg.power_iterations"));
  o = SolverOptions{};
  o.pg.lipschitz_decrease = 0.0;
  CHECK_THAT(o.validate(), Catch::Matchers::Contains("pg.lipschitz_decrease"));
  o = SolverOptions{};
  o.pg.lipschitz_decrease = 1.5;
  CHECK_THAT(o.validate(), Catch::Matchers::Contains("pg.lipschitz_decrease"));
  o = SolverOptions{};
  o.pg.outer_ratio = -1.0;
  CHECK_THAT(o.validate(), Catch::Matchers::Contains("pg.outer_ratio"));
}

TEST_CASE("pg reuses its set-up for the same W and mu and sets up again when they change", "[pg]") {
  std::mt19937 rng(11);
  const LocalProblem p = zoo::random_dense(10, 0.4, 0.0, rng);
  LocalProblem other_w = p;  // the same pattern, other values
  other_w.W.coeffs() *= 1.5;
  LocalProblem other_mu = p;
  other_mu.mu[3] = 0.9;
  SolverOptions options;
  options.tolerance = 1e-10;
  options.max_iterations = 50;  // stopped before convergence: the iterates themselves are compared
  const Vector warm = Vector::Constant(p.size(), 0.1);
  // Each solve of one solver object against a new solver's solve of the same input.
  auto kept = find_solver("pg")->make();
  const std::vector<const LocalProblem*> sequence = {&p, &p, &other_w, &other_w, &other_mu, &p};
  const std::vector<Vector> starts = {Vector(), warm};
  for (const LocalProblem* q : sequence) {
    for (const Vector& start : starts) {
      Solution a, b;
      const SolverReport ra = start.size() ? kept->solve(*q, options, start, a) : kept->solve(*q, options, a);
      auto fresh = find_solver("pg")->make();
      const SolverReport rb = start.size() ? fresh->solve(*q, options, start, b) : fresh->solve(*q, options, b);
      CHECK(ra.iterations == rb.iterations);
      CHECK(ra.error == rb.error);
      CHECK(a.r == b.r);
    }
  }
}
