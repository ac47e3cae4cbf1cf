// Threads in the backends (SolverOptions::threads) on the shared problems of data/fclib:
// nsgs' coloured and domains sweeps reach 1e-6 on each, and nsgs (each sweep), pg and
// fb-newton give the same bits on 1 and 2 threads. (The engine's larger problems, where
// every parallel loop runs in parallel: tests/contact/test_threads.cpp.)
#include <catch2/catch.hpp>

#include "formulation/fclib.hpp"
#include "solvers/solver.hpp"
#include "problems.hpp"
#include "support.hpp"

#include <cstring>
#include <string>

using namespace nscd;

namespace {

bool same_bits(const Vector& a, const Vector& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) == 0;
}

}  // namespace

TEST_CASE("nsgs' coloured and domains sweeps reach 1e-6 on every shared problem", "[threads][shared][nsgs]") {
  const std::string name = GENERATE(from_range(test::shared_problem_files()));
  const SweepOrder sweep = GENERATE(SweepOrder::coloured, SweepOrder::domains);
  INFO(name << ", sweep " << sweep_order_name(sweep));
  const FclibFile file = read_fclib(test::shared_problem(name));
  SolverOptions options;
  options.tolerance = 1e-6;
  options.max_iterations = 20000;
  options.nsgs.sweep = sweep;
  options.nsgs.domains = 4;
  options.threads = 2;
  Solution s;
  const SolverReport report = test::solve_file(file, "nsgs", options, s);
  INFO(to_string(report.status) << ": " << report.message << ", " << report.iterations << " sweeps, err "
                                << report.error);
  CHECK(report.status == SolverStatus::converged);
  CHECK(report.error <= 1e-6);
}

TEST_CASE("1 and 2 threads give the same bits on every shared problem", "[threads][shared]") {
  const std::string name = GENERATE(from_range(test::shared_problem_files()));
  const FclibFile file = read_fclib(test::shared_problem(name));
  for (const char* backend : {"nsgs", "nsgs-coloured", "nsgs-domains", "pg", "fb-newton"}) {
    INFO(name << ", " << backend);
    Solution s[2];
    SolverReport report[2];
    for (int k = 0; k < 2; ++k) {
      SolverOptions options;
      options.tolerance = 1e-6;
      options.max_iterations = 500;
      options.threads = k + 1;
      std::string solver = backend;
      if (solver == "nsgs-coloured" || solver == "nsgs-domains") {
        options.nsgs.sweep = solver == "nsgs-coloured" ? SweepOrder::coloured : SweepOrder::domains;
        solver = "nsgs";
      }
      report[k] = test::solve_file(file, solver, options, s[k]);
    }
    CHECK(report[0].status == report[1].status);
    CHECK(report[0].iterations == report[1].iterations);
    CHECK(std::memcmp(&report[0].error, &report[1].error, sizeof(double)) == 0);
    CHECK(same_bits(s[0].r, s[1].r));
    CHECK(same_bits(s[0].u, s[1].u));
  }
}
