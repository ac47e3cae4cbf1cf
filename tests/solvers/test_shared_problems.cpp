// Regression on the FCLIB problems of data/fclib, by error: the
// solutions of hyperstatic problems are not unique (formulation.md §5).
#include <catch2/catch.hpp>

#include "formulation/delassus.hpp"
#include "formulation/error.hpp"
#include "formulation/fclib.hpp"
#include "solvers/defaults.hpp"
#include "solvers/solver.hpp"
#include "problems.hpp"
#include "support.hpp"

#include <string>
#include <utility>

using namespace nscd;

namespace {

// The error of a solution recomputed here, independently of the backend's report.
double independent_error(const FclibFile& file, const Solution& s) {
  if (file.kind == FclibKind::local) return local_error(file.local, s.r).error;
  DelassusAssembler assembler;
  LocalProblem reduced;
  REQUIRE(assembler.reduce(file.global, reduced));
  const Vector v = assembler.velocity(file.global.H, file.global.f, s.r);
  return global_error(file.global, reduced.q, s.r, v).error;
}

}  // namespace

TEST_CASE("every backend reaches 1e-6 on every shared problem", "[shared][backends]") {
  const SolverEntry& entry = GENERATE(from_range(solver_registry()));
  const std::string name = GENERATE(from_range(test::shared_problem_files()));
  INFO("backend " << entry.name << " on " << name);
  const FclibFile file = read_fclib(test::shared_problem(name));
  auto solver = entry.make();
  const std::string limitation = unsupported_reason(entry, file.dimension(), file.contacts());
  if (!limitation.empty()) {
    // A documented limitation of the backend (registry): refused with that reason, not solved silently.
    Solution s;
    const SolverReport report = test::solve_file(file, *solver, SolverOptions{}, s);
    CHECK(report.status == SolverStatus::invalid_input);
    CHECK(report.message == limitation);
    WARN(limitation);
    return;
  }
  SolverOptions options;
  options.tolerance = 1e-6;
  options.max_iterations = 20000;
  options.time_limit = 60.0;
  Solution s;
  const SolverReport report = test::solve_file(file, *solver, options, s);
  INFO("status " << to_string(report.status) << ": " << report.message << ", " << report.iterations
                 << " iterations, err " << report.error);
  CHECK(report.status == SolverStatus::converged);
  CHECK(report.error <= 1e-6);
  CHECK(s.r.allFinite());
  CHECK(independent_error(file, s) == Approx(report.error).epsilon(1e-6).margin(1e-14));
  if (file.kind == FclibKind::global) CHECK(report.equation_residual <= 1e-10);
}

TEST_CASE("nsgs agrees with the reference where the solution is unique", "[shared][nsgs]") {
  // fc2d_granularflowonwall_00667_00000: W SPD, q = 0 to rounding: the unique solution is r = 0.
  const FclibFile file = read_fclib(test::shared_problem("fc2d_granularflowonwall_00667_00000.hdf5"));
  REQUIRE(file.solution);
  auto solver = find_solver("nsgs")->make();
  SolverOptions options;
  options.tolerance = 1e-10;
  Solution s;
  const auto report = solver->solve(file.local, options, s);
  CHECK(report.converged());
  CHECK((s.r - file.solution->r).norm() <= 1e-12);
}

TEST_CASE("nsgs on the dense 2D granular problem: reaches 1e-6, stalls before 1e-8", "[shared][nsgs]") {
  // Known limitation (data/fclib/README.md): Gauss-Seidel stalls near 1e-7 on
  // fc2d_granularflowonwall_02020_00213 (W rounded to 6 digits, slightly indefinite).
  const FclibFile file = read_fclib(test::shared_problem("fc2d_granularflowonwall_02020_00213.hdf5"));
  auto solver = find_solver("nsgs")->make();
  SolverOptions options;
  options.tolerance = 1e-10;
  options.max_iterations = 3000;
  options.check_every = 10;
  Solution s;
  const auto report = solver->solve(file.local, options, s);
  WARN("nsgs on fc2d_02020 after " << report.iterations << " sweeps: err " << report.error << " ("
                                   << to_string(report.status) << ")");
  CHECK(report.error <= 1e-6);
  CHECK(report.status != SolverStatus::diverged);
  // The error at the last recorded iterations stays within one decade of the best:
  // a stall, not a divergence.
  REQUIRE(report.history.size() > 10);
  CHECK(report.history.back().error <= 10.0 * report.error + 1e-12);
}

TEST_CASE("nsgs with LMGC90-style skipping of zero contacts still reaches 1e-6 honestly", "[shared][nsgs]") {
  const std::string name = GENERATE(from_range(test::shared_problem_files()));
  INFO(name);
  const FclibFile file = read_fclib(test::shared_problem(name));
  auto solver = find_solver("nsgs")->make();
  SolverOptions options;
  options.tolerance = 1e-6;
  options.max_iterations = 20000;
  options.nsgs.skip_after = 3;
  options.nsgs.revisit_every = 10;
  Solution s;
  const SolverReport report = test::solve_file(file, *solver, options, s);
  CHECK(report.converged());
  // The error is recomputed on every contact, skipped ones included.
  CHECK(independent_error(file, s) <= 1e-6 * (1 + 1e-9));
}

// nsgs step rules (SolverOptions::Nsgs::step_rule): the spectral step is nonexpansive per
// contact and reaches 1e-6 on every shared problem, with 1 or 4 projected steps per update;
// the trace step (Chrono's) with 1. The normal-compliance step rho = 1 / W_NN is longer
// than 1 / lambda_max where W_TT > W_NN (disks: W_TT ~ 3 W_NN) and does not converge on
// the granular problems: asserted as a documented limitation, reported honestly.
TEST_CASE("nsgs step rules: spectral and trace reach 1e-6 on every shared problem", "[shared][nsgs]") {
  const std::string name = GENERATE(from_range(test::shared_problem_files()));
  const auto [rule, steps] = GENERATE(table<NsgsStepRule, int>(
      {{NsgsStepRule::spectral, 1}, {NsgsStepRule::spectral, 4}, {NsgsStepRule::trace, 1}}));
  INFO(name << " rule " << step_rule_name(rule) << " steps " << steps);
  const FclibFile file = read_fclib(test::shared_problem(name));
  auto solver = find_solver("nsgs")->make();
  SolverOptions options;
  options.tolerance = 1e-6;
  options.max_iterations = 20000;
  options.nsgs.step_rule = rule;
  options.nsgs.projection_steps = steps;
  Solution s;
  const SolverReport report = test::solve_file(file, *solver, options, s);
  CHECK(report.converged());
  CHECK(independent_error(file, s) <= 1e-6 * (1 + 1e-9));
}

TEST_CASE("nsgs step rules: the normal-compliance step fails honestly on the 2D granular problem",
          "[shared][nsgs]") {
  const FclibFile file = read_fclib(test::shared_problem("fc2d_granularflowonwall_02020_00213.hdf5"));
  auto solver = find_solver("nsgs")->make();
  SolverOptions options;
  options.tolerance = 1e-6;
  options.max_iterations = 3000;
  options.nsgs.step_rule = NsgsStepRule::normal;
  Solution s;
  const SolverReport report = test::solve_file(file, *solver, options, s);
  CHECK(report.status == SolverStatus::max_iterations);
  CHECK(report.error > 1e-6);
  CHECK(std::isfinite(report.error));
  CHECK(independent_error(file, s) == Approx(report.error).epsilon(1e-6));
}

// nsgs.predict_check: with check_every = 1000 the error is still evaluated where the
// sweeps' estimate predicts convergence, so nsgs stops at or near where a check after
// every sweep stops, with far fewer evaluations.
TEST_CASE("nsgs predicted checks stop near the first converged sweep with few evaluations", "[shared][nsgs]") {
  const std::string name = GENERATE(from_range(test::shared_problem_files()));
  INFO(name);
  const FclibFile file = read_fclib(test::shared_problem(name));
  auto solver = find_solver("nsgs")->make();
  SolverOptions every;
  every.tolerance = 1e-6;
  every.max_iterations = 20000;
  every.check_every = 1;
  every.nsgs.predict_check = false;
  Solution s1, s2;
  const SolverReport reference = test::solve_file(file, *solver, every, s1);
  REQUIRE(reference.converged());
  SolverOptions predicted = every;
  predicted.check_every = 1000;
  predicted.nsgs.predict_check = true;
  const SolverReport report = test::solve_file(file, *solver, predicted, s2);
  CHECK(report.converged());
  CHECK(independent_error(file, s2) <= 1e-6 * (1 + 1e-9));
  CHECK(report.iterations >= reference.iterations);
  // At worst 25 % more sweeps (the evaluation spacing when the estimate misleads).
  CHECK(report.iterations <= reference.iterations + std::max(10, reference.iterations / 4));
  WARN(name << ": " << reference.iterations << " sweeps with a check after each; " << report.iterations
            << " sweeps and " << report.history.size() << " evaluations with predicted checks");
  if (reference.iterations > 50) CHECK(report.history.size() <= reference.history.size() / 3);
}

// The standalone defaults (`nscd solve`: check_every 25 with predicted checks, Anderson
// mixing) against the same options with a check after every sweep: the same status and
// error to the tolerance, at most 25 % more sweeps, never more evaluations.
TEST_CASE("standalone_solver_options: nsgs reaches what checking every sweep reaches, with fewer evaluations",
          "[shared][nsgs]") {
  const std::string name = GENERATE(from_range(test::shared_problem_files()));
  const double tolerance = GENERATE(1e-6, 1e-8);
  INFO(name << " to " << tolerance);
  const FclibFile file = read_fclib(test::shared_problem(name));
  auto solver = find_solver("nsgs")->make();
  SolverOptions defaults = standalone_solver_options();
  defaults.tolerance = tolerance;
  defaults.max_iterations = 2000;
  SolverOptions every = defaults;
  every.check_every = 1;
  Solution s1, s2;
  const SolverReport reference = test::solve_file(file, *solver, every, s1);
  const SolverReport report = test::solve_file(file, *solver, defaults, s2);
  CHECK(report.status == reference.status);
  if (reference.converged()) {
    CHECK(independent_error(file, s2) <= tolerance * (1 + 1e-9));
    CHECK(report.iterations <= reference.iterations + std::max(10, reference.iterations / 4));
  } else {
    // Both stopped at the cap: the best evaluated iterates are as good to 1 %.
    CHECK(report.error <= 1.01 * reference.error);
  }
  CHECK(report.history.size() <= reference.history.size());
  if (reference.iterations > 50) CHECK(report.history.size() <= reference.history.size() / 3);
}

// Solves a shared problem to 1e-6 with plain sweeps and with Anderson memory `memory`;
// checks that both converge, that the mixed solution has the error and stays admissible
// (r_a in K_a), and returns the two sweep counts {plain, mixed}.
namespace {
std::pair<int, int> anderson_against_plain(const std::string& name, int memory) {
  const FclibFile file = read_fclib(test::shared_problem(name));
  auto solver = find_solver("nsgs")->make();
  SolverOptions plain;
  plain.tolerance = 1e-6;
  plain.max_iterations = 20000;
  plain.nsgs.anderson_memory = 0;
  SolverOptions accelerated = plain;
  accelerated.nsgs.anderson_memory = memory;
  Solution s1, s2;
  const SolverReport gs = test::solve_file(file, *solver, plain, s1);
  const SolverReport aa = test::solve_file(file, *solver, accelerated, s2);
  REQUIRE(gs.converged());
  CHECK(aa.converged());
  CHECK(independent_error(file, s2) <= 1e-6 * (1 + 1e-9));
  const int d = file.dimension();
  for (int a = 0; a < file.contacts(); ++a) {
    const double rn = s2.r[d * a];
    const double rt = s2.r.segment(d * a + 1, d - 1).norm();
    const double mu = file.kind == FclibKind::global ? file.global.mu[a] : file.local.mu[a];
    CHECK(rn >= 0.0);
    CHECK(rt <= mu * rn * (1 + 1e-12) + 1e-300);
  }
  WARN(name << ": " << gs.iterations << " sweeps plain, " << aa.iterations << " with Anderson memory " << memory);
  return {gs.iterations, aa.iterations};
}
}  // namespace

// nsgs.anderson_memory: Anderson acceleration of the sweeps. On the shared problems where
// plain Gauss-Seidel is slow it takes several times fewer sweeps to the same tolerance
// (measured: Capsules 1240 -> 96, fc2d_02020 1064 -> 202, SliderCrank 266 -> 3), and it
// never takes more on the others; the iterate stays admissible (r_a in K_a).
TEST_CASE("nsgs with Anderson acceleration: fewer sweeps to the same error, admissible iterates", "[shared][nsgs]") {
  const std::string name = GENERATE(from_range(test::shared_problem_files()));
  INFO(name);
  const auto [plain, mixed] = anderson_against_plain(name, 2);
  CHECK(mixed <= plain);
  if (plain > 200) CHECK(3 * mixed <= plain);
}

// Larger Anderson memories: the first pass keeps up to 7 other columns in registers and
// takes the rest as dot products after it (nsgs.cpp, Anderson::step); both paths mix.
TEST_CASE("nsgs with a larger Anderson memory: converged, admissible, fewer sweeps than plain", "[shared][nsgs]") {
  const std::string name = GENERATE(as<std::string>{}, "Capsules-i125-1213.hdf5", "fc2d_granularflowonwall_02020_00213.hdf5");
  const int memory = GENERATE(5, 12);
  INFO(name << ", memory " << memory);
  const auto [plain, mixed] = anderson_against_plain(name, memory);
  CHECK(3 * mixed <= plain);
}
