// nscd_bench_kernel: the cost of one nsgs contact update against the memory-traffic
// bound. Prints, for 2D problems of growing size (granular-like W built from random
// packings of disks through the Delassus assembly, under random loads and pressed:
// zoo::granular_lattice and zoo::pressed_lattice of the problem zoo,
// formulation/zoo/zoo.hpp) and for the shared problem fc2d_granularflowonwall_02020_00213:
//   ns per contact update, bytes of W streamed per sweep, achieved bandwidth, and the
//   ratio to the machine's streaming bandwidth measured in the same run (STREAM triad
//   a = b + s c on arrays far larger than the caches);
// then the same update on W's rows, on the CSC factors and on the packed factors, and
// the cost of the per-contact update rules; then the three layouts on the engine's own
// problems (the biaxial steps of data/corpus/report, reduced from their global form), whose
// contacts change state as a packing's do (the lattices' random impulses do not). Plain
// sweeps (no Anderson mixing).
// usage: nscd_bench_kernel [--sweeps N] [--problems DIR] [--corpus DIR]

#include "formulation/block_matrix.hpp"
#include "formulation/delassus.hpp"
#include "formulation/fclib.hpp"
#include "formulation/zoo/zoo.hpp"
#include "solvers/solver.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <fstream>
#include <string>
#include <vector>

using namespace nscd;

namespace {

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

// STREAM triad, best of 5, bytes counted as 3 arrays x 8 bytes per element (GB/s).
double triad_bandwidth() {
  const std::size_t n = 1 << 25;  // 32 Mi doubles = 256 MiB per array... use 3 x 256 MiB
  std::vector<double> a(n, 0.0), b(n, 1.0), c(n, 2.0);
  double best = 0.0;
  for (int rep = 0; rep < 5; ++rep) {
    const double t0 = now();
    const double s = 3.0 + rep;
    for (std::size_t k = 0; k < n; ++k) a[k] = b[k] + s * c[k];
    const double t = now() - t0;
    best = std::max(best, 3.0 * 8.0 * n / t / 1e9);
  }
  volatile double sink = a[n / 2];
  (void)sink;
  return best;
}

struct KernelResult {
  double ns_per_update;
  double bytes_per_sweep;
  double gbytes_per_second;
};

// Where nsgs reads W from (SolverOptions::Nsgs::use_factors, pack_factors).
enum class Layout { rows, csc_factors, packed_factors };

KernelResult time_sweeps(const LocalProblem& p, int sweeps, NsgsStepRule rule = NsgsStepRule::exact,
                         Layout layout = Layout::rows) {
  auto solver = find_solver("nsgs")->make();
  SolverOptions o;
  o.nsgs.anderson_memory = 0;  // plain sweeps: the kernel alone
  o.nsgs.use_factors = layout != Layout::rows;
  o.nsgs.pack_factors = layout == Layout::packed_factors;
  o.tolerance = 1e-300;  // never converges: a fixed number of sweeps
  o.max_iterations = sweeps;
  o.check_every = sweeps;  // one error evaluation (at the end), excluded below
  o.record_history = true;
  o.nsgs.step_rule = rule;
  o.nsgs.predict_check = false;  // exactly the sweeps, one evaluation at the end
  Solution s;
  // Warm up caches and pages, then time.
  solver->solve(p, o, s);
  const SolverReport r = solver->solve(p, o, s);
  // The report's seconds include the block conversion and two error evaluations (start and
  // end); subtract them by timing a 1-sweep solve and scaling.
  o.max_iterations = 1;
  o.check_every = 1;
  double overhead = 1e300;
  for (int k = 0; k < 3; ++k) overhead = std::min(overhead, solver->solve(p, o, s).seconds);
  const BlockSparseMatrix B = BlockSparseMatrix::from_sparse(p.W, p.dimension);
  const double sweep_seconds = std::max(r.seconds - overhead, 1e-12) / (sweeps - 1);
  KernelResult k;
  k.ns_per_update = sweep_seconds / p.contacts() * 1e9;
  // Per sweep: every block of W, its column index, the row starts, plus q, mu and r
  // read once and r written once, each contact's skip counter read and written (4 + 4
  // bytes), and in 2D with the exact update its precomputed local-solve factors
  // (LocalSolve2dFactors: 6 doubles).
  const double per_contact = 8.0 + (p.dimension == 2 && rule == NsgsStepRule::exact ? 48.0 : 0.0);
  k.bytes_per_sweep = static_cast<double>(B.bytes()) + 8.0 * (p.size() * 3 + p.contacts()) + per_contact * p.contacts();
  k.gbytes_per_second = k.bytes_per_sweep / sweep_seconds / 1e9;
  return k;
}

// The CPU's model name (/proc/cpuinfo), or "unknown".
std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) return line.substr(line.find_first_not_of(" \t", colon + 1));
    }
  return "unknown";
}

}  // namespace

int main(int argc, char** argv) {
  int sweeps = 200;
  std::string problems = std::string(NSCD_SOURCE_DIR) + "/data/fclib";
  std::string corpus = std::string(NSCD_SOURCE_DIR) + "/data/corpus/report";
  for (int k = 1; k < argc; ++k) {
    if (!std::strcmp(argv[k], "--sweeps") && k + 1 < argc) sweeps = std::max(2, std::atoi(argv[++k]));
    else if (!std::strcmp(argv[k], "--problems") && k + 1 < argc) problems = argv[++k];
    else if (!std::strcmp(argv[k], "--corpus") && k + 1 < argc) corpus = argv[++k];
    else {
      std::fprintf(stderr, "usage: nscd_bench_kernel [--sweeps N] [--problems DIR] [--corpus DIR]\n");
      return 2;
    }
  }
  const double triad = triad_bandwidth();
  std::printf("CPU: %s\n", cpu_model().c_str());
  std::printf("STREAM triad bandwidth: %.2f GB/s (one core)\n\n", triad);
  std::printf("%-34s %8s %9s %12s %10s %9s %12s\n", "problem", "contacts", "W blocks", "MB W/sweep", "ns/update",
              "GB/s", "x triad-bound");
  auto row = [&](const std::string& name, const LocalProblem& p) {
    const KernelResult k = time_sweeps(p, sweeps);
    const BlockSparseMatrix B = BlockSparseMatrix::from_sparse(p.W, p.dimension);
    const double bound_ns = k.bytes_per_sweep / (triad * 1e9) / p.contacts() * 1e9;
    std::printf("%-34s %8d %9d %12.3f %10.1f %9.2f %12.2f\n", name.c_str(), p.contacts(), B.blocks(),
                k.bytes_per_sweep / 1e6, k.ns_per_update, k.gbytes_per_second, k.ns_per_update / bound_ns);
  };
  // Two loads of the same lattices: random body forces (open, sticking and sliding
  // contacts mixed at random, so the local solve's branch changes from one contact to the
  // next) and pressed (nearly every contact sticking, as in a confined packing).
  for (const bool pressed : {false, true})
    for (int n : {500, 2000, 8000, 32000, 128000}) {
      const LocalProblem p = pressed ? zoo::pressed_lattice(n, 42) : zoo::granular_lattice(n, 42);
      row(std::string(pressed ? "pressed" : "granular") + " lattice, " + std::to_string(n) + " disks", p);
    }
  try {
    const FclibFile f = read_fclib(problems + "/fc2d_granularflowonwall_02020_00213.hdf5");
    row("fc2d_granularflowonwall_02020", f.local);
  } catch (const std::exception& e) {
    std::printf("(shared problem skipped: %s)\n", e.what());
  }
  // The layouts: W's rows, the factors H and G = M^-1 H as CSC, the packed records
  // (nsgs.cpp: Packed; with M diagonal, H and 1/M only).
  std::printf("\nnsgs layouts, ns per contact update (exact 2D local solve, plain sweeps):\n");
  std::printf("%-34s %10s %12s %14s\n", "problem", "W rows", "CSC factors", "packed factors");
  for (const bool pressed : {false, true}) {
    for (int n : {500, 2000, 8000, 32000, 128000}) {
      const LocalProblem p = pressed ? zoo::pressed_lattice(n, 42) : zoo::granular_lattice(n, 42);
      std::printf("%-34s", (std::string(pressed ? "pressed" : "granular") + " lattice, " + std::to_string(n) + " disks").c_str());
      for (Layout layout : {Layout::rows, Layout::csc_factors, Layout::packed_factors})
        std::printf(" %*.1f", layout == Layout::rows ? 10 : layout == Layout::csc_factors ? 12 : 14,
                    time_sweeps(p, sweeps, NsgsStepRule::exact, layout).ns_per_update);
      std::printf("\n");
    }
  }
  // The per-contact update rules (SolverOptions::Nsgs::step_rule): the cost of one update.
  std::printf("\nnsgs per-contact update rules, ns per contact update (1 projected step for the step rules):\n");
  std::printf("%-34s %10s %10s %10s %10s\n", "problem", "exact", "spectral", "trace", "normal");
  auto rules_row = [&](const std::string& name, const LocalProblem& p) {
    std::printf("%-34s", name.c_str());
    for (NsgsStepRule rule : {NsgsStepRule::exact, NsgsStepRule::spectral, NsgsStepRule::trace, NsgsStepRule::normal})
      std::printf(" %10.1f", time_sweeps(p, sweeps, rule).ns_per_update);
    std::printf("\n");
  };
  rules_row("granular lattice, 2000 disks", zoo::granular_lattice(2000, 42));
  try {
    rules_row("fc2d_granularflowonwall_02020", read_fclib(problems + "/fc2d_granularflowonwall_02020_00213.hdf5").local);
    rules_row("Capsules-i125-1213 (3D)", read_fclib(problems + "/Capsules-i125-1213.hdf5").local);
  } catch (const std::exception& e) {
    std::printf("(shared problem skipped: %s)\n", e.what());
  }
  // The engine's problems: 500-particle biaxial steps (start of the shear and residual
  // state; their W is a few hundred kB, in cache: ns per update, no bound).
  std::printf("\nengine problems (%s, reduced), ns per contact update (exact 2D local solve, plain sweeps):\n",
              corpus.c_str());
  std::printf("%-34s %8s %10s %12s %14s\n", "problem", "contacts", "W rows", "CSC factors", "packed factors");
  for (const char* name : {"eta0_n500_s2_shear_step_1", "eta0.4_n500_s2_shear_step_1", "eta0.7_n500_s2_shear_step_1",
                           "eta0_n500_s2_eps_q_0.2000_step_1", "eta0.4_n500_s2_eps_q_0.2000_step_1",
                           "eta0.7_n500_s2_eps_q_0.2000_step_1"}) {
    try {
      const FclibFile f = read_fclib(corpus + "/" + name + ".hdf5");
      LocalProblem p = f.local;
      if (f.kind == FclibKind::global) {
        DelassusAssembler assembler;
        if (!assembler.reduce(f.global, p)) throw std::runtime_error(assembler.message());
      }
      std::printf("%-34s %8d", name, p.contacts());
      for (Layout layout : {Layout::rows, Layout::csc_factors, Layout::packed_factors})
        std::printf(" %*.1f", layout == Layout::rows ? 10 : layout == Layout::csc_factors ? 12 : 14,
                    time_sweeps(p, sweeps, NsgsStepRule::exact, layout).ns_per_update);
      std::printf("\n");
    } catch (const std::exception& e) {
      std::printf("(%s skipped: %s)\n", name, e.what());
    }
  }
  std::printf("\nx triad-bound: time per update / (bytes streamed per update / triad bandwidth); 1 = at the\n"
              "memory-traffic bound. Small problems fit in cache, where the bound does not apply.\n");
  return 0;
}
