#pragma once
// The pieces of `nscd bench-step` (bench_step_command.cpp: its flags and --help):
//   Settings             what the flags ask for; its in-class values are the defaults
//                        that --help prints;
//   Totals, EndState     a timed run's sums by phase and its end state, and the table
//                        both workloads print (bench_step_table.cpp);
//   bench_packings       dense RCR packings compacted here, then stepped with friction,
//                        and the shortcuts of frictionless disks (bench_step_packings.cpp);
//   bench_shear          the first shear steps of biaxial runs (--from), stepped as the
//                        driver steps them (bench_step_shear.cpp).

#include "contact/stepper.hpp"
#include "experiments/cli/cli.hpp"
#include "experiments/granular/biaxial.hpp"

#include <optional>
#include <string>
#include <vector>

namespace nscd::bench_step {

struct Settings {
  // Both workloads.
  int steps = 200;                          // timed steps per packing or run, >= 1
  // Thread counts to time, each from the same start (0 = OMP_NUM_THREADS if set, else 1;
  // the command resolves them): with more than one, the speed-up per phase over the first.
  std::vector<int> threads = {0};

  // Dense packings (without --from).
  std::vector<int> particles = {500, 2000, 8000};  // packing sizes, each >= 1
  double eta = 0.4;                                 // elongation of the RCR, in [0, 1)
  int settle = 2000;                                // untimed compaction steps before timing
  std::string solver = BiaxialParameters{}.solver;  // backend (the biaxial driver's)
  double tolerance = BiaxialParameters{}.tolerance; // err per step (the biaxial driver's)

  // The shear of biaxial runs (--from RUN,...).
  std::vector<std::string> runs;            // empty: the dense packings instead
  std::string snapshot = "compacted";       // the start, RUN/snapshots/NAME.h5
  std::string per_step_csv;                 // empty: no per-step CSV
  std::optional<std::string> fallback;      // StepOptions::fallback_solver; unset: the run's, "": none
  std::optional<int> fallback_after;        // StepOptions::fallback_after; unset: the run's
  std::optional<int> fallback_max_iterations;  // StepOptions::fallback_max_iterations; unset: the run's
  std::optional<int> fallback_try_iterations;  // StepOptions::fallback_try_iterations; unset: the run's
  int max_iterations = BiaxialParameters{}.max_iterations;  // with --from: applied only when --max-iter is given
  std::vector<int> dump_steps;              // shear steps (1-based) whose problems are written
  int dump_unconverged = 0;                 // and the first K other steps that end above the tolerance
  bool dump_global = false;                 // the dumps as global problems (M, H, f, w), else local (W, q)
};

// A timed run's sums over its steps.
struct Totals {
  double detection = 0, assembly = 0, solve = 0, update = 0;  // s
  long long iterations = 0;
  long long contacts = 0;
  int steps = 0;
  int unconverged = 0;  // steps that ended above the tolerance
  int fallbacks = 0;    // steps on which StepOptions::fallback_solver ran
  double worst_error = 0.0;
  double total() const { return detection + assembly + solve + update; }
  void add(const StepReport& report);
};

// The end state of a timed run (positions, velocities, impulses), to compare thread
// counts bit for bit.
struct EndState {
  std::vector<double> values;
  explicit EndState(const Simulation& simulation);
  bool operator==(const EndState& other) const;  // the same bits
};

// The table: one row per (packing or run, thread count).
void print_header();
void print_row(int particles, const Totals& totals, int threads);
// The speed-up of each thread count over the first, per phase, and whether its steps
// ended in the same bits (nothing with one count).
void print_speedups(const std::vector<int>& threads, const std::vector<Totals>& totals,
                    const std::vector<EndState>& ends);
// The footnote of the "vs LMGC90*" column.
void print_lmgc90_note();

// The workloads. `args` carries the nsgs flags of `nscd solve` (--anderson, --sweep, ...),
// applied over each workload's own solver options; `settings` has passed the command's checks.
void bench_packings(const Settings& settings, const cli::Arguments& args);
void bench_shear(const Settings& settings, const cli::Arguments& args);

}  // namespace nscd::bench_step
