// Threads inside a step (StepOptions::threads, SolverOptions::threads): 1 and 2 threads
// give the same bits (detection, assembly, the solve with the sequential and the
// coloured nsgs sweep, pg and fb-newton on a step's problem), the coloured sweep
// converges, and a 2-thread run resumes bit for bit from a snapshot. The packing is large
// enough (1156 disks, about 2300 contacts) for every parallel loop to run in parallel.
#include <catch2/catch.hpp>

#include "contact/snapshot.hpp"
#include "contact/stepper.hpp"
#include "solvers/solver.hpp"
#include "support.hpp"

#include <cstring>
#include <random>

using namespace nscd;

namespace {

constexpr int kSide = 34;      // disks per row and per column
constexpr double kR = 0.01;    // largest radius (m)

// Disks of radii 0.995 R to R on a square lattice of spacing 2 R in a box (floor and side
// walls fixed), with random velocities up to 0.5 m/s (colliding from the first step), under a free lid pressed down by a force: the lid's DOF is shared by its
// 34 contacts, more than a colour can take (a hub: those contacts are swept one after
// the other).
Bodies lattice_packing() {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> radius(0.995 * kR, kR), speed(-0.5, 0.5);
  const double t = 0.004, side = 2.0 * kR * kSide;
  Bodies b;
  b.add_wall(-t, -0.5 * t, side + t, -0.5 * t, t);
  b.add_wall(-0.5 * t, -t, -0.5 * t, 2.0 * side, t);
  b.add_wall(side + 0.5 * t, -t, side + 0.5 * t, 2.0 * side, t);
  const int lid = b.add_wall(-t, side + 0.5 * t, side + t, side + 0.5 * t, t, 5.0);
  b.control[lid][1] = DofControl::free;
  b.dof_value[lid][1] = -50.0;  // N
  for (int r = 0; r < kSide; ++r)
    for (int c = 0; c < kSide; ++c) {
      const int k = b.add_disk((2 * c + 1) * kR, (2 * r + 1) * kR, radius(rng), 2600.0);
      b.vx[k] = speed(rng);
      b.vy[k] = speed(rng);
    }
  return b;
}

StepOptions lattice_options(int threads, SweepOrder sweep) {
  StepOptions o;
  o.detection.alert_distance = 0.1 * kR;
  o.threads = threads;
  o.solver_options.nsgs.sweep = sweep;
  return o;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t k = 0; k < a.size(); ++k)
    if (!same_bits(a[k], b[k])) return false;
  return true;
}

bool same_bits(const Vector& a, const Vector& b) {
  if (a.size() != b.size()) return false;
  for (Eigen::Index k = 0; k < a.size(); ++k)
    if (!same_bits(a[k], b[k])) return false;
  return true;
}

void check_same_state(const Simulation& a, const Simulation& b) {
  const Bodies &p = a.bodies(), &q = b.bodies();
  CHECK(same_bits(p.x, q.x));
  CHECK(same_bits(p.y, q.y));
  CHECK(same_bits(p.theta, q.theta));
  CHECK(same_bits(p.vx, q.vx));
  CHECK(same_bits(p.vy, q.vy));
  CHECK(same_bits(p.omega, q.omega));
  CHECK(a.contacts().key == b.contacts().key);
  CHECK(a.contacts().group == b.contacts().group);
  CHECK(same_bits(a.contacts().gap, b.contacts().gap));
  CHECK(same_bits(a.contacts().rn, b.contacts().rn));
  CHECK(same_bits(a.contacts().rt, b.contacts().rt));
  CHECK(a.step_index() == b.step_index());
}

}  // namespace

TEST_CASE("1 and 2 threads give the same steps, bit for bit, with the sequential, coloured and domains sweeps",
          "[threads][stepper]") {
  for (SweepOrder sweep : {SweepOrder::forward, SweepOrder::coloured, SweepOrder::domains}) {
    INFO("sweep " << sweep_order_name(sweep));
    Simulation one(lattice_packing(), lattice_options(1, sweep));
    Simulation two(lattice_packing(), lattice_options(2, sweep));
    long long sweeps = 0;
    for (int n = 0; n < 8; ++n) {
      const StepReport a = one.step(), b = two.step();
      REQUIRE(a.contacts > 2000);  // every parallel loop runs in parallel
      CHECK(a.solver.iterations == b.solver.iterations);
      CHECK(same_bits(a.solver.error, b.solver.error));
      CHECK(a.solver.converged());
      sweeps += a.solver.iterations;
    }
    CHECK(sweeps > 8);  // the steps solved something
    check_same_state(one, two);
  }
}

TEST_CASE("a step's problem: nsgs (each sweep, on the factors and on W), pg and fb-newton give the same bits on 1 "
          "and 2 threads",
          "[threads][solvers]") {
  Simulation sim(lattice_packing(), lattice_options(1, SweepOrder::forward));
  for (int n = 0; n < 3; ++n) sim.step();
  // The step's problem, warm start dropped: a solve from r = 0 takes many iterations.
  const LocalProblem& problem = sim.local_problem();
  REQUIRE(problem.contacts() > 2000);
  REQUIRE(problem.W.rows() == problem.size());
  REQUIRE(!problem.factors.empty());
  struct Case {
    const char* backend;
    SweepOrder sweep;
    bool use_factors;
  };
  for (const Case& c : {Case{"nsgs", SweepOrder::forward, true}, Case{"nsgs", SweepOrder::coloured, true},
                        Case{"nsgs", SweepOrder::coloured, false}, Case{"nsgs", SweepOrder::domains, true},
                        Case{"nsgs", SweepOrder::domains, false}, Case{"pg", SweepOrder::forward, true},
                        Case{"fb-newton", SweepOrder::forward, true}}) {
    INFO(c.backend << ", sweep " << sweep_order_name(c.sweep) << (c.use_factors ? ", factors" : ", W"));
    Solution s[2];
    SolverReport report[2];
    for (int k = 0; k < 2; ++k) {
      SolverOptions o;
      o.tolerance = 1e-6;
      o.max_iterations = 3000;
      o.check_every = 10;
      o.nsgs.sweep = c.sweep;
      o.nsgs.use_factors = c.use_factors;
      o.threads = k + 1;
      report[k] = find_solver(c.backend)->make()->solve(problem, o, s[k]);
    }
    CHECK(report[0].iterations > 1);
    CHECK(report[0].iterations == report[1].iterations);
    CHECK(report[0].status == report[1].status);
    CHECK(same_bits(report[0].error, report[1].error));
    CHECK(same_bits(s[0].r, s[1].r));
    CHECK(same_bits(s[0].u, s[1].u));
    if (std::strcmp(c.backend, "nsgs") == 0) CHECK(report[0].converged());
  }
}

TEST_CASE("a 2-thread run with a parallel sweep resumes bit for bit, and equals the 1-thread run",
          "[threads][snapshot]") {
  const int N = 6;
  const SweepOrder sweep = GENERATE(SweepOrder::coloured, SweepOrder::domains);
  INFO("sweep " << sweep_order_name(sweep));
  StepOptions one = lattice_options(1, sweep), two = lattice_options(2, sweep);
  one.solver_options.nsgs.domains = two.solver_options.nsgs.domains = 5;  // kept by the checkpoint
  Simulation straight(lattice_packing(), one);
  Simulation first_half(lattice_packing(), two);
  for (int n = 0; n < N; ++n) {
    straight.step();
    first_half.step();
  }
  test::TempDir dir;
  write_snapshot(dir.file("half.h5"), first_half);
  Snapshot resumed = read_snapshot(dir.file("half.h5"));
  CHECK(resumed.simulation.options().solver_options.nsgs.sweep == sweep);
  CHECK(resumed.simulation.options().solver_options.nsgs.domains == 5);
  StepOptions options = resumed.simulation.options();
  options.threads = 2;  // not part of a checkpoint: the resumed run's own
  resumed.simulation.set_options(options);
  for (int n = 0; n < N; ++n) {
    const StepReport a = straight.step(), b = resumed.simulation.step();
    CHECK(a.solver.iterations == b.solver.iterations);
    CHECK(same_bits(a.solver.error, b.solver.error));
  }
  check_same_state(straight, resumed.simulation);
}

TEST_CASE("threads < 0 is refused by the options with one line", "[threads]") {
  StepOptions o;
  o.threads = -1;
  CHECK_THAT(o.validate(), Catch::Matchers::Contains("threads must be >= 0"));
  SolverOptions s;
  s.threads = -2;
  CHECK_THAT(s.validate(), Catch::Matchers::Contains("threads must be >= 0"));
  CHECK(resolved_threads(3) == 3);
  CHECK(resolved_threads(0) >= 1);
}
