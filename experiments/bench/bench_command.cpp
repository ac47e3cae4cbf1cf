// nscd bench PROBLEMS... --solvers a,b --tol 1e-4,1e-6,1e-8 --out DIR
//
// For every (problem, solver, tolerance): status, iterations, error reached and
// wall seconds (best of --repeat runs; file reading excluded, Delassus assembly and
// factorisations included) into DIR/results.csv; each run's history into
// DIR/history/; DIR/summary.md (fastest solver per problem and tolerance); then the
// plots (work-precision per problem, Dolan-More performance profile per tolerance)
// by scripts/plot_bench.py.

#include "experiments/bench/bench_command.hpp"

#include "experiments/cli/cli.hpp"
#include "experiments/cli/solver_flags.hpp"
#include "formulation/fclib.hpp"
#include "solvers/defaults.hpp"
#include "solvers/solver.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>

namespace nscd {

namespace {

// The tolerances of a bench run without --tol, and its runs per case without --repeat.
constexpr const char* kBenchTolerances = "1e-4,1e-6,1e-8";
constexpr int kBenchRepeat = 1;

// The help quotes the values the command uses: bench_solver_options().
const std::vector<cli::OptionSpec>& bench_options() {
  static const std::vector<cli::OptionSpec> specs = [] {
    const SolverOptions d = bench_solver_options();
    std::ostringstream time_limit;
    time_limit << d.time_limit;
    return std::vector<cli::OptionSpec>{
        {"solvers", true, "comma-separated backends (default: all registered)", "A,B,..."},
        {"tol", true, std::string("comma-separated tolerances (default ") + kBenchTolerances + ")", "T1,T2,..."},
        {"time-limit", true, "wall-time limit per run in seconds (default " + time_limit.str() + ")", "S"},
        {"max-iter", true, "iteration limit per run (default " + std::to_string(d.max_iterations) + ")", "N"},
        {"check-every", true,
         "evaluate the error every k iterations, and (nsgs) where its estimate predicts the tolerance (default " +
             std::to_string(d.check_every) + ")",
         "K"},
        {"repeat", true, "runs per case; the best wall time is kept (default " + std::to_string(kBenchRepeat) + ")", "N"},
        cli::threads_flag_spec(d.threads),
        {"out", true, "output folder (created; results.csv, history/, summary.md, plots)", "DIR"},
        {"no-plots", false, "skip the matplotlib plots"},
        {"help", false, "show this help"},
    };
  }();
  return specs;
}

struct BenchRow {
  std::string problem;      // file stem
  std::string formulation;  // local | global
  int d = 0;
  int contacts = 0;
  std::string solver;
  double tolerance = 0.0;
  std::string status;  // SolverStatus, or "unsupported"
  std::string message;
  int iterations = 0;
  double error = std::numeric_limits<double>::quiet_NaN();
  double max_contact_error = std::numeric_limits<double>::quiet_NaN();
  double seconds = std::numeric_limits<double>::quiet_NaN();
  bool converged = false;
};

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += (c == '"') ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

std::string format_number(double x, const char* fmt = "%.6g") {
  if (!std::isfinite(x)) return "";
  char buf[40];
  std::snprintf(buf, sizeof buf, fmt, x);
  return buf;
}

std::string results_csv(const std::vector<BenchRow>& rows) {
  std::ostringstream out;
  out << "problem,formulation,d,contacts,solver,tolerance,status,iterations,error,max_contact_error,seconds,message\n";
  for (const auto& r : rows)
    out << r.problem << ',' << r.formulation << ',' << r.d << ',' << r.contacts << ',' << r.solver << ','
        << format_number(r.tolerance, "%g") << ',' << r.status << ',' << r.iterations << ','
        << format_number(r.error, "%.6e") << ',' << format_number(r.max_contact_error, "%.6e") << ','
        << format_number(r.seconds, "%.6e") << ',' << csv_field(r.message) << '\n';
  return out.str();
}

// Per problem and tolerance: the fastest converged solver and its time.
std::string summary_markdown(const std::vector<BenchRow>& rows, const std::vector<double>& tolerances,
                             const std::vector<std::string>& problems) {
  std::ostringstream out;
  out << "# nscd bench summary\n\nFastest solver reaching each tolerance (wall seconds, file reading "
         "excluded; assembly included). `-`: no solver converged.\n\n| problem | d | contacts |";
  for (double t : tolerances) out << " tol " << format_number(t, "%g") << " |";
  out << "\n|---|---|---|";
  for (std::size_t k = 0; k < tolerances.size(); ++k) out << "---|";
  out << '\n';
  for (const auto& p : problems) {
    const BenchRow* any = nullptr;
    for (const auto& r : rows)
      if (r.problem == p) any = &r;
    if (!any) continue;
    out << "| " << p << " | " << any->d << " | " << any->contacts << " |";
    for (double t : tolerances) {
      const BenchRow* best = nullptr;
      for (const auto& r : rows)
        if (r.problem == p && r.tolerance == t && r.converged && (!best || r.seconds < best->seconds)) best = &r;
      if (best)
        out << ' ' << best->solver << " " << format_number(best->seconds, "%.3g") << " s |";
      else
        out << " - |";
    }
    out << '\n';
  }
  out << "\n## All runs\n\n| problem | solver | tol | status | iterations | error | seconds |\n|---|---|---|---|---|---|---|\n";
  for (const auto& r : rows)
    out << "| " << r.problem << " | " << r.solver << " | " << format_number(r.tolerance, "%g") << " | " << r.status
        << " | " << r.iterations << " | " << format_number(r.error, "%.2e") << " | "
        << format_number(r.seconds, "%.3g") << " |\n";
  return out.str();
}

std::string sanitize(double tol) {
  std::string s = format_number(tol, "%g");
  std::replace(s.begin(), s.end(), '-', 'm');
  std::replace(s.begin(), s.end(), '+', 'p');
  return s;
}

// --solvers (default: every registered backend), each checked.
std::vector<std::string> bench_solvers(const cli::Arguments& args) {
  std::vector<std::string> solvers;
  if (args.has("solvers")) {
    solvers = args.list("solvers", "");
  } else {
    for (const auto& e : solver_registry()) solvers.push_back(e.name);
  }
  for (const auto& s : solvers)
    if (!find_solver(s)) throw cli::UsageError("option --solvers: unknown backend '" + s + "' (known: " + solver_names() + ")");
  return solvers;
}

// --tol, loosest first.
std::vector<double> bench_tolerances(const cli::Arguments& args) {
  std::vector<double> tolerances;
  for (const auto& t : args.list("tol", kBenchTolerances)) {
    const double v = cli::parse_real("tol", t);
    if (!(v > 0.0)) throw cli::UsageError("option --tol: tolerances must be > 0 (got " + t + ")");
    tolerances.push_back(v);
  }
  std::sort(tolerances.begin(), tolerances.end(), std::greater<double>());
  return tolerances;
}

// One (problem, solver, tolerance): the best wall time of `repeat` runs, and its report
// in `best`.
BenchRow run_bench_case(const std::string& name, const FclibFile& file, const std::string& solver_name, double tol,
                        const SolverOptions& defaults, int repeat, SolverReport& best) {
  const SolverEntry* entry = find_solver(solver_name);
  BenchRow row;
  row.problem = name;
  row.formulation = file.kind == FclibKind::global ? "global" : "local";
  row.d = file.dimension();
  row.contacts = file.contacts();
  row.solver = solver_name;
  row.tolerance = tol;
  if (std::string why = unsupported_reason(*entry, row.d, row.contacts); !why.empty()) {
    row.status = "unsupported";
    row.message = why;
    return row;
  }
  SolverOptions options = defaults;
  options.tolerance = tol;
  double best_seconds = std::numeric_limits<double>::infinity();
  for (int k = 0; k < repeat; ++k) {
    auto solver = entry->make();
    Solution solution;
    SolverReport report = file.kind == FclibKind::global ? solver->solve_global(file.global, options, solution)
                                                         : solver->solve(file.local, options, solution);
    if (report.seconds < best_seconds) {
      best_seconds = report.seconds;
      best = std::move(report);
    }
  }
  row.status = to_string(best.status);
  row.message = best.message;
  row.iterations = best.iterations;
  row.error = best.error;
  row.max_contact_error = best.max_contact_error;
  row.seconds = best.seconds;
  row.converged = best.converged();
  return row;
}

}  // namespace

int bench_command(int argc, char** argv) {
  namespace fs = std::filesystem;
  cli::Arguments args(argc, argv, 2, bench_options());
  if (args.has("help")) {
    std::cout << "usage: nscd bench PROBLEM.hdf5... --out DIR [options]\n\n"
                 "Runs every solver on every problem at every tolerance and writes DIR/results.csv,\n"
                 "DIR/history/PROBLEM__SOLVER__TOL.csv, DIR/summary.md, DIR/work_precision_PROBLEM.png\n"
                 "and DIR/performance_profile_TOL.png (plots by scripts/plot_bench.py, matplotlib).\n\noptions:\n"
              << cli::help_text(bench_options());
    return 0;
  }
  if (args.positional().empty()) throw cli::UsageError("bench needs at least one problem file");
  if (!args.has("out")) throw cli::UsageError("option --out is required");
  const std::vector<std::string> solvers = bench_solvers(args);
  const std::vector<double> tolerances = bench_tolerances(args);
  SolverOptions defaults = bench_solver_options();
  defaults.time_limit = args.positive("time-limit", defaults.time_limit);
  defaults.max_iterations = args.integer("max-iter", defaults.max_iterations, 1);
  defaults.check_every = args.integer("check-every", defaults.check_every, 1);
  defaults.threads = cli::threads_flag(args, defaults.threads);
  const int repeat = args.integer("repeat", kBenchRepeat, 1);
  const fs::path out = args.text("out", "");
  cli::check_output_folder(out.string(), "out");

  // Read everything first: a bad file stops the bench before anything is written.
  std::vector<std::pair<std::string, FclibFile>> problems;
  for (const auto& path : args.positional()) {
    FclibFile file;
    cli::guard_hdf5_read(path, [&] { file = read_fclib(path); });
    problems.emplace_back(fs::path(path).stem().string(), std::move(file));
  }

  fs::create_directories(out / "history");
  std::vector<BenchRow> rows;
  std::vector<std::string> problem_names;
  const int total = static_cast<int>(problems.size() * solvers.size() * tolerances.size());
  int done = 0;
  for (const auto& [name, file] : problems) {
    problem_names.push_back(name);
    for (const auto& solver_name : solvers)
      for (double tol : tolerances) {
        ++done;
        SolverReport best;
        const BenchRow row = run_bench_case(name, file, solver_name, tol, defaults, repeat, best);
        rows.push_back(row);
        if (row.status == "unsupported") continue;
        cli::write_text_atomically((out / "history" / (name + "__" + solver_name + "__" + sanitize(tol) + ".csv")).string(),
                                   cli::history_csv(best));
        std::fprintf(stderr, "[%d/%d] %s %s tol %g: %s, %d iterations, err %.2e, %.3g s\n", done, total, name.c_str(),
                     solver_name.c_str(), tol, row.status.c_str(), row.iterations, row.error, row.seconds);
      }
  }
  cli::write_text_atomically((out / "results.csv").string(), results_csv(rows));
  cli::write_text_atomically((out / "summary.md").string(), summary_markdown(rows, tolerances, problem_names));
  std::cout << "nscd bench: " << rows.size() << " runs; results in " << (out / "results.csv").string() << ", "
            << (out / "summary.md").string() << std::endl;
  if (!args.has("no-plots")) {
    const std::string script = std::string(NSCD_SOURCE_DIR) + "/scripts/plot_bench.py";
    const std::string command = "/usr/bin/python3 '" + script + "' '" + out.string() + "'";
    if (std::system(command.c_str()) != 0) {
      std::cerr << "nscd bench: plotting failed (" << command << "); the CSV and summary are complete\n";
      return 1;
    }
  }
  return 0;
}

}  // namespace nscd
