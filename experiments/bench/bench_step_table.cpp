// nscd bench-step's table: seconds per particle per step, the share of each phase of a
// step (detection, assembly, solve, update), sweeps per step, and the speed-up of each
// thread count over the first.

#include "experiments/bench/bench_step.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>

namespace nscd::bench_step {

void Totals::add(const StepReport& r) {
  unconverged += !r.solver.converged();
  fallbacks += r.fallback;
  if (!r.solver.converged()) worst_error = std::max(worst_error, r.solver.error);
  detection += r.detection_seconds;
  assembly += r.assembly_seconds;
  solve += r.solve_seconds;
  update += r.update_seconds;
  iterations += r.iterations();
  contacts += r.contacts;
  ++steps;
}

EndState::EndState(const Simulation& sim) {
  const Bodies& b = sim.bodies();
  for (const auto* v : {&b.x, &b.y, &b.theta, &b.vx, &b.vy, &b.omega}) values.insert(values.end(), v->begin(), v->end());
  values.insert(values.end(), sim.contacts().rn.begin(), sim.contacts().rn.end());
  values.insert(values.end(), sim.contacts().rt.begin(), sim.contacts().rt.end());
}

bool EndState::operator==(const EndState& o) const {
  return values.size() == o.values.size() &&
         std::equal(values.begin(), values.end(), o.values.begin(),
                    [](double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; });
}

namespace {

// The paper's cost of LMGC90 (Azema & Radjai 2010), the reference of the "vs LMGC90*" column.
constexpr double kLmgc90SecondsPerParticleStep = 5e-4;

const char* kHeader = "%9s %9s %12s %9s %9s %9s %9s %10s %12s %12s %10s %10s %8s\n";

}  // namespace

void print_header() {
  std::printf(kHeader, "particles", "contacts", "s/particle", "detect%", "assembly%", "solve%", "update%", "iter/step",
              "vs LMGC90*", "unconverged", "fallbacks", "worst err", "threads");
}

void print_row(int n, const Totals& t, int threads) {
  const double per = t.total() / t.steps / n;
  std::printf("%9d %9.0f %12.3e %9.1f %9.1f %9.1f %9.1f %10.1f %11.0fx %12d %10d %10.2e %8d\n", n,
              double(t.contacts) / t.steps, per, 100 * t.detection / t.total(), 100 * t.assembly / t.total(),
              100 * t.solve / t.total(), 100 * t.update / t.total(), double(t.iterations) / t.steps,
              kLmgc90SecondsPerParticleStep / per, t.unconverged, t.fallbacks, t.worst_error, threads);
}

// The rest: the update of positions and velocities.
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

void print_lmgc90_note() {
  std::printf("\n* the paper states %g s per particle per step for LMGC90 (13000 particles, AMD processor).\n",
              kLmgc90SecondsPerParticleStep);
}

}  // namespace nscd::bench_step
