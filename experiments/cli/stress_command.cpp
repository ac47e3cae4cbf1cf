// nscd stress: every registered backend on families of hard, hand-made local problems.
//
//   nscd stress [--out FILE.csv] [--tol T] [--time-limit S]   (defaults: stress_solver_options)
//
// The problems are the hard hand-made families of the problem zoo
// (formulation/zoo/zoo.hpp: zoo::hard_cases).
//
// The error reported is recomputed with local_error on the returned r (not the
// backend's own report). A row is `nonfinite` when r or u holds a non-finite value
// (or has the wrong size) and not `honest` when the backend reported `converged`
// with the recomputed error above the tolerance. Exit code 0 when no row is
// non-finite, dishonest or threw, else 3.

#include "experiments/cli/stress_command.hpp"

#include "experiments/cli/cli.hpp"
#include "formulation/error.hpp"
#include "formulation/zoo/zoo.hpp"
#include "solvers/solver.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace nscd {

namespace {

// The solver options of every stress solve: SolverOptions{} to a tight tolerance, capped
// in iterations and wall time per solve, without history (--tol and --time-limit
// override their fields).
SolverOptions stress_solver_options() {
  SolverOptions options;
  options.tolerance = 1e-8;
  options.max_iterations = 20000;
  options.time_limit = 10.0;
  options.record_history = false;
  return options;
}

using cli::number;

// The help quotes stress_solver_options().
const std::vector<cli::OptionSpec>& stress_options() {
  static const std::vector<cli::OptionSpec> specs = [] {
    const SolverOptions d = stress_solver_options();
    return std::vector<cli::OptionSpec>{
        {"out", true, "write the table as CSV to this file (atomically)", "FILE.csv"},
        {"tol", true, "solver tolerance (default " + number(d.tolerance) + ")", "T"},
        {"time-limit", true, "seconds of wall time per solve (default " + number(d.time_limit) + ")", "S"},
        {"help", false, "show this help"},
    };
  }();
  return specs;
}

struct Row {
  std::string family, parameter, backend, status;
  int d = 0, contacts = 0, iterations = 0;
  double error = std::numeric_limits<double>::quiet_NaN();
  double seconds = 0.0;
  bool supported = true, nonfinite = false, honest = true, reported_converged = false, reached = false, threw = false;
};

bool all_finite(const Vector& x) { return x.allFinite(); }

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

// One backend on one problem: the status, and the error recomputed on its r.
Row run_case(const zoo::HardCase& c, const SolverEntry& e, const SolverOptions& options) {
  const LocalProblem& p = c.problem;
  Row row;
  row.family = c.family;
  row.parameter = c.parameter;
  row.backend = e.name;
  row.d = p.dimension;
  row.contacts = p.contacts();
  const std::string why = unsupported_reason(e, p.dimension, p.contacts());
  if (!why.empty()) {
    row.supported = false;
    row.status = "unsupported";
    return row;
  }
  Solution sol;
  SolverReport report;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    auto solver = e.make();
    report = solver->solve(p, options, sol);
    row.status = to_string(report.status);
  } catch (const std::exception& ex) {
    row.threw = true;
    row.status = std::string("exception: ") + ex.what();
  }
  row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  row.iterations = report.iterations;
  row.reported_converged = !row.threw && report.converged();
  const bool sizes_ok = sol.r.size() == p.size() && sol.u.size() == p.size();
  row.nonfinite = !row.threw && (!sizes_ok || !all_finite(sol.r) || !all_finite(sol.u));
  if (!row.threw && !sizes_ok) row.status += " (wrong r/u size)";
  if (sol.r.size() == p.size() && all_finite(sol.r)) row.error = local_error(p, sol.r).error;
  row.reached = row.error <= options.tolerance;
  row.honest = !(row.reported_converged && !row.reached);
  return row;
}

void print_row(const Row& row) {
  std::printf("%-14s %-32s %2d %4d %-10s %-20s %7d %11.3e %9.2e %9s %6s\n", row.family.c_str(), row.parameter.c_str(),
              row.d, row.contacts, row.backend.c_str(), row.status.c_str(), row.iterations, row.error, row.seconds,
              row.supported ? (row.nonfinite ? "yes" : "no") : "-", row.supported ? (row.honest ? "yes" : "no") : "-");
  std::fflush(stdout);
}

void write_csv(const std::string& out, const std::vector<Row>& rows) {
  std::ostringstream csv;
  csv << "family,parameter,d,contacts,backend,status,iterations,error,seconds,nonfinite,honest\n";
  csv.precision(6);
  for (const Row& r : rows)
    csv << csv_field(r.family) << ',' << csv_field(r.parameter) << ',' << r.d << ',' << r.contacts << ','
        << csv_field(r.backend) << ',' << csv_field(r.status) << ',' << r.iterations << ',' << std::scientific
        << r.error << ',' << r.seconds << std::defaultfloat << ',' << (r.supported ? (r.nonfinite ? "yes" : "no") : "")
        << ',' << (r.supported ? (r.honest ? "yes" : "no") : "") << '\n';
  cli::write_text_atomically(out, csv.str());
}

// The table per backend; returns the count of non-finite, dishonest or throwing rows.
int print_per_backend(const std::vector<Row>& rows, double tol) {
  std::printf("\nPer backend (converged: reported; reached: recomputed error <= %g)\n", tol);
  std::printf("%-10s %6s %11s %9s %7s %9s %9s %10s %9s\n", "backend", "cases", "unsupported", "converged", "reached",
              "nonfinite", "dishonest", "exceptions", "seconds");
  int bad = 0;
  for (const SolverEntry& e : solver_registry()) {
    int n = 0, unsupported = 0, conv = 0, reached = 0, nonfinite = 0, dishonest = 0, threw = 0;
    double seconds = 0.0;
    for (const Row& r : rows) {
      if (r.backend != e.name) continue;
      if (!r.supported) {
        ++unsupported;
        continue;
      }
      ++n;
      conv += r.reported_converged;
      reached += r.reached;
      nonfinite += r.nonfinite;
      dishonest += !r.honest;
      threw += r.threw;
      seconds += r.seconds;
    }
    bad += nonfinite + dishonest + threw;
    std::printf("%-10s %6d %11d %9d %7d %9d %9d %10d %9.2f\n", e.name.c_str(), n, unsupported, conv, reached, nonfinite,
                dishonest, threw, seconds);
  }
  return bad;
}

// One family's line (and its problems no backend reached); true when every problem of
// the family is covered (reached by at least one backend).
bool print_family(const std::string& f, const std::vector<zoo::HardCase>& cases, const std::vector<Row>& rows) {
  int problems = 0, covered = 0;
  std::map<std::string, int> reached_by;
  std::map<std::string, double> seconds_by;
  std::vector<std::string> uncovered;
  for (const zoo::HardCase& c : cases) {
    if (c.family != f) continue;
    ++problems;
    bool any = false;
    double best = std::numeric_limits<double>::infinity();
    std::string best_backend;
    for (const Row& r : rows) {
      if (r.family != f || r.parameter != c.parameter || !r.supported) continue;
      if (r.reached) {
        any = true;
        ++reached_by[r.backend];
      }
      seconds_by[r.backend] += r.seconds;
      if (r.error < best) {
        best = r.error;
        best_backend = r.backend;
      }
    }
    if (any) {
      ++covered;
    } else {
      char buf[256];
      std::snprintf(buf, sizeof buf, "%s (best %s %.2e)", c.parameter.c_str(), best_backend.c_str(), best);
      uncovered.push_back(buf);
    }
  }
  std::string best;
  int best_count = -1;
  for (const SolverEntry& e : solver_registry()) {
    const int k = reached_by.count(e.name) ? reached_by[e.name] : 0;
    if (!seconds_by.count(e.name)) continue;
    if (k > best_count || (k == best_count && seconds_by[e.name] < seconds_by[best])) {
      best = e.name;
      best_count = k;
    }
  }
  // Does a single backend reach tol on every problem of the family?
  std::string every;
  for (const auto& [name, k] : reached_by)
    if (k == problems) every += (every.empty() ? "" : ",") + name;
  std::printf("  %-14s %2d problems, covered %2d; best %s (%d/%d); reaching tol on all: %s\n", f.c_str(), problems,
              covered, best.c_str(), best_count, problems, every.empty() ? "none" : every.c_str());
  for (const auto& u : uncovered) std::printf("      not reached by any backend: %s\n", u.c_str());
  return covered == problems;
}

// Per family: does at least one backend reach tol on every problem of the family?
bool print_per_family(const std::vector<zoo::HardCase>& cases, const std::vector<Row>& rows, double tol) {
  std::printf("\nPer family (a problem is covered when at least one backend reached %g on it)\n", tol);
  std::vector<std::string> families;
  for (const zoo::HardCase& c : cases)
    if (std::find(families.begin(), families.end(), c.family) == families.end()) families.push_back(c.family);
  bool all_covered = true;
  for (const std::string& f : families) all_covered = print_family(f, cases, rows) && all_covered;
  return all_covered;
}

}  // namespace

int stress_command(int argc, char** argv) {
  cli::Arguments args(argc, argv, 2, stress_options());
  if (args.has("help")) {
    std::cout << "usage: nscd stress [options]\n\nRuns every registered backend on families of hard hand-made local "
                 "problems (mass ratios,\nfriction, redundant contacts, scales, degeneracies, huge q) and checks that "
                 "none returns a\nnon-finite r or u or reports converged above the tolerance (exit code 3 if one "
                 "does).\n\noptions:\n"
              << cli::help_text(stress_options());
    return 0;
  }
  if (!args.positional().empty()) throw cli::UsageError("unexpected argument '" + args.positional().front() + "'");
  SolverOptions options = stress_solver_options();
  options.tolerance = args.positive("tol", options.tolerance);
  options.time_limit = args.positive("time-limit", options.time_limit);
  const double tol = options.tolerance, time_limit = options.time_limit;
  const std::string out = args.text("out", "");
  if (!out.empty()) cli::check_writable(out, "out");
  if (const std::string why = options.validate(); !why.empty()) throw cli::UsageError(why);

  const std::vector<zoo::HardCase> cases = zoo::hard_cases();
  const auto& registry = solver_registry();
  std::vector<Row> rows;
  const auto start = std::chrono::steady_clock::now();

  std::printf("nscd stress: %zu problems x %zu backends, tolerance %g, max_iterations %d, time limit %g s\n\n",
              cases.size(), registry.size(), tol, options.max_iterations, time_limit);
  std::printf("%-14s %-32s %2s %4s %-10s %-20s %7s %11s %9s %9s %6s\n", "family", "parameter", "d", "nc", "backend",
              "status", "iter", "error", "seconds", "nonfinite", "honest");
  for (const zoo::HardCase& c : cases)
    for (const SolverEntry& e : registry) {
      rows.push_back(run_case(c, e, options));
      print_row(rows.back());
    }
  if (!out.empty()) write_csv(out, rows);
  const int bad = print_per_backend(rows, tol);
  const bool all_covered = print_per_family(cases, rows, tol);
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("\nAt least one backend reached %g on every problem of every family: %s\n", tol, all_covered ? "yes" : "NO");
  std::printf("Non-finite, dishonest or throwing results: %d  (%.1f s in all)\n", bad, total);
  if (!out.empty()) std::printf("CSV written to %s\n", out.c_str());
  return bad == 0 ? 0 : 3;
}

}  // namespace nscd
