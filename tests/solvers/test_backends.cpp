// Every registered backend through the same tests (GENERATE over the registry):
// analytic one-contact cases in each regime, warm starts, options and input checks.
#include <catch2/catch.hpp>

#include "formulation/error.hpp"
#include "formulation/zoo/zoo.hpp"
#include "solvers/solver.hpp"
#include "problems.hpp"

#include <cmath>
#include <limits>
#include <random>
#include <vector>

using namespace nscd;
using nscd::test::vec;

namespace {

struct OneContactCase {
  const char* name;
  int d;
  Eigen::MatrixXd W;
  Vector r_exact;
  Vector u_exact;
  double mu;
};

Eigen::MatrixXd W2() {
  Eigen::MatrixXd W(2, 2);
  W << 2.0, 0.5, 0.5, 1.0;
  return W;
}
Eigen::MatrixXd W3() {
  Eigen::MatrixXd W(3, 3);
  W << 2.0, 0.3, 0.1, 0.3, 1.0, 0.2, 0.1, 0.2, 1.5;
  return W;
}

// Each case is built from its exact solution: q = u* - W r*.
std::vector<OneContactCase> one_contact_cases() {
  return {
      {"2D separating", 2, W2(), vec({0.0, 0.0}), vec({1.0, 3.0}), 0.5},
      {"2D sticking", 2, W2(), vec({1.0, 0.2}), vec({0.0, 0.0}), 0.5},
      {"2D sliding, u_T > 0", 2, W2(), vec({1.0, -0.5}), vec({0.0, 2.0}), 0.5},
      {"2D sliding, u_T < 0", 2, W2(), vec({1.0, 0.5}), vec({0.0, -2.0}), 0.5},
      {"2D frictionless", 2, W2(), vec({1.5, 0.0}), vec({0.0, 0.7}), 0.0},
      {"3D separating", 3, W3(), vec({0.0, 0.0, 0.0}), vec({0.5, 1.0, -1.0}), 0.5},
      {"3D sticking", 3, W3(), vec({1.0, 0.1, -0.2}), vec({0.0, 0.0, 0.0}), 0.5},
      {"3D sliding", 3, W3(), vec({1.0, -0.3, -0.4}), vec({0.0, 1.2, 1.6}), 0.5},
      {"3D sliding, other direction", 3, W3(), vec({2.0, 0.8, -0.6}), vec({0.0, -4.0, 3.0}), 0.5},
  };
}

LocalProblem make_problem(const OneContactCase& c) {
  LocalProblem p;
  p.dimension = c.d;
  p.W = c.W.sparseView();
  p.q = c.u_exact - c.W * c.r_exact;
  p.mu = Vector::Constant(1, c.mu);
  return p;
}

}  // namespace

TEST_CASE("every backend solves the analytic one-contact cases", "[backends]") {
  const SolverEntry& entry = GENERATE(from_range(solver_registry()));
  const OneContactCase c = GENERATE(from_range(one_contact_cases()));
  INFO("backend " << entry.name << ", case " << c.name);
  if (!unsupported_reason(entry, c.d, 1).empty()) {
    // A backend that does not support this dimension must say so, not solve silently.
    auto solver = entry.make();
    Solution s;
    const auto report = solver->solve(make_problem(c), SolverOptions{}, s);
    CHECK(report.status == SolverStatus::invalid_input);
    CHECK(report.message == unsupported_reason(entry, c.d, 1));
    return;
  }
  const LocalProblem p = make_problem(c);
  // The exact solution has zero error.
  REQUIRE(local_error(p, c.r_exact).error <= 1e-15);
  auto solver = entry.make();
  SolverOptions options;
  options.tolerance = 1e-12;
  Solution s;
  const SolverReport report = solver->solve(p, options, s);
  CHECK(report.status == SolverStatus::converged);
  CHECK(report.error <= 1e-12);
  CHECK((s.r - c.r_exact).norm() <= 1e-9 * (1.0 + c.r_exact.norm()));
  CHECK((s.u - c.u_exact).norm() <= 1e-9 * (1.0 + c.u_exact.norm()));
  // The reported error is the independent error of the returned solution.
  CHECK(report.error == Approx(local_error(p, s.r).error).margin(1e-15));
  REQUIRE(!report.history.empty());
  CHECK(report.history.back().error == Approx(report.error).margin(1e-15));
}

TEST_CASE("every backend: a warm start at the solution takes no iteration", "[backends]") {
  const SolverEntry& entry = GENERATE(from_range(solver_registry()));
  const OneContactCase c = GENERATE(from_range(one_contact_cases()));
  if (!unsupported_reason(entry, c.d, 1).empty()) return;
  INFO("backend " << entry.name << ", case " << c.name);
  auto solver = entry.make();
  SolverOptions options;
  options.tolerance = 1e-10;
  Solution s;
  const SolverReport report = solver->solve(make_problem(c), options, c.r_exact, s);
  CHECK(report.status == SolverStatus::converged);
  CHECK(report.iterations == 0);
  CHECK((s.r - c.r_exact).norm() <= 1e-12 * (1.0 + c.r_exact.norm()));
}

TEST_CASE("every backend: zero contacts converge at once", "[backends]") {
  const SolverEntry& entry = GENERATE(from_range(solver_registry()));
  for (int d : {2, 3}) {
    if (!unsupported_reason(entry, d, 0).empty()) continue;
    LocalProblem p;
    p.dimension = d;
    p.W.resize(0, 0);
    auto solver = entry.make();
    Solution s;
    const auto report = solver->solve(p, SolverOptions{}, s);
    CHECK(report.status == SolverStatus::converged);
    CHECK(s.r.size() == 0);
  }
}

TEST_CASE("every backend: bad options and inconsistent problems are statuses", "[backends]") {
  const SolverEntry& entry = GENERATE(from_range(solver_registry()));
  const LocalProblem good = make_problem(one_contact_cases()[1]);
  auto solver = entry.make();
  Solution s;
  SECTION("negative tolerance") {
    SolverOptions o;
    o.tolerance = -1.0;
    const auto r = solver->solve(good, o, s);
    CHECK(r.status == SolverStatus::invalid_input);
    CHECK_THAT(r.message, Catch::Matchers::Contains("tolerance"));
  }
  SECTION("warm start of the wrong length") {
    const auto r = solver->solve(good, SolverOptions{}, Vector::Zero(5), s);
    CHECK(r.status == SolverStatus::invalid_input);
    CHECK_THAT(r.message, Catch::Matchers::Contains("warm_start has 5 entries, the problem has"));
  }
  SECTION("warm start with a non-finite entry") {
    Vector guess = Vector::Zero(good.size());
    guess[0] = std::numeric_limits<double>::quiet_NaN();
    const auto r = solver->solve(good, SolverOptions{}, guess, s);
    CHECK(r.status == SolverStatus::invalid_input);
    CHECK_THAT(r.message, Catch::Matchers::Contains("warm_start contains a non-finite value"));
  }
  SECTION("q of the wrong length") {
    LocalProblem bad = good;
    bad.q = Vector::Zero(3);
    CHECK(solver->solve(bad, SolverOptions{}, s).status == SolverStatus::invalid_input);
  }
  SECTION("negative mu") {
    LocalProblem bad = good;
    bad.mu[0] = -0.1;
    CHECK(solver->solve(bad, SolverOptions{}, s).status == SolverStatus::invalid_input);
  }
  SECTION("NaN in q") {
    LocalProblem bad = good;
    bad.q[0] = std::nan("");
    CHECK(solver->solve(bad, SolverOptions{}, s).status == SolverStatus::invalid_input);
  }
}

TEST_CASE("every backend: on_evaluation sees each evaluated iterate and can stop the solve", "[backends]") {
  const SolverEntry& entry = GENERATE(from_range(solver_registry()));
  std::mt19937 rng(7);
  const LocalProblem p = zoo::random_dense(12, 0.3, 0.0, rng);
  if (!unsupported_reason(entry, p.dimension, p.contacts()).empty()) return;
  INFO("backend " << entry.name);
  struct Call {
    int iteration;
    double error;
    Vector r;
  };
  std::vector<Call> calls;
  SolverOptions options;
  options.tolerance = 1e-300;  // never met: every evaluation reaches the callback
  options.max_iterations = 1000;
  options.on_evaluation = [&](int iteration, double error, const Vector& r) {
    calls.push_back({iteration, error, r});
    return calls.size() == 3;  // stop at the third evaluation
  };
  auto solver = entry.make();
  Solution s;
  const SolverReport report = solver->solve(p, options, s);
  REQUIRE(!calls.empty());
  for (const Call& c : calls) {
    // The error handed over is the one of the iterate handed over.
    REQUIRE(c.r.size() == p.size());
    CHECK(local_error(p, c.r).error == Approx(c.error).epsilon(1e-6).margin(1e-14));
  }
  if (calls.size() == 3) {
    CHECK(report.status == SolverStatus::stopped);
    CHECK_THAT(report.message, Catch::Matchers::Contains("on_evaluation"));
    CHECK(std::string(to_string(report.status)) == "stopped");
    double best = std::numeric_limits<double>::infinity();
    for (const Call& c : calls) best = std::min(best, c.error);
    CHECK(report.error <= best * (1.0 + 1e-6) + 1e-14);  // the best iterate, as for any stop
  } else {
    CHECK(report.status != SolverStatus::stopped);  // ended before a third evaluation
  }
}

TEST_CASE("options validate() names the option", "[options]") {
  SolverOptions o;
  CHECK(o.validate().empty());
  o.max_iterations = 0;
  CHECK_THAT(o.validate(), Catch::Matchers::Contains("max_iterations"));
  o = SolverOptions{};
  o.time_limit = 0.0;
  CHECK_THAT(o.validate(), Catch::Matchers::Contains("time_limit"));
  o = SolverOptions{};
  o.nsgs.relaxation = 2.5;
  CHECK_THAT(o.validate(), Catch::Matchers::Contains("relaxation"));
  o = SolverOptions{};
  o.nsgs.anderson_memory = -1;
  CHECK(o.validate() == "nsgs.anderson_memory must be in [0, 16] (got -1)");
  o.nsgs.anderson_memory = 17;
  CHECK(o.validate() == "nsgs.anderson_memory must be in [0, 16] (got 17)");
  o = SolverOptions{};
  o.nsgs.anderson_restart_growth = 0.5;
  CHECK(o.validate() == "nsgs.anderson_restart_growth must be >= 1 (got 0.5)");
}

TEST_CASE("backends with normal-only support solve a frictionless LCP (d = 1)", "[backends]") {
  const SolverEntry& entry = GENERATE(from_range(solver_registry()));
  // Three contacts, W SPD: the LCP has a unique solution r* = (1, 0, 2), u* = (0, 0.5, 0).
  Eigen::MatrixXd W(3, 3);
  W << 2.0, 0.5, 0.0, 0.5, 2.0, 0.5, 0.0, 0.5, 1.0;
  const Vector r_exact = vec({1.0, 0.0, 2.0}), u_exact = vec({0.0, 0.5, 0.0});
  LocalProblem p;
  p.dimension = 1;
  p.W = W.sparseView();
  p.q = u_exact - W * r_exact;
  p.mu = Vector::Zero(3);
  auto solver = entry.make();
  Solution s;
  SolverOptions options;
  options.tolerance = 1e-12;
  const auto report = solver->solve(p, options, s);
  if (!entry.supports_1d) {
    CHECK(report.status == SolverStatus::invalid_input);
    return;
  }
  CHECK(report.converged());
  CHECK((s.r - r_exact).norm() <= 1e-10);
  CHECK((s.u - u_exact).norm() <= 1e-10);
}
