// nscd bench-step --from RUN,...: the first steps of the biaxial shear of each run
// folder (nscd biaxial --out RUN, or --set eps_q_max=0 for the compaction alone), from
// its compacted packing RUN/snapshots/compacted.h5 (at equilibrium under sigma0 by the
// driver's criteria, friction on, top wall moving), or from RUN/snapshots/NAME.h5 with
// --snapshot NAME (a state of the shear itself), stepped as the driver steps it
// (drive_shear_walls, with RUN/parameters.toml): the paper's workload, at the same state
// for every size.

#include "experiments/bench/bench_step.hpp"

#include "contact/snapshot.hpp"
#include "experiments/cli/solver_flags.hpp"
#include "experiments/granular/config.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <sstream>

namespace nscd::bench_step {

namespace {

namespace fs = std::filesystem;

// A run's start: its parameters, how the driver moves its walls, and the simulation
// read from the snapshot with the bench's options.
struct ShearStart {
  BiaxialParameters parameters;
  ShearDrive drive;
  Simulation simulation;
  int particles = 0;
};

// The step options of the timed steps: the run's own, except the layouts that change
// only round-off and the Verlet skin (which changes nothing: the bench times the
// current kernels, and a run compacted by older code stored its own), with the nsgs
// flags, --fallback and the thread count.
StepOptions shear_step_options(StepOptions o, const BiaxialParameters& p, const Settings& s,
                               const cli::Arguments& args, int threads) {
  const StepOptions current;
  o.detection.verlet_skin = biaxial_step_options(p).detection.verlet_skin;
  o.solver_options.nsgs.use_factors = current.solver_options.nsgs.use_factors;
  o.solver_options.nsgs.pack_factors = current.solver_options.nsgs.pack_factors;
  o.assemble_delassus = current.assemble_delassus;
  cli::apply_nsgs_flags(args, o.solver_options.nsgs);
  if (s.fallback) o.fallback_solver = *s.fallback;
  if (s.fallback_after) o.fallback_after = *s.fallback_after;
  if (s.fallback_max_iterations) o.fallback_max_iterations = *s.fallback_max_iterations;
  if (s.fallback_try_iterations) o.fallback_try_iterations = *s.fallback_try_iterations;
  if (args.has("tol")) o.solver_options.tolerance = s.tolerance;
  if (args.has("max-iter")) o.solver_options.max_iterations = s.max_iterations;
  o.threads = threads;
  if (std::string why = o.solver_options.validate(); !why.empty()) throw cli::UsageError(why);
  return o;
}

// RUN/snapshots/NAME.h5 and RUN/parameters.toml, read.
ShearStart read_start(const std::string& run, const Settings& s, const cli::Arguments& args, int threads) {
  const std::string snapshot = (fs::path(run) / "snapshots" / (s.snapshot + ".h5")).string();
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
  sim.set_options(shear_step_options(sim.options(), p, s, args, threads));
  int particles = 0;
  for (int b = 0; b < sim.bodies().size(); ++b) particles += sim.bodies().shape[b] != ShapeKind::wall;
  return ShearStart{p, drive, std::move(sim), particles};
}

// The problems of the steps asked for (--dump-steps) and of the first unconverged others
// (--dump-unconverged), as RUN/dumps/shear_step_N.hdf5 (NAME_step_N.hdf5 with --snapshot).
class StepDumps {
 public:
  StepDumps(const Settings& s, const std::string& run) : settings_(s), run_(run) {
    if (!s.dump_steps.empty() || s.dump_unconverged > 0) fs::create_directories(fs::path(run) / "dumps");
  }

  // After step k (0-based) of the timed steps: its problem (W assembled after the timing),
  // with its warm start as /guesses/1, when it is one to write.
  void after_step(int k, const StepReport& report, const Simulation& sim) {
    const auto& asked = settings_.dump_steps;
    bool dump = std::find(asked.begin(), asked.end(), k + 1) != asked.end();
    if (!dump && !report.solver.converged() && unconverged_ < settings_.dump_unconverged) {
      ++unconverged_;
      dump = true;
    }
    if (!dump) return;
    const std::string prefix = settings_.snapshot == "compacted" ? std::string("shear") : settings_.snapshot;
    const std::string file = (fs::path(run_) / "dumps" / (prefix + "_step_" + std::to_string(k + 1) + ".hdf5")).string();
    if (settings_.dump_global)
      sim.dump_global_step(file);
    else
      sim.dump_step(file);
  }

 private:
  const Settings& settings_;
  std::string run_;
  int unconverged_ = 0;
};

// The timed steps of one run at one thread count. The first count (`record`) also writes
// the per-step CSV lines (into `per_step`, when given) and the dumps.
Totals time_shear(ShearStart& start, const Settings& s, const std::string& run, bool record,
                  std::ostringstream* per_step) {
  std::optional<StepDumps> dumps;
  if (record) dumps.emplace(s, run);
  Simulation& sim = start.simulation;
  Totals t;
  for (int k = 0; k < s.steps; ++k) {
    drive_shear_walls(start.parameters, start.drive, sim);
    const StepReport report = sim.step();
    advance_shear_drive(start.parameters, start.drive, sim);
    t.add(report);
    if (!record) continue;
    if (per_step)
      *per_step << run << ',' << k + 1 << ',' << report.contacts << ',' << report.iterations() << ','
                << report.solver.error << ',' << (report.solver.converged() ? 1 : 0) << ',' << report.seconds()
                << '\n';
    dumps->after_step(k, report, sim);
  }
  return t;
}

}  // namespace

void bench_shear(const Settings& s, const cli::Arguments& args) {
  // --per-step FILE.csv: one line per timed step (written at the end, atomically).
  std::optional<std::ostringstream> per_step;
  if (!s.per_step_csv.empty()) {
    per_step.emplace();
    per_step->precision(10);
    *per_step << "run,step,contacts,sweeps,error,converged,seconds\n";
  }
  if (s.snapshot == "compacted")
    std::printf("Biaxial shear from compacted packings, %d timed steps each\n\n", s.steps);
  else
    std::printf("Biaxial shear from the runs' snapshots %s.h5, %d timed steps each\n\n", s.snapshot.c_str(), s.steps);
  print_header();
  for (const std::string& run : s.runs) {
    std::vector<Totals> totals;
    std::vector<EndState> ends;
    for (const int threads : s.threads) {
      ShearStart start = read_start(run, s, args, threads);
      const Totals t = time_shear(start, s, run, totals.empty(), per_step ? &*per_step : nullptr);
      print_row(start.particles, t, threads);
      totals.push_back(t);
      ends.emplace_back(start.simulation);
    }
    print_speedups(s.threads, totals, ends);
  }
  print_lmgc90_note();
  if (per_step) {
    cli::write_text_atomically(s.per_step_csv, per_step->str());
    std::printf("per-step sweeps and errors: %s\n", s.per_step_csv.c_str());
  }
}

}  // namespace nscd::bench_step
