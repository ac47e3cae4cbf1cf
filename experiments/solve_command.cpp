#include "experiments/solve_command.hpp"

#include "experiments/cli.hpp"
#include "experiments/solver_flags.hpp"
#include "formulation/fclib.hpp"
#include "solvers/solver.hpp"

#include <cstdio>
#include <iostream>
#include <sstream>

namespace nscd {

namespace {

const std::vector<cli::OptionSpec>& solve_options() {
  static const std::vector<cli::OptionSpec> specs = [] {
    std::vector<cli::OptionSpec> v = {
      {"solver", true, "backend name (default nsgs); `nscd solvers` lists them", "NAME"},
      {"tol", true, "tolerance on err of formulation.md section 4 (default 1e-8)", "T"},
      {"max-iter", true, "maximum iterations (default 10000)", "N"},
      {"time-limit", true, "wall-time limit of the solve in seconds (default none)", "S"},
      {"check-every", true, "evaluate the error every k iterations (default 1)", "K"},
      {"guess", true, "warm start from /guesses/K of the file (1-based)", "K"},
      {"out", true, "write the problem and its /solution as an FCLIB file", "FILE.hdf5"},
      {"history", true, "write the history as CSV: iteration,seconds,error", "FILE.csv"},
      {"verbose", false, "print every iteration's error on stderr"},
      {"help", false, "show this help"},
    };
    const std::vector<cli::OptionSpec> nsgs = cli::nsgs_flag_specs(SolverOptions{}.nsgs);
    v.insert(v.end() - 2, nsgs.begin(), nsgs.end());
    return v;
  }();
  return specs;
}

}  // namespace

int solve_command(int argc, char** argv) {
  cli::Arguments args(argc, argv, 2, solve_options());
  if (args.has("help")) {
    std::cout << "usage: nscd solve PROBLEM.hdf5 [options]\n\n"
                 "Solves one FCLIB problem (fclib_local or fclib_global, 2D or 3D) and prints one\n"
                 "JSON line: problem, formulation, d, contacts, solver, status, iterations, error,\n"
                 "max_contact_error, equation_residual, seconds. Exit code 0 when converged, 3 when\n"
                 "the solver stopped without reaching the tolerance, 2 on bad input.\n\noptions:\n"
              << cli::help_text(solve_options());
    return 0;
  }
  if (args.positional().size() != 1)
    throw cli::UsageError("solve needs exactly one problem file (got " +
                          std::to_string(args.positional().size()) + ")");
  const std::string path = args.positional()[0];

  const std::string solver_name = args.text("solver", "nsgs");
  const SolverEntry* entry = find_solver(solver_name);
  if (!entry) throw cli::UsageError("option --solver: unknown backend '" + solver_name + "' (known: " + solver_names() + ")");

  SolverOptions options;
  options.tolerance = args.positive("tol", options.tolerance);
  options.max_iterations = args.integer("max-iter", options.max_iterations, 1);
  options.time_limit = args.positive("time-limit", options.time_limit);
  options.check_every = args.integer("check-every", options.check_every, 1);
  cli::apply_nsgs_flags(args, options.nsgs);
  options.verbosity = args.has("verbose") ? 2 : 0;
  options.record_history = true;
  if (std::string why = options.validate(); !why.empty()) throw cli::UsageError(why);
  if (args.has("out")) cli::check_writable(args.text("out", ""), "out");
  if (args.has("history")) cli::check_writable(args.text("history", ""), "history");

  FclibFile file;
  cli::guard_hdf5_read(path, [&] { file = read_fclib(path); });  // throws FclibError (exit 2)
  if (args.has("guess")) {
    const int k = args.integer("guess", 1, 1);
    if (k > static_cast<int>(file.guesses.size()))
      throw cli::UsageError("option --guess: " + path + " has " + std::to_string(file.guesses.size()) + " guesses");
    options.warm_start = file.guesses[k - 1].r;
  }
  const int d = file.dimension();
  if (std::string why = unsupported_reason(*entry, d, file.contacts()); !why.empty())
    throw cli::UsageError("option --solver: " + why);

  auto solver = entry->make();
  Solution solution;
  const bool global = file.kind == FclibKind::global;
  const SolverReport report = global ? solver->solve_global(file.global, options, solution)
                                     : solver->solve(file.local, options, solution);

  if (args.has("out")) {
    FclibFile out = file;
    out.solution = solution;
    write_fclib(args.text("out", ""), out);
  }
  if (args.has("history")) cli::write_text_atomically(args.text("history", ""), cli::history_csv(report));

  cli::JsonLine line;
  line.add("problem", path)
      .add("formulation", global ? "global" : "local")
      .add("d", d)
      .add("contacts", file.contacts())
      .add("solver", solver_name)
      .add("tolerance", options.tolerance)
      .add("status", to_string(report.status))
      .add("message", report.message)
      .add("iterations", report.iterations)
      .add("error", report.error)
      .add("max_contact_error", report.max_contact_error);
  if (global) line.add("equation_residual", report.equation_residual);
  line.add("seconds", report.seconds);
  std::cout << line.str() << std::endl;
  if (report.status == SolverStatus::invalid_input) return 2;
  return report.converged() ? 0 : 3;
}

}  // namespace nscd
