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
// Each packing is deposited, inscribed with RCR, compacted under sigma0 for a fixed
// number of steps (not timed), then stepped with friction 0.5 (timed). With --from, the
// timed steps are instead the first steps of the biaxial shear of each run folder
// (nscd biaxial --out RUN, or --set eps_q_max=0 for the compaction alone): its
// compacted packing RUN/snapshots/compacted.h5 (at
// equilibrium under sigma0 by the driver's criteria, friction on, top wall moving),
// stepped as the driver steps it: the paper's workload, at the same state for every size.
// --snapshot NAME starts from RUN/snapshots/NAME.h5 instead, a state of the shear itself
// (eps_q_0.2000: the residual state, where the second half of a run is spent).

#include "experiments/bench/bench_step_command.hpp"

#include "contact/snapshot.hpp"
#include "contact/stepper.hpp"
#include "experiments/granular/biaxial.hpp"
#include "experiments/cli/cli.hpp"
#include "experiments/granular/config.hpp"
#include "experiments/cli/solver_flags.hpp"

#include <algorithm>
#include <filesystem>
#include <optional>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <sstream>

namespace nscd {

namespace {

const std::vector<cli::OptionSpec>& bench_step_options() {
  static const std::vector<cli::OptionSpec> specs = [] {
    std::vector<cli::OptionSpec> v = {
      {"particles", true, "packing sizes (default 500,2000,8000)", "N,..."},
      {"eta", true, "elongation of the RCR (default 0.4)", "E"},
      {"steps", true, "timed steps per packing (default 200)", "N"},
      {"settle", true, "untimed compaction steps before timing (default 2000)", "N"},
      {"solver", true, "backend (default nsgs)", "NAME"},
      {"tol", true, "solver tolerance (default 1e-4)", "T"},
      {"from", true, "biaxial run folders: time the first shear steps from their compacted packings", "RUN,..."},
      {"snapshot", true, "with --from: start from RUN/snapshots/NAME.h5 (default compacted; e.g. eps_q_0.2000)", "NAME"},
      {"per-step", true, "with --from: write each timed step's contacts, sweeps, error and seconds as CSV", "FILE.csv"},
      {"fallback", true, "with --from: the hybrid policy's second backend (StepOptions::fallback_solver; default: the run's, none: off)", "NAME"},
      {"dump-steps", true, "with --from: write these shear steps' local problems (1-based) as RUN/dumps/shear_step_N.hdf5 (NAME_step_N.hdf5 with --snapshot)", "N,..."},
      {"dump-unconverged", true, "with --from: also write the first K other timed steps that end above the tolerance (at the sweep cap), named as --dump-steps (default 0)", "K"},
      {"threads", true, "thread counts to time, each from the same start (0 = OMP_NUM_THREADS if set, else 1; default 0); with more than one, the speed-up per phase over the first and whether the steps gave the same bits", "N,..."},
      {"dump-form", true, "with --from: local (W, q; default) or global (M, H, f, w: the same problem in a file 3.5 times smaller)", "FORM"},
      {"help", false, "show this help"},
    };
    // The engine's nsgs defaults (time_stepping_solver_options): plain sweeps.
    const std::vector<cli::OptionSpec> nsgs = cli::nsgs_flag_specs(time_stepping_solver_options().nsgs);
    v.insert(v.end() - 1, nsgs.begin(), nsgs.end());
    return v;
  }();
  return specs;
}

struct Totals {
  double detection = 0, assembly = 0, solve = 0, update = 0;
  long long iterations = 0;
  long long contacts = 0;
  int steps = 0;
  int unconverged = 0;   // steps that ended above the tolerance
  int fallbacks = 0;     // steps on which StepOptions::fallback_solver ran
  double worst_error = 0.0;
  double total() const { return detection + assembly + solve + update; }
  void add(const StepReport& r) {
    unconverged += !r.solver.converged();
    fallbacks += r.fallback;
    if (!r.solver.converged()) worst_error = std::max(worst_error, r.solver.error);
    detection += r.detection_seconds;
    assembly += r.assembly_seconds;
    solve += r.solve_seconds;
    update += r.update_seconds;
    iterations += r.solver.iterations;
    contacts += r.contacts;
    ++steps;
  }
};

const char* kHeader = "%9s %9s %12s %9s %9s %9s %9s %10s %12s %12s %10s %10s %8s\n";

void print_header() {
  std::printf(kHeader, "particles", "contacts", "s/particle", "detect%", "assembly%", "solve%", "update%", "iter/step",
              "vs LMGC90*", "unconverged", "fallbacks", "worst err", "threads");
}

void print_row(int n, const Totals& t, int threads) {
  const double per = t.total() / t.steps / n;
  std::printf("%9d %9.0f %12.3e %9.1f %9.1f %9.1f %9.1f %10.1f %11.0fx %12d %10d %10.2e %8d\n", n,
              double(t.contacts) / t.steps, per, 100 * t.detection / t.total(), 100 * t.assembly / t.total(),
              100 * t.solve / t.total(), 100 * t.update / t.total(), double(t.iterations) / t.steps, 5e-4 / per,
              t.unconverged, t.fallbacks, t.worst_error, threads);
}

// --threads N,...: the counts to time (0 = OMP_NUM_THREADS if set, else 1), each resolved.
std::vector<int> thread_counts(const cli::Arguments& args) {
  std::vector<int> counts;
  for (const std::string& text : args.list("threads", "0")) {
    const double n = cli::parse_real("threads", text);
    if (!(n >= 0 && n == std::floor(n) && n <= 4096))
      throw cli::UsageError("option --threads: '" + text + "' is not a thread count >= 0");
    counts.push_back(resolved_threads(static_cast<int>(n)));
  }
  return counts;
}

// The end state of a timed run, to compare thread counts bit for bit.
struct EndState {
  std::vector<double> values;
  explicit EndState(const Simulation& sim) {
    const Bodies& b = sim.bodies();
    for (const auto* v : {&b.x, &b.y, &b.theta, &b.vx, &b.vy, &b.omega}) values.insert(values.end(), v->begin(), v->end());
    values.insert(values.end(), sim.contacts().rn.begin(), sim.contacts().rn.end());
    values.insert(values.end(), sim.contacts().rt.begin(), sim.contacts().rt.end());
  }
  bool operator==(const EndState& o) const {
    return values.size() == o.values.size() &&
           std::equal(values.begin(), values.end(), o.values.begin(),
                      [](double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; });
  }
};

// The speed-up of each thread count over the first, per phase (the rest: the update of
// positions and velocities), and whether its steps ended in the same bits.
void print_speedups(const std::vector<int>& counts, const std::vector<Totals>& totals,
                    const std::vector<EndState>& ends) {
  if (counts.size() < 2) return;
  const Totals& base = totals.front();
  const auto ratio = [](double a, double b) { return b > 0.0 ? a / b : 0.0; };
  for (std::size_t k = 1; k < counts.size(); ++k) {
    const Totals& t = totals[k];
    std::printf("  %d threads over %d: detection %.2fx  assembly %.2fx  solve %.2fx  rest %.2fx  total %.2fx  "
                "(same bits: %s)\n",
                counts[k], counts.front(), ratio(base.detection, t.detection), ratio(base.assembly, t.assembly),
                ratio(base.solve, t.solve), ratio(base.update, t.update), ratio(base.total(), t.total()),
                ends[k] == ends.front() ? "yes" : "NO");
  }
}

// The biaxial shear from RUN/snapshots/compacted.h5, the walls driven as the driver
// drives them (drive_shear_walls, with RUN/parameters.toml).
int bench_shear(const std::vector<std::string>& runs, int steps, const cli::Arguments& args,
                const std::vector<int>& dump_steps, int dump_unconverged, bool dump_global) {
  const std::string name = args.text("snapshot", "compacted");
  if (name.empty() || name.find('/') != std::string::npos || name == "." || name == "..")
    throw cli::UsageError("option --snapshot: '" + name + "' is not a snapshot name (a file name in RUN/snapshots, without .h5)");
  // --per-step FILE.csv: one line per timed step (written at the end, atomically).
  std::optional<std::ostringstream> per_step;
  if (args.has("per-step")) {
    cli::check_writable(args.text("per-step", ""), "per-step");
    per_step.emplace();
    per_step->precision(10);
    *per_step << "run,step,contacts,sweeps,error,converged,seconds\n";
  }
  namespace fs = std::filesystem;
  if (name == "compacted")
    std::printf("Biaxial shear from compacted packings, %d timed steps each\n\n", steps);
  else
    std::printf("Biaxial shear from the runs' snapshots %s.h5, %d timed steps each\n\n", name.c_str(), steps);
  print_header();
  const std::vector<int> counts = thread_counts(args);
  for (const std::string& run : runs) {
    std::vector<Totals> totals;
    std::vector<EndState> ends;
    for (const int threads : counts) {
      const std::string snapshot = (fs::path(run) / "snapshots" / (name + ".h5")).string();
      const std::string parameters = (fs::path(run) / "parameters.toml").string();
      if (!fs::exists(snapshot)) throw cli::UsageError("option --from: " + snapshot + " does not exist");
      if (!fs::exists(parameters)) throw cli::UsageError("option --from: " + parameters + " does not exist");
      Config config;
      config.read_file(parameters);
      const BiaxialParameters p = BiaxialParameters::from_config(config);
      std::optional<Snapshot> read;
      cli::guard_hdf5_read(snapshot, [&] { read.emplace(read_snapshot(snapshot)); });
      Simulation sim = std::move(read->simulation);
      const ShearDrive drive = shear_drive(sim, read->metadata, snapshot);
      {
        // The run's own options, except the layouts that change only round-off: the
        // bench times the current kernels (a run compacted by older code stored its own).
        StepOptions o = sim.options();
        const StepOptions current;
        o.solver_options.nsgs.use_factors = current.solver_options.nsgs.use_factors;
        o.solver_options.nsgs.pack_factors = current.solver_options.nsgs.pack_factors;
        o.assemble_delassus = current.assemble_delassus;
        cli::apply_nsgs_flags(args, o.solver_options.nsgs);
        if (args.has("fallback")) {
          const std::string fallback = args.text("fallback", "");
          if (fallback != "none" && find_solver(fallback) == nullptr)
            throw cli::UsageError("option --fallback: unknown backend '" + fallback + "' (known: none, " + solver_names() + ")");
          o.fallback_solver = fallback == "none" ? std::string() : fallback;
        }
        o.threads = threads;
        if (std::string why = o.solver_options.validate(); !why.empty()) throw cli::UsageError(why);
        sim.set_options(o);
      }
      if (!dump_steps.empty() || dump_unconverged > 0) fs::create_directories(fs::path(run) / "dumps");
      int unconverged_dumped = 0;
      int particles = 0;
      for (int b = 0; b < sim.bodies().size(); ++b) particles += sim.bodies().shape[b] != ShapeKind::wall;
      Totals t;
      for (int k = 0; k < steps; ++k) {
        drive_shear_walls(p, drive, sim);
        const StepReport report = sim.step();
        t.add(report);
        const bool first_count = totals.empty();  // per-step lines and dumps: the first count only
        if (per_step && first_count)
          *per_step << run << ',' << k + 1 << ',' << report.contacts << ',' << report.solver.iterations << ','
                    << report.solver.error << ',' << (report.solver.converged() ? 1 : 0) << ',' << report.seconds()
                    << '\n';
        // The step's problem (W assembled after the timing) with its warm start as /guesses/1.
        bool dump = first_count && std::find(dump_steps.begin(), dump_steps.end(), k + 1) != dump_steps.end();
        if (first_count && !dump && !report.solver.converged() && unconverged_dumped < dump_unconverged) {
          ++unconverged_dumped;
          dump = true;
        }
        if (dump) {
          const std::string file =
              (fs::path(run) / "dumps" /
               ((name == "compacted" ? std::string("shear") : name) + "_step_" + std::to_string(k + 1) + ".hdf5"))
                  .string();
          if (dump_global)
            sim.dump_global_step(file);
          else
            sim.dump_step(file);
        }
      }
      print_row(particles, t, threads);
      totals.push_back(t);
      ends.emplace_back(sim);
    }
    print_speedups(counts, totals, ends);
  }
  std::printf("\n* the paper states 5e-4 s per particle per step for LMGC90 (13000 particles, AMD processor).\n");
  if (per_step) {
    cli::write_text_atomically(args.text("per-step", ""), per_step->str());
    std::printf("per-step sweeps and errors: %s\n", args.text("per-step", "").c_str());
  }
  return 0;
}

// Pushes the right and top walls with sigma0 (the compaction of the biaxial test).
void push(Simulation& sim, double sigma0) {
  Bodies& b = sim.bodies();
  const int n = b.size();
  const int right = n - 2, top = n - 1;
  const double width = (b.x[right] - b.radius[right]) - (b.x[n - 4] + b.radius[n - 4]);
  const double height = (b.y[top] - b.radius[top]) - (b.y[n - 3] + b.radius[n - 3]);
  b.control[right][0] = DofControl::free;
  b.control[top][1] = DofControl::free;
  b.dof_value[right][0] = -sigma0 * height;
  b.dof_value[top][1] = -sigma0 * width;
}

}  // namespace

int bench_step_command(int argc, char** argv) {
  cli::Arguments args(argc, argv, 2, bench_step_options());
  if (args.has("help")) {
    std::cout << "usage: nscd bench-step [options]\n\nTimes the engine's steps on dense RCR packings "
                 "(seconds per particle per step, split by phase)\nand the shortcuts of frictionless disk "
                 "scenes against the general path.\n\noptions:\n"
              << cli::help_text(bench_step_options());
    return 0;
  }
  std::vector<int> sizes;
  for (const auto& s : args.list("particles", "500,2000,8000")) {
    const int n = static_cast<int>(cli::parse_real("particles", s));
    if (n < 1) throw cli::UsageError("option --particles: sizes must be >= 1");
    sizes.push_back(n);
  }
  const double eta = args.real("eta", 0.4);
  if (!(eta >= 0.0 && eta < 1.0)) throw cli::UsageError("option --eta: must be in [0, 1)");
  const int steps = args.integer("steps", 200, 1);
  const int settle = args.integer("settle", 2000, 0);
  const std::string solver = args.text("solver", "nsgs");
  if (!find_solver(solver)) throw cli::UsageError("option --solver: unknown backend '" + solver + "'");
  const double tol = args.positive("tol", 1e-4);
  {
    // The nsgs flags are checked before anything is printed.
    SolverOptions probe = time_stepping_solver_options();
    cli::apply_nsgs_flags(args, probe.nsgs);
    thread_counts(args);
    if (std::string why = probe.validate(); !why.empty()) throw cli::UsageError(why);
  }
  std::vector<int> dump_steps;
  if (args.has("dump-steps"))
  for (const std::string& text : args.list("dump-steps", "")) {
    const double n = cli::parse_real("dump-steps", text);
    if (!(n >= 1 && n == std::floor(n))) throw cli::UsageError("option --dump-steps: '" + text + "' is not a step number >= 1");
    dump_steps.push_back(static_cast<int>(n));
  }
  if (!dump_steps.empty() && !args.has("from")) throw cli::UsageError("option --dump-steps: needs --from");
  const int dump_unconverged = args.integer("dump-unconverged", 0, 0);
  if (args.has("dump-unconverged") && !args.has("from")) throw cli::UsageError("option --dump-unconverged: needs --from");
  const std::string dump_form = args.text("dump-form", "local");
  if (dump_form != "local" && dump_form != "global")
    throw cli::UsageError("option --dump-form: '" + dump_form + "' is not local or global");
  if (args.has("dump-form") && !args.has("from")) throw cli::UsageError("option --dump-form: needs --from");
  if (args.has("per-step") && !args.has("from")) throw cli::UsageError("option --per-step: needs --from");
  if (args.has("fallback") && !args.has("from")) throw cli::UsageError("option --fallback: needs --from");
  if (args.has("snapshot") && !args.has("from")) throw cli::UsageError("option --snapshot: needs --from");
  if (args.has("from")) {
    for (const char* o : {"particles", "eta", "settle", "solver", "tol"})
      if (args.has(o))
        throw cli::UsageError(std::string("option --") + o + ": --from takes the runs' own packings and solver settings");
    return bench_shear(args.list("from", ""), steps, args, dump_steps, dump_unconverged, dump_form == "global");
  }

  std::printf("Dense packings of RCR (eta %.2f), friction 0.5, %s to %g, %d timed steps after %d compaction steps\n\n",
              eta, solver.c_str(), tol, steps, settle);
  print_header();
  const std::vector<int> counts = thread_counts(args);
  for (int n : sizes) {
    BiaxialParameters p;
    p.particles = n;
    p.eta = eta;
    p.solver = solver;
    p.tolerance = tol;
    p.anderson_memory = time_stepping_solver_options().nsgs.anderson_memory;  // the engine's default unless --anderson
    StepOptions o = biaxial_step_options(p);
    cli::apply_nsgs_flags(args, o.solver_options.nsgs);
    if (std::string why = o.solver_options.validate(); !why.empty()) throw cli::UsageError(why);
    o.threads = counts.back();
    Simulation settled(build_biaxial_scene(p), o);
    for (int k = 0; k < settle; ++k) {
      push(settled, p.sigma0);
      settled.step();
    }
    o.friction.set(0, 0, 0.5);
    // Each thread count from the settled state (a resumed copy: the same steps).
    std::vector<Totals> totals;
    std::vector<EndState> ends;
    for (const int threads : counts) {
      o.threads = threads;
      Simulation sim(settled.bodies(), o, settled.contacts(), settled.time(), settled.step_index(), settled.history());
      Totals t;
      for (int k = 0; k < steps; ++k) {
        push(sim, p.sigma0);
        t.add(sim.step());
      }
      print_row(n, t, threads);
      totals.push_back(t);
      ends.emplace_back(sim);
    }
    print_speedups(counts, totals, ends);
  }
  std::printf("\n* the paper states 5e-4 s per particle per step for LMGC90 (13000 particles, AMD processor).\n");

  // Shortcuts: frictionless disks, general path against the scene's shortcuts.
  std::printf("\nFrictionless disks (%d particles): general path against the shortcuts (d = 1, no rotations)\n",
              sizes.front());
  BiaxialParameters p;
  p.particles = sizes.front();
  p.eta = 0.0;
  p.solver = solver;
  p.tolerance = 1e-8;
  double seconds[2] = {0, 0};
  std::vector<double> final_x[2];
  for (int shortcut = 0; shortcut < 2; ++shortcut) {
    StepOptions o = biaxial_step_options(p);
    // Plain sweeps unless --anderson: their iterates are continuous in the data, so the two
    // paths (whose W differ by round-off) stay together to the tolerance; Anderson's
    // restarts are discrete decisions that round-off flips, and the collapsing packing
    // amplifies the different (equally converged) solutions (2.4e-5 m after 100 steps).
    o.solver_options.nsgs.anderson_memory = 0;
    cli::apply_nsgs_flags(args, o.solver_options.nsgs);
    o.shortcuts = shortcut == 1;
    Simulation sim(build_biaxial_scene(p), o);
    Totals t;
    for (int k = 0; k < steps; ++k) {
      push(sim, p.sigma0);
      t.add(sim.step());
    }
    seconds[shortcut] = t.total() / t.steps;
    final_x[shortcut] = sim.bodies().x;
  }
  double diff = 0.0, scale = 0.0;
  for (std::size_t k = 0; k < final_x[0].size(); ++k) {
    diff = std::max(diff, std::abs(final_x[0][k] - final_x[1][k]));
    scale = std::max(scale, std::abs(final_x[0][k]));
  }
  std::printf("  general path: %.3e s/step   shortcuts: %.3e s/step   speed-up %.2fx   max |x difference| after %d steps: "
              "%.2e (of %.2e)\n",
              seconds[0], seconds[1], seconds[0] / seconds[1], steps, diff, scale);
  return 0;
}

}  // namespace nscd
