// nscd bench-step without --from: dense RCR packings built here. Each is deposited,
// compacted under sigma0 for a fixed number of steps (not timed), then stepped with
// friction 0.5 (timed), once per thread count from the same compacted state. Then the
// general path against the scene's shortcuts (mu = 0, disks: d = 1, no rotations).

#include "experiments/bench/bench_step.hpp"

#include "experiments/cli/solver_flags.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace nscd::bench_step {

namespace {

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

// `steps` steps under the push of sigma0, summed.
Totals time_steps(Simulation& sim, double sigma0, int steps) {
  Totals t;
  for (int k = 0; k < steps; ++k) {
    push(sim, sigma0);
    t.add(sim.step());
  }
  return t;
}

// The packing of n particles: its parameters and step options (the nsgs flags applied).
BiaxialParameters packing_parameters(const Settings& s, int n) {
  BiaxialParameters p;
  p.particles = n;
  p.eta = s.eta;
  p.solver = s.solver;
  p.tolerance = s.tolerance;
  p.anderson_memory = time_stepping_solver_options().nsgs.anderson_memory;  // the engine's default unless --anderson
  return p;
}

// One packing: compacted for s.settle steps, then timed for each thread count from the
// compacted state (a resumed copy: the same steps).
void bench_packing(const Settings& s, const cli::Arguments& args, int n) {
  const BiaxialParameters p = packing_parameters(s, n);
  StepOptions o = biaxial_step_options(p);
  cli::apply_nsgs_flags(args, o.solver_options.nsgs);
  if (std::string why = o.solver_options.validate(); !why.empty()) throw cli::UsageError(why);
  o.threads = s.threads.back();
  Simulation settled(build_biaxial_scene(p), o);
  for (int k = 0; k < s.settle; ++k) {
    push(settled, p.sigma0);
    settled.step();
  }
  o.friction.set(0, 0, 0.5);
  std::vector<Totals> totals;
  std::vector<EndState> ends;
  for (const int threads : s.threads) {
    o.threads = threads;
    Simulation sim(settled.bodies(), o, settled.contacts(), settled.time(), settled.step_index(), settled.history());
    const Totals t = time_steps(sim, p.sigma0, s.steps);
    print_row(n, t, threads);
    totals.push_back(t);
    ends.emplace_back(sim);
  }
  print_speedups(s.threads, totals, ends);
}

// Frictionless disks of the first size: the general path against the shortcuts, their
// seconds per step and how far their positions drift apart.
void compare_shortcuts(const Settings& s, const cli::Arguments& args) {
  const int n = s.particles.front();
  std::printf("\nFrictionless disks (%d particles): general path against the shortcuts (d = 1, no rotations)\n", n);
  BiaxialParameters p;
  p.particles = n;
  p.eta = 0.0;
  p.solver = s.solver;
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
    const Totals t = time_steps(sim, p.sigma0, s.steps);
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
              seconds[0], seconds[1], seconds[0] / seconds[1], s.steps, diff, scale);
}

}  // namespace

void bench_packings(const Settings& s, const cli::Arguments& args) {
  std::printf("Dense packings of RCR (eta %.2f), friction 0.5, %s to %g, %d timed steps after %d compaction steps\n\n",
              s.eta, s.solver.c_str(), s.tolerance, s.steps, s.settle);
  print_header();
  for (const int n : s.particles) bench_packing(s, args, n);
  print_lmgc90_note();
  compare_shortcuts(s, args);
}

}  // namespace nscd::bench_step
