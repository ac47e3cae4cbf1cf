#include "experiments/cli/solve_command.hpp"

#include "experiments/cli/cli.hpp"
#include "experiments/cli/solver_flags.hpp"
#include "formulation/delassus.hpp"
#include "formulation/fclib.hpp"
#include "solvers/defaults.hpp"
#include "solvers/solver.hpp"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>

namespace nscd {

namespace {

using cli::number;

const char* triangular_mass_name(TriangularMassReading reading) {
  return reading == TriangularMassReading::as_given ? "as-given" : "symmetric";
}

// The backend without --solver.
constexpr const char* kDefaultSolver = "nsgs";

// The help quotes the values the command uses: standalone_solver_options().
const std::vector<cli::OptionSpec>& solve_options() {
  static const std::vector<cli::OptionSpec> specs = [] {
    const SolverOptions d = standalone_solver_options();
    std::vector<cli::OptionSpec> v = {
      {"solver", true, std::string("backend name (default ") + kDefaultSolver + "); `nscd solvers` lists them", "NAME"},
      {"tol", true, "tolerance on err of formulation.md section 4 (default " + number(d.tolerance) + ")", "T"},
      {"max-iter", true, "maximum iterations (default " + std::to_string(d.max_iterations) + ")", "N"},
      {"time-limit", true,
       "wall-time limit of the solve in seconds (default " +
           (std::isfinite(d.time_limit) ? number(d.time_limit) : std::string("none")) + ")",
       "S"},
      {"check-every", true,
       "evaluate the error every k iterations, and (nsgs) where its estimate predicts the tolerance "
       "(default " + std::to_string(d.check_every) + ")",
       "K"},
      {"guess", true, "warm start from /guesses/K of the file (1-based); ipm starts from it only with --ipm-warm-start", "K"},
      {"ipm-warm-start", false,
       "ipm: start from the warm start moved into the cones' interior (default: from its own interior point)"},
      {"triangular-mass", true,
       std::string("global M stored as one triangle: symmetric (one half of a symmetric M, mirrored) | "
                   "as-given (a triangular M, sparse LU) (default ") +
           triangular_mass_name(d.triangular_mass) + ")",
       "READING"},
      {"out", true,
       "write the problem (M as read) and its /solution (the best iterate, also when not converged) as an FCLIB file",
       "FILE.hdf5"},
      {"history", true, "write the history as CSV: iteration,seconds,error", "FILE.csv"},
      {"verbose", false, "print every iteration's error on stderr"},
      {"help", false, "show this help"},
    };
    std::vector<cli::OptionSpec> nsgs = cli::nsgs_flag_specs(d.nsgs);
    nsgs.push_back(cli::threads_flag_spec(d.threads));
    v.insert(v.end() - 2, nsgs.begin(), nsgs.end());
    return v;
  }();
  return specs;
}

// r and u of the problem's size, v of its dofs (global) or empty (local), all finite:
// a solution write_fclib accepts.
bool complete_solution(const FclibFile& file, const Solution& s) {
  const bool global = file.kind == FclibKind::global;
  const int size = global ? file.global.size() : file.local.size();
  const Eigen::Index v_size = global ? file.global.dofs() : 0;
  return s.r.size() == size && s.u.size() == size && s.v.size() == v_size && s.r.allFinite() &&
         s.u.allFinite() && s.v.allFinite();
}

}  // namespace

int solve_command(int argc, char** argv) {
  cli::Arguments args(argc, argv, 2, solve_options());
  if (args.has("help")) {
    std::cout << "usage: nscd solve PROBLEM.hdf5 [options]\n\n"
                 "Solves one FCLIB problem (fclib_local or fclib_global, 2D or 3D) and prints one\n"
                 "JSON line: problem, formulation, d, contacts, solver, status, iterations, error,\n"
                 "max_contact_error, equation_residual, seconds. Exit code 0 when converged, 3 when\n"
                 "the solver stopped without reaching the tolerance or failed (the JSON line is still\n"
                 "printed, and --out holds the best iterate), 2 on bad input (nothing written).\n\n"
                 "options:\n"
              << cli::help_text(solve_options());
    return 0;
  }
  if (args.positional().size() != 1)
    throw cli::UsageError("solve needs exactly one problem file (got " +
                          std::to_string(args.positional().size()) + ")");
  const std::string path = args.positional()[0];

  const std::string solver_name = args.text("solver", kDefaultSolver);
  const SolverEntry* entry = find_solver(solver_name);
  if (!entry) throw cli::UsageError("option --solver: unknown backend '" + solver_name + "' (known: " + solver_names() + ")");

  SolverOptions options = standalone_solver_options();
  options.tolerance = args.positive("tol", options.tolerance);
  options.max_iterations = args.integer("max-iter", options.max_iterations, 1);
  options.time_limit = args.positive("time-limit", options.time_limit);
  options.check_every = args.integer("check-every", options.check_every, 1);
  cli::apply_nsgs_flags(args, options.nsgs);
  if (args.has("ipm-warm-start")) options.ipm.use_warm_start = true;
  options.threads = cli::threads_flag(args, options.threads);
  if (args.has("triangular-mass")) {
    const std::string reading = args.text("triangular-mass", "");
    if (reading == "symmetric")
      options.triangular_mass = TriangularMassReading::symmetric_half;
    else if (reading == "as-given")
      options.triangular_mass = TriangularMassReading::as_given;
    else
      throw cli::UsageError("option --triangular-mass: '" + reading + "' is not one of symmetric, as-given");
  }
  options.verbosity = args.has("verbose") ? 2 : 0;
  options.record_history = true;
  if (std::string why = options.validate(); !why.empty()) throw cli::UsageError(why);
  if (args.has("out")) cli::check_writable(args.text("out", ""), "out");
  if (args.has("history")) cli::check_writable(args.text("history", ""), "history");

  FclibFile file;
  cli::guard_hdf5_read(path, [&] { file = read_fclib(path); });  // throws FclibError (exit 2)
  const Vector no_guess;
  const Vector* warm_start = &no_guess;  // r = 0, or the file's /guesses/K
  if (args.has("guess")) {
    const int k = args.integer("guess", 1, 1);
    if (k > static_cast<int>(file.guesses.size()))
      throw cli::UsageError("option --guess: " + path + " has " + std::to_string(file.guesses.size()) + " guesses");
    warm_start = &file.guesses[k - 1].r;
  }
  const int d = file.dimension();
  if (std::string why = unsupported_reason(*entry, d, file.contacts()); !why.empty())
    throw cli::UsageError("option --solver: " + why);

  auto solver = entry->make();
  Solution solution;
  const bool global = file.kind == FclibKind::global;
  SolverReport report = global ? solver->solve_global(file.global, options, *warm_start, solution)
                               : solver->solve(file.local, options, *warm_start, solution);

  // Bad input: nothing written. Otherwise (converged or not) the best iterate, or, when
  // the solve failed before it had one, the problem without a /solution.
  const bool bad_input = report.status == SolverStatus::invalid_input;
  if (args.has("out") && !bad_input) {
    FclibFile out = file;
    // The problem as solved: a one-triangle M read as half of a symmetric one is written in full.
    if (global) mirror_mass_triangle(file.global.M, options.triangular_mass, out.global.M);
    if (complete_solution(file, solution)) {
      out.solution = solution;
    } else {
      out.solution.reset();
      report.message += "; --out holds the problem without /solution (no iterate)";
    }
    write_fclib(args.text("out", ""), out);
  }
  if (args.has("history") && !bad_input)
    cli::write_text_atomically(args.text("history", ""), cli::history_csv(report));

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
