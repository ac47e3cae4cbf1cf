// nscd bench-step: the cost of a time step of the engine on dense packings, split
// into detection, assembly, solve and update (issue: contact/ speed targets), and the
// cost of the general path against the scene's shortcuts (mu = 0, disks).
//
//   nscd bench-step [--particles 500,2000,8000] [--eta 0.4] [--steps 200] [--solver nsgs]
//   nscd bench-step --from RUN,... [--snapshot NAME] [--steps 200] [--per-step FILE.csv] [--dump-steps N,...]
//                   [--dump-unconverged K] [--dump-form local|global]
//   [--threads 1,2]: each thread count from the same start, the speed-up per phase
//   (and the nsgs flags of `nscd solve`: --anderson, --sweep, --relaxation, ...)
//
// This file: the flags, their help (the defaults are bench_step::Settings' in-class
// values) and their checks, all before anything runs. The workloads: bench_step.hpp.

#include "experiments/bench/bench_step_command.hpp"

#include "experiments/bench/bench_step.hpp"
#include "experiments/cli/solver_flags.hpp"

#include <cmath>
#include <iostream>
#include <sstream>

namespace nscd {

namespace {

using bench_step::Settings;

constexpr int kMaxInteger = 1 << 30;  // the bound of --particles and --dump-steps values

using cli::number;

std::string joined(const std::vector<int>& values) {
  std::string out;
  for (const int v : values) out += (out.empty() ? "" : ",") + std::to_string(v);
  return out;
}

// The help quotes Settings' in-class defaults.
const std::vector<cli::OptionSpec>& bench_step_options() {
  static const std::vector<cli::OptionSpec> specs = [] {
    const Settings d;
    std::vector<cli::OptionSpec> v = {
      {"particles", true, "packing sizes (default " + joined(d.particles) + ")", "N,..."},
      {"eta", true, "elongation of the RCR (default " + number(d.eta) + ")", "E"},
      {"steps", true, "timed steps per packing (default " + std::to_string(d.steps) + ")", "N"},
      {"settle", true, "untimed compaction steps before timing (default " + std::to_string(d.settle) + ")", "N"},
      {"solver", true, "backend (default " + d.solver + ")", "NAME"},
      {"tol", true, "solver tolerance (default " + number(d.tolerance) + "; with --from: the runs' own unless given)", "T"},
      {"max-iter", true, "with --from: the solver's iterations per step at most (default: the runs' own)", "N"},
      {"from", true, "biaxial run folders: time the first shear steps from their compacted packings", "RUN,..."},
      {"snapshot", true, "with --from: start from RUN/snapshots/NAME.h5 (default " + d.snapshot + "; e.g. eps_q_0.2000)", "NAME"},
      {"per-step", true, "with --from: write each timed step's contacts, sweeps, error and seconds as CSV", "FILE.csv"},
      {"fallback", true, "with --from: the hybrid policy's second backend (StepOptions::fallback_solver; default: the run's, none: off)", "NAME"},
      {"fallback-after", true, "with --from: try the fallback every N iterations of the first backend, which goes on undisturbed (StepOptions::fallback_after; default: the run's, 0: only at the cap)", "N"},
      {"fallback-max-iterations", true, "with --from: the fallback's cap where the first backend ends above the tolerance (StepOptions::fallback_max_iterations; default: the run's)", "N"},
      {"fallback-try-iterations", true, "with --from: the cap of each try every --fallback-after iterations (StepOptions::fallback_try_iterations; default: the run's)", "N"},
      {"dump-steps", true, "with --from: write these shear steps' local problems (1-based) as RUN/dumps/shear_step_N.hdf5 (NAME_step_N.hdf5 with --snapshot)", "N,..."},
      {"dump-unconverged", true, "with --from: also write the first K other timed steps that end above the tolerance (at the sweep cap), named as --dump-steps (default " + std::to_string(d.dump_unconverged) + ")", "K"},
      {"threads", true, "thread counts to time, each from the same start (0 = OMP_NUM_THREADS if set, else 1; default " + joined(d.threads) + "); with more than one, the speed-up per phase over the first and whether the steps gave the same bits", "N,..."},
      {"dump-form", true, std::string("with --from: local (W, q") + (d.dump_global ? "" : "; default") + ") or global (M, H, f, w" + (d.dump_global ? "; default" : "") + ": the same problem in a file 3.5 times smaller)", "FORM"},
      {"help", false, "show this help"},
    };
    // The engine's nsgs defaults (time_stepping_solver_options): plain sweeps.
    const std::vector<cli::OptionSpec> nsgs = cli::nsgs_flag_specs(time_stepping_solver_options().nsgs);
    v.insert(v.end() - 1, nsgs.begin(), nsgs.end());
    return v;
  }();
  return specs;
}

// A comma-separated list of whole numbers in [min_value, max_value], or the default list
// when the option is not given.
std::vector<int> integer_list(const cli::Arguments& args, const std::string& option, const std::vector<int>& fallback,
                              int min_value, int max_value, const std::string& what) {
  if (!args.has(option)) return fallback;
  std::vector<int> out;
  for (const std::string& text : args.list(option, "")) {
    const double n = cli::parse_real(option, text);
    if (!(n >= min_value && n <= max_value && n == std::floor(n)))
      throw cli::UsageError("option --" + option + ": '" + text + "' is not " + what);
    out.push_back(static_cast<int>(n));
  }
  return out;
}

// The flags that only make sense with --from, and those that --from replaces.
void check_from_flags(const cli::Arguments& args) {
  const bool from = args.has("from");
  for (const char* o : {"dump-steps", "dump-unconverged", "dump-form", "per-step", "fallback", "fallback-after",
                        "fallback-max-iterations", "fallback-try-iterations", "snapshot", "max-iter"})
    if (args.has(o) && !from) throw cli::UsageError(std::string("option --") + o + ": needs --from");
  if (from)
    for (const char* o : {"particles", "eta", "settle", "solver"})
      if (args.has(o))
        throw cli::UsageError(std::string("option --") + o + ": --from takes the runs' own packings and solver settings");
}

// The dense packings' flags.
void read_packing_flags(const cli::Arguments& args, Settings& s) {
  s.particles = integer_list(args, "particles", s.particles, 1, kMaxInteger, "a size >= 1");
  s.eta = args.real("eta", s.eta);
  if (!(s.eta >= 0.0 && s.eta < 1.0)) throw cli::UsageError("option --eta: must be in [0, 1)");
  s.settle = args.integer("settle", s.settle, 0);
  s.solver = args.text("solver", s.solver);
  if (!find_solver(s.solver)) throw cli::UsageError("option --solver: unknown backend '" + s.solver + "'");
  s.tolerance = args.positive("tol", s.tolerance);
}

// The flags of --from.
void read_shear_flags(const cli::Arguments& args, Settings& s) {
  s.runs = args.list("from", "");
  s.tolerance = args.positive("tol", s.tolerance);  // applied only when given (shear_step_options)
  s.max_iterations = args.integer("max-iter", s.max_iterations, 1);  // the same
  s.snapshot = args.text("snapshot", s.snapshot);
  if (s.snapshot.empty() || s.snapshot.find('/') != std::string::npos || s.snapshot == "." || s.snapshot == "..")
    throw cli::UsageError("option --snapshot: '" + s.snapshot +
                          "' is not a snapshot name (a file name in RUN/snapshots, without .h5)");
  s.per_step_csv = args.text("per-step", "");
  if (args.has("per-step")) cli::check_writable(s.per_step_csv, "per-step");
  if (args.has("fallback")) {
    const std::string fallback = args.text("fallback", "");
    if (fallback != "none" && find_solver(fallback) == nullptr)
      throw cli::UsageError("option --fallback: unknown backend '" + fallback + "' (known: none, " + solver_names() + ")");
    s.fallback = fallback == "none" ? std::string() : fallback;
  }
  if (args.has("fallback-after")) s.fallback_after = args.integer("fallback-after", 0, 0);
  if (args.has("fallback-max-iterations")) s.fallback_max_iterations = args.integer("fallback-max-iterations", 1, 1);
  if (args.has("fallback-try-iterations")) s.fallback_try_iterations = args.integer("fallback-try-iterations", 1, 1);
  s.dump_steps = integer_list(args, "dump-steps", s.dump_steps, 1, kMaxInteger, "a step number >= 1");
  s.dump_unconverged = args.integer("dump-unconverged", s.dump_unconverged, 0);
  const std::string form = args.text("dump-form", s.dump_global ? "global" : "local");
  if (form != "local" && form != "global")
    throw cli::UsageError("option --dump-form: '" + form + "' is not local or global");
  s.dump_global = form == "global";
}

// Every flag, checked before anything is printed or written.
Settings read_settings(const cli::Arguments& args) {
  Settings s;
  check_from_flags(args);
  if (args.has("from"))
    read_shear_flags(args, s);
  else
    read_packing_flags(args, s);
  s.steps = args.integer("steps", s.steps, 1);
  s.threads = integer_list(args, "threads", s.threads, 0, 4096, "a thread count >= 0");
  for (int& n : s.threads) n = resolved_threads(n);
  // The nsgs flags, on the engine's options (each workload applies them to its own).
  SolverOptions probe = time_stepping_solver_options();
  cli::apply_nsgs_flags(args, probe.nsgs);
  if (std::string why = probe.validate(); !why.empty()) throw cli::UsageError(why);
  return s;
}

}  // namespace

int bench_step_command(int argc, char** argv) {
  cli::Arguments args(argc, argv, 2, bench_step_options());
  if (args.has("help")) {
    std::cout << "usage: nscd bench-step [options]\n\nTimes the engine's steps on dense RCR packings "
                 "(seconds per particle per step, split by phase)\nand the shortcuts of frictionless disks "
                 "scenes against the general path.\n\noptions:\n"
              << cli::help_text(bench_step_options());
    return 0;
  }
  const Settings settings = read_settings(args);
  if (settings.runs.empty())
    bench_step::bench_packings(settings, args);
  else
    bench_step::bench_shear(settings, args);
  return 0;
}

}  // namespace nscd
