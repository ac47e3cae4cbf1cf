// The time-stepping engine: options, the assembled problem against formulation.md
// §1-2 written out densely, imposed DOFs, shortcuts against the general path, warm
// start, FCLIB dumps, reports.
#include <catch2/catch.hpp>

#include "contact/stepper.hpp"
#include "formulation/error.hpp"
#include "formulation/fclib.hpp"
#include "support.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

using namespace nscd;

namespace {

constexpr double kG = 9.81;

// A box [0, width] x [0, height] (inner faces) of three walls, thickness t.
void add_box(Bodies& bodies, double width, double height, double t) {
  bodies.add_wall(-t, -0.5 * t, width + t, -0.5 * t, t);
  bodies.add_wall(-0.5 * t, -t, -0.5 * t, height, t);
  bodies.add_wall(width + 0.5 * t, -t, width + 0.5 * t, height, t);
}

// columns x rows particles of size about R on a loose grid in a box, falling; radii
// in [0.8, 1.2] R from a fixed sequence; every third one an RCR when `with_rcr`.
Bodies falling_packing(int columns, int rows, double R, bool with_rcr) {
  Bodies bodies;
  const double spacing = 2.6 * R;
  add_box(bodies, columns * spacing, (rows + 2) * spacing, 0.2 * R);
  unsigned state = 12345u;
  const auto uniform = [&state] {
    state = state * 1664525u + 1013904223u;
    return (state >> 8) / 16777216.0;
  };
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < columns; ++c) {
      const double x = (c + 0.5) * spacing + 0.2 * R * (uniform() - 0.5), y = (r + 0.6) * spacing;
      const double radius = R * (0.8 + 0.4 * uniform());
      if (with_rcr && (r * columns + c) % 3 == 0)
        bodies.add_rcr(x, y, 3.0 * uniform(), 0.5 * radius, 0.5 * radius, 1000.0);
      else
        bodies.add_disk(x, y, radius, 1000.0);
    }
  return bodies;
}

double max_position_difference(const Bodies& a, const Bodies& b) {
  double d = 0.0;
  for (int k = 0; k < a.size(); ++k)
    d = std::max({d, std::abs(a.x[k] - b.x[k]), std::abs(a.y[k] - b.y[k])});
  return d;
}

}  // namespace

TEST_CASE("StepOptions::validate accepts the defaults and names what is wrong", "[stepper]") {
  CHECK(StepOptions{}.validate().empty());
  const auto message = [](auto change) {
    StepOptions options;
    change(options);
    return options.validate();
  };
  CHECK_THAT(message([](StepOptions& o) { o.time_step = 0.0; }), Catch::Contains("time_step"));
  CHECK_THAT(message([](StepOptions& o) { o.theta = 0.3; }), Catch::Contains("theta"));
  CHECK_THAT(message([](StepOptions& o) { o.gravity[1] = NAN; }), Catch::Contains("gravity"));
  CHECK_THAT(message([](StepOptions& o) { o.detection.alert_distance = -1.0; }), Catch::Contains("alert_distance"));
  CHECK_THAT(message([](StepOptions& o) { o.solver = "nope"; }), Catch::Contains("unknown backend 'nope'"));
  CHECK_THAT(message([](StepOptions& o) { o.solver_options.tolerance = -1.0; }), Catch::Contains("solver_options: tolerance"));
  CHECK_THAT(message([](StepOptions& o) { o.friction.mu[1] = 0.3; }), Catch::Contains("symmetric"));
  CHECK_THAT(message([](StepOptions& o) { o.friction.set(0, 0, -0.1); }), Catch::Contains("friction: mu(0, 0)"));
  CHECK_THAT(message([](StepOptions& o) {
               o.overlap_removal = OverlapRemoval::projection;
               o.gap_term = GapTerm::signed_gap;
             }),
             Catch::Contains("overlap_removal = projection needs the positive gap term"));
}

TEST_CASE("FrictionTable::set keeps the table symmetric and grows it", "[stepper]") {
  FrictionTable table;
  CHECK(table(0, 0) == 0.5);
  CHECK(table(0, 1) == 0.0);
  table.set(2, 0, 0.3);
  CHECK(table.groups == 3);
  CHECK(table(0, 2) == 0.3);
  CHECK(table(2, 0) == 0.3);
  CHECK(table(0, 0) == 0.5);
  CHECK(table(2, 2) == 0.0);
  CHECK(table.validate().empty());
}

TEST_CASE("a Simulation rejects an invalid scene with one line", "[stepper]") {
  Bodies bodies;
  bodies.add_disk(0.0, 0.0, 0.01, 1000.0);
  SECTION("zero mass on a free DOF") {
    bodies.mass[0] = 0.0;
    CHECK_THROWS_WITH(Simulation(bodies), Catch::Contains("body 0: mass must be > 0"));
  }
  SECTION("negative damping") {
    bodies.damping[0][1] = -1.0;
    CHECK_THROWS_WITH(Simulation(bodies), Catch::Contains("body 0: damping must be finite and >= 0"));
  }
  SECTION("a material outside the friction table") {
    bodies.material[0] = 4;
    CHECK_THROWS_WITH(Simulation(bodies), Catch::Contains("material 4"));
  }
  SECTION("invalid options") {
    StepOptions options;
    options.theta = 2.0;
    CHECK_THROWS_WITH(Simulation(bodies, options), Catch::Contains("step options: theta"));
  }
  SECTION("contacts that name a missing body") {
    Contacts contacts;
    contacts.add(0, 3, 0.0, 0.0, 0.0, 1.0, 0.0, ContactType::cc, 0, contact_key(0, 3, 0));
    CHECK_THROWS_WITH(Simulation(bodies, StepOptions{}, contacts, 0.0, 0, StepHistory{}),
                      Catch::Contains("contact 0: body index out of range"));
  }
  SECTION("a hand-built contact with a normal that is not a unit vector") {
    bodies.add_disk(0.0, 0.02, 0.01, 1000.0);
    Simulation sim(bodies);
    sim.contacts().add(1, 0, 0.0, 0.01, 0.0, 2.0, 0.0, ContactType::cc, 0, contact_key(1, 0, 0));
    CHECK_THROWS_WITH(sim.step_with_contacts(), Catch::Contains("contact 0: the normal is not a unit vector"));
  }
}

TEST_CASE("the step's H, W, q and update are formulation.md's, written out densely", "[stepper]") {
  // Body 0 an RCR (j), body 1 a disk (i), one hand-built contact at an arbitrary point.
  Bodies bodies;
  bodies.add_rcr(0.05, 0.17, 0.3, 0.01, 0.02, 1000.0);
  bodies.add_disk(0.1, 0.2, 0.02, 1200.0);
  bodies.vx = {0.05, 0.3};
  bodies.vy = {0.02, -0.1};
  bodies.omega = {-1.0, 2.0};
  bodies.dof_value[0][2] = 1e-4;  // an external moment on the RCR
  const double nx = 0.6, ny = -0.8, px = 0.09, py = 0.19, gap = 1e-5;
  StepOptions options;
  options.theta = GENERATE(0.5, 0.75);
  options.solver_options.tolerance = 1e-14;
  Simulation sim(bodies, options);
  sim.contacts().add(1, 0, px, py, nx, ny, gap, ContactType::cs, 0, contact_key(1, 0, 4));
  const StepReport report = sim.step_with_contacts();
  REQUIRE(report.dimension == 2);
  REQUIRE(report.unknowns == 6);
  REQUIRE(report.solver.converged());

  // u = [n t]^T (v_i + omega_i k x (c - x_i) - v_j - omega_j k x (c - x_j)), rows (x, y, theta) per body.
  const double h = options.time_step, theta = options.theta;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(6, 2);
  const double e[2][2] = {{nx, ny}, {-ny, nx}};
  for (int c = 0; c < 2; ++c) {
    const double ax_i = px - 0.1, ay_i = py - 0.2, ax_j = px - 0.05, ay_j = py - 0.17;
    H.col(c) << -e[c][0], -e[c][1], -(ax_j * e[c][1] - ay_j * e[c][0]), e[c][0], e[c][1], ax_i * e[c][1] - ay_i * e[c][0];
  }
  Eigen::VectorXd mass(6), v(6), force(6);
  mass << bodies.mass[0], bodies.mass[0], bodies.inertia[0], bodies.mass[1], bodies.mass[1], bodies.inertia[1];
  v << 0.05, 0.02, -1.0, 0.3, -0.1, 2.0;
  force << 0.0, -kG * bodies.mass[0], 1e-4, 0.0, -kG * bodies.mass[1], 0.0;
  const Eigen::VectorXd v_free = v + h * force.cwiseQuotient(mass);
  const Eigen::Vector2d w(gap / (h * theta), 0.0);
  const Eigen::MatrixXd W = H.transpose() * mass.cwiseInverse().asDiagonal() * H;
  const Eigen::VectorXd q = H.transpose() * v_free + w;

  const LocalProblem& problem = sim.local_problem();
  CHECK((Eigen::MatrixXd(problem.W) - W).cwiseAbs().maxCoeff() < 1e-12 * W.cwiseAbs().maxCoeff());
  CHECK((problem.q - q).cwiseAbs().maxCoeff() < 1e-14 * q.cwiseAbs().maxCoeff());
  CHECK(problem.mu[0] == 0.5);

  const Eigen::VectorXd r = sim.local_solution().r;
  CHECK(sim.contacts().rn[0] == r[0]);
  CHECK(sim.contacts().rt[0] == r[1]);
  const Eigen::VectorXd v_end = v_free + mass.cwiseInverse().asDiagonal() * (H * r);
  const Eigen::VectorXd x_start = (Eigen::VectorXd(6) << 0.05, 0.17, 0.3, 0.1, 0.2, 0.0).finished();
  const Eigen::VectorXd x_end = x_start + h * ((1.0 - theta) * v + theta * v_end);
  const Bodies& s = sim.bodies();
  const Eigen::VectorXd v_got = (Eigen::VectorXd(6) << s.vx[0], s.vy[0], s.omega[0], s.vx[1], s.vy[1], s.omega[1]).finished();
  const Eigen::VectorXd x_got = (Eigen::VectorXd(6) << s.x[0], s.y[0], s.theta[0], s.x[1], s.y[1], s.theta[1]).finished();
  CHECK((v_got - v_end).cwiseAbs().maxCoeff() < 1e-14);
  CHECK((x_got - x_end).cwiseAbs().maxCoeff() < 1e-15);
  // The solution's u is the end velocity's: u = H^T v+ + w.
  CHECK((sim.local_solution().u - (H.transpose() * v_end + w)).cwiseAbs().maxCoeff() < 1e-13);
}

TEST_CASE("imposed DOFs are not unknowns: their velocity enters q", "[stepper]") {
  const double R = 0.01, t = 0.002, v = 0.2;
  Bodies bodies;
  const int wall = bodies.add_wall(-0.5 * t, -0.1, -0.5 * t, 0.1, t);
  bodies.dof_value[wall][0] = v;
  const int disk = bodies.add_disk(R + 1e-4, 0.0, R, 1000.0);
  bodies.vx[disk] = -0.1;
  StepOptions options;
  options.gravity_on = false;
  options.detection.alert_distance = 0.1 * R;
  Simulation sim(bodies, options);
  const StepReport report = sim.step();
  REQUIRE(report.contacts == 1);
  CHECK(report.unknowns == 2);  // the disk's translation; its rotation dropped (mu = 0), the wall imposed
  CHECK(report.dimension == 1);
  // n points from the wall (j) to the disk (i): u_N = v_disk,x - v_wall,x.
  const double gap = sim.contacts().gap[0];
  CHECK(gap == Approx(1e-4).epsilon(1e-9));
  CHECK(sim.local_problem().q[0] == Approx(-0.1 - v + gap / (options.time_step * options.theta)).epsilon(1e-12));
  CHECK(sim.bodies().vx[wall] == v);
}

TEST_CASE("a damped DOF is the theta-method's dashpot: v+ = v- + h (F - c v-) / (m + h theta c)", "[stepper]") {
  // formulation.md §1, "a damped DOF": with F constant the recurrence is v+ = a v- + b,
  // a = (m - h (1 - theta) c) / (m + h theta c), b = h F / (m + h theta c), whose fixed
  // point is the dashpot's terminal velocity F / c.
  const double R = 0.01, F = 0.3, c = 400.0, v0 = 0.05;
  const int steps = 60;
  for (double theta : {0.5, 0.75, 1.0}) {
    Bodies bodies;
    const int disk = bodies.add_disk(0.0, 0.0, R, 1000.0);
    bodies.vx[disk] = v0;
    bodies.dof_value[disk][0] = F;
    bodies.damping[disk][0] = c;
    StepOptions options;
    options.gravity_on = false;
    options.theta = theta;
    Simulation sim(bodies, options);
    const double m = bodies.mass[disk], h = options.time_step;
    const double a = (m - h * (1.0 - theta) * c) / (m + h * theta * c), b = h * F / (m + h * theta * c);
    double v = v0, x = 0.0;
    for (int n = 0; n < steps; ++n) {
      sim.step();
      const double v_next = a * v + b;
      x += h * ((1.0 - theta) * v + theta * v_next);
      v = v_next;
    }
    CAPTURE(theta);
    CHECK(sim.bodies().vx[disk] == Approx(v).epsilon(1e-13));
    CHECK(sim.bodies().x[disk] == Approx(x).epsilon(1e-12));
    CHECK(v == Approx(F / c + std::pow(a, steps) * (v0 - F / c)).epsilon(1e-12));
    CHECK(std::abs(v - F / c) < 1e-3 * std::abs(v0 - F / c));  // near the terminal velocity
    CHECK(sim.bodies().vy[disk] == 0.0);                          // the undamped, unforced y stays at rest
  }
}

TEST_CASE("a damped DOF carries the same static load, and damping on an imposed DOF does nothing", "[stepper]") {
  // A disk pushed by F against a fixed wall: at rest the contact carries F whatever the
  // damping (the dashpot's force vanishes with the velocity).
  const double R = 0.01, t = 0.002, F = 2.0;
  Bodies bodies;
  const int wall = bodies.add_wall(-0.5 * t, -0.1, -0.5 * t, 0.1, t);
  bodies.damping[wall][0] = 1e6;  // an imposed DOF: no effect
  bodies.dof_value[wall][0] = 0.0;
  const int disk = bodies.add_disk(R + 1e-3, 0.0, R, 1000.0);
  bodies.vx[disk] = -0.2;
  bodies.dof_value[disk][0] = -F;
  bodies.damping[disk][0] = 50.0;
  StepOptions options;
  options.gravity_on = false;
  options.detection.alert_distance = 0.2 * R;
  options.solver_options.tolerance = 1e-12;
  Simulation sim(bodies, options);
  for (int n = 0; n < 400; ++n) sim.step();
  REQUIRE(sim.contacts().size() == 1);
  CHECK(sim.contacts().rn[0] / options.time_step == Approx(F).epsilon(1e-8));
  CHECK(std::abs(sim.bodies().vx[disk]) < 1e-9);
  CHECK(sim.bodies().vx[wall] == 0.0);
  CHECK(sim.bodies().x[wall] == -0.5 * t);
}

TEST_CASE("the frictionless disk shortcuts give the general path's positions", "[stepper]") {
  const double R = 0.01;
  const Bodies bodies = falling_packing(5, 4, R, false);
  StepOptions options;
  options.detection.alert_distance = 0.2 * R;
  options.friction.set(0, 0, 0.0);
  options.solver_options.tolerance = 1e-12;
  StepOptions general = options;
  general.shortcuts = false;
  Simulation fast(bodies, options), slow(bodies, general);
  int contacts = 0;
  for (int n = 0; n < 400; ++n) {
    const StepReport a = fast.step(), b = slow.step();
    REQUIRE(a.contacts == b.contacts);
    REQUIRE(a.solver.converged());
    REQUIRE(b.solver.converged());
    contacts = std::max(contacts, a.contacts);
    if (a.contacts > 0) {
      REQUIRE(a.dimension == 1);
      REQUIRE(b.dimension == 2);
    }
    REQUIRE(a.unknowns == 2 * 20);
    REQUIRE(b.unknowns == 3 * 20);
  }
  CHECK(contacts > 20);
  CHECK(max_position_difference(fast.bodies(), slow.bodies()) < 1e-9 * R);
}

TEST_CASE("frictionless RCRs keep their rotations as unknowns", "[stepper]") {
  Bodies bodies = falling_packing(3, 2, 0.01, true);
  StepOptions options;
  options.friction.set(0, 0, 0.0);
  Simulation sim(bodies, options);
  const StepReport report = sim.step();
  CHECK(report.unknowns == 3 * 6);
}

TEST_CASE("a backend without normal-only support solves frictionless steps with d = 2", "[stepper]") {
  const double R = 0.01;
  const Bodies bodies = falling_packing(3, 2, R, false);
  StepOptions options;
  options.detection.alert_distance = 0.2 * R;
  options.friction.set(0, 0, 0.0);
  options.solver_options.tolerance = 1e-12;
  REQUIRE_FALSE(find_solver("fb-newton")->supports_1d);
  StepOptions other = options;
  other.solver = "fb-newton";
  Simulation nsgs(bodies, options), newton(bodies, other);
  for (int n = 0; n < 300; ++n) {
    const StepReport a = nsgs.step(), b = newton.step();
    if (b.contacts > 0) REQUIRE(b.dimension == 2);
    REQUIRE(b.solver.converged());
  }
  CHECK(max_position_difference(nsgs.bodies(), newton.bodies()) < 1e-9 * R);
}

TEST_CASE("warm start: a static packing re-solves in at most a few iterations", "[stepper]") {
  const double R = 0.01;
  Bodies bodies = falling_packing(4, 3, R, true);
  StepOptions options;
  options.detection.alert_distance = 0.2 * R;
  Simulation sim(bodies, options);
  for (int n = 0; n < 3000; ++n) sim.step();  // settle (0.6 s)
  int most = 0;
  for (int n = 0; n < 20; ++n) {
    const StepReport report = sim.step();
    REQUIRE(report.solver.converged());
    most = std::max(most, report.solver.iterations);
  }
  CHECK(most <= 3);
  // Without the warm start the same problem takes many more sweeps.
  Solution cold;
  const SolverReport report = find_solver("nsgs")->make()->solve(sim.local_problem(), options.solver_options, cold);
  CHECK(report.iterations > 5 * std::max(most, 1));
}

TEST_CASE("warm start: a pair whose points change features keeps its load", "[stepper]") {
  // An RCR lying on a floor: parallel to it, a side-side pair (features 8 and 9). Tilted
  // past the parallel tolerance, the same pair is two cap-on-side points (other keys):
  // the previous impulse of the pair is their warm start, not zero.
  Bodies bodies;
  const double t = 0.002, cap = 0.002, half = 0.006;
  bodies.add_wall(-0.05, -0.5 * t, 0.05, -0.5 * t, t);
  const int rcr = bodies.add_rcr(0.0, cap, 0.0, cap, half, 1000.0);
  StepOptions options;
  options.detection.alert_distance = 0.2 * cap;
  options.solver_options.tolerance = 1e-10;
  Simulation sim(bodies, options);
  for (int n = 0; n < 50; ++n) sim.step();
  const auto features = [&] {
    std::vector<int> f;
    for (int a = 0; a < sim.contacts().size(); ++a) f.push_back(static_cast<int>(sim.contacts().key[a] & 0xFFFFu));
    return f;
  };
  REQUIRE(features() == std::vector<int>{8, 9});
  double before = 0.0;
  for (int a = 0; a < sim.contacts().size(); ++a) before += sim.contacts().rn[a];
  REQUIRE(before > 0.0);
  sim.bodies().theta[rcr] = 5.0 * options.detection.parallel_tolerance;
  sim.step();
  const std::vector<int> tilted = features();
  REQUIRE(!tilted.empty());
  for (int f : tilted) REQUIRE(f < 8);  // cap-on-side points now
  test::TempDir dir;
  sim.dump_step(dir.file("step.hdf5"));
  const FclibFile file = read_fclib(dir.file("step.hdf5"));
  REQUIRE(file.guesses.size() == 1);
  double guessed = 0.0;
  for (int a = 0; a < file.local.contacts(); ++a) guessed += file.guesses[0].r[2 * a];
  CHECK(guessed == Approx(before).epsilon(1e-12));
}

TEST_CASE("dump_step writes the step's problem as FCLIB, d = 1 expanded to d = 2 with mu = 0", "[stepper]") {
  const double R = 0.01;
  const bool frictionless = GENERATE(true, false);
  StepOptions options;
  options.detection.alert_distance = 0.2 * R;
  if (frictionless) options.friction.set(0, 0, 0.0);
  Simulation sim(falling_packing(4, 3, R, false), options);
  for (int n = 0; n < 500; ++n) sim.step();
  const LocalProblem& problem = sim.local_problem();
  const int nc = problem.contacts();
  REQUIRE(nc > 10);
  REQUIRE(problem.dimension == (frictionless ? 1 : 2));

  test::TempDir dir;
  const std::string path = dir.file("step.hdf5");
  sim.dump_step(path);
  const FclibFile file = read_fclib(path);
  REQUIRE(file.kind == FclibKind::local);
  REQUIRE(file.local.dimension == 2);
  REQUIRE(file.local.contacts() == nc);
  REQUIRE(file.solution.has_value());
  const Eigen::MatrixXd W = file.local.W, W_step = problem.W;
  for (int a = 0; a < nc; ++a) {
    CHECK(file.solution->r[2 * a] == sim.contacts().rn[a]);
    CHECK(file.solution->r[2 * a + 1] == sim.contacts().rt[a]);
    CHECK(file.local.q[2 * a] == problem.q[problem.dimension * a]);
    CHECK(file.local.mu[a] == problem.mu[a]);
    for (int b = 0; b < nc; ++b) CHECK(W(2 * a, 2 * b) == W_step(problem.dimension * a, problem.dimension * b));
  }
  // The step's impulses solve the file's problem (to the step's tolerance; a hyperstatic
  // packing has many solutions, so compare by error, formulation.md §5).
  CHECK(local_error(file.local, file.solution->r).error <= options.solver_options.tolerance);
  // The warm start the engine used (previous impulses by contact identity) is /guesses/1.
  REQUIRE(file.guesses.size() == 1);
  const Vector& guess = file.guesses[0].r;
  REQUIRE(guess.size() == 2 * nc);
  for (int a = 0; a < nc; ++a) CHECK(std::isfinite(guess[2 * a]));
  CHECK(guess.norm() > 0.0);
  if (frictionless)
    for (int a = 0; a < nc; ++a) CHECK(guess[2 * a + 1] == 0.0);
}

TEST_CASE("step reports and the history account for every step", "[stepper]") {
  Simulation sim(falling_packing(3, 2, 0.01, true), StepOptions{});
  double total = 0.0;
  for (int n = 1; n <= 50; ++n) {
    const StepReport report = sim.step();
    CHECK(report.step == n);
    CHECK(report.time == Approx(n * sim.options().time_step));
    CHECK(report.seconds() >= report.solve_seconds);
    CHECK(report.solver.solver == "nsgs");
    total += report.seconds();
  }
  const StepHistory& history = sim.history();
  REQUIRE(history.size() == 50);
  CHECK(history.status.back() == SolverStatus::converged);
  double recorded = 0.0;
  for (double s : history.seconds) recorded += s;
  CHECK(recorded == Approx(total));
}

TEST_CASE("seconds per step of a small packing", "[.][timing]") {
  const double R = 0.01;
  const int side = GENERATE(10, 20);  // 100 or 400 particles, a third of them RCRs
  StepOptions options;
  options.detection.alert_distance = 0.2 * R;
  Simulation sim(falling_packing(side, side, R, true), options);
  for (int n = 0; n < 4000; ++n) sim.step();  // settle (0.8 s)
  StepReport sum;
  const int steps = 500;
  int iterations = 0;
  for (int n = 0; n < steps; ++n) {
    const StepReport r = sim.step();
    sum.detection_seconds += r.detection_seconds;
    sum.assembly_seconds += r.assembly_seconds;
    sum.solve_seconds += r.solve_seconds;
    sum.update_seconds += r.update_seconds;
    sum.contacts = r.contacts;
    iterations += r.solver.iterations;
  }
  std::printf("%d particles, %d contacts: %.3e s per step (detection %.2e, assembly %.2e, solve %.2e, update %.2e), "
              "%.1f nsgs iterations per step\n",
              side * side, sum.contacts, sum.seconds() / steps, sum.detection_seconds / steps,
              sum.assembly_seconds / steps, sum.solve_seconds / steps, sum.update_seconds / steps,
              static_cast<double>(iterations) / steps);
}

// nsgs sweeps on the factors H, M^-1 H: W is not assembled during the steps
// (StepOptions::assemble_delassus = false), only on demand, and the steps are the same.
TEST_CASE("W assembled on demand: the same steps as assembling it every step", "[stepper][factors]") {
  const double R = 0.01;
  const bool frictionless = GENERATE(true, false);
  INFO("frictionless " << frictionless);
  const Bodies bodies = falling_packing(5, 4, R, true);
  StepOptions options;
  options.detection.alert_distance = 0.2 * R;
  if (frictionless) options.friction.set(0, 0, 0.0);
  StepOptions every_step = options;
  every_step.assemble_delassus = true;
  StepOptions on_w = every_step;
  on_w.solver_options.nsgs.use_factors = false;
  Simulation lazy(bodies, options), eager(bodies, every_step);
  for (int n = 1; n <= 800; ++n) {
    const StepReport a = lazy.step(), b = eager.step();
    REQUIRE(a.solver.converged());
    REQUIRE(a.solver.iterations == b.solver.iterations);
    // Sweeping on W's rows gives the same step to round-off, from the same state (over
    // many steps of a falling packing round-off grows, as any two roundings of it would).
    if (n % 100 != 0) continue;
    const auto resumed = [&](const StepOptions& o) {
      return Simulation(lazy.bodies(), o, lazy.contacts(), lazy.time(), lazy.step_index(), lazy.history());
    };
    Simulation on_factors = resumed(options), on_rows = resumed(on_w);
    on_factors.step();
    on_rows.step();
    INFO("step " << n);
    CHECK(max_position_difference(on_factors.bodies(), on_rows.bodies()) <= 1e-9 * R);
  }
  // Not reading W changes nothing (bitwise): the iterates never read it.
  CHECK(max_position_difference(lazy.bodies(), eager.bodies()) == 0.0);
  // On demand, W is the assembled H^T M^-1 H of the last step.
  const LocalProblem& problem = lazy.local_problem();
  const LocalProblem& reference = eager.local_problem();
  REQUIRE(problem.contacts() > 20);
  REQUIRE(problem.W.rows() == reference.W.rows());
  CHECK((Eigen::MatrixXd(problem.W) - Eigen::MatrixXd(reference.W)).norm() == 0.0);
  CHECK((problem.q - reference.q).norm() == 0.0);
  const SparseMatrix HtG = SparseMatrix(problem.factors.H.transpose()) * problem.factors.G;
  CHECK((Eigen::MatrixXd(HtG) - Eigen::MatrixXd(problem.W)).cwiseAbs().maxCoeff() <=
        1e-12 * Eigen::MatrixXd(problem.W).cwiseAbs().maxCoeff());
}

TEST_CASE("the hybrid policy hands a step nsgs leaves above the tolerance to the fallback backend", "[stepper]") {
  const double R = 0.01;
  StepOptions options;
  options.detection.alert_distance = 0.2 * R;
  options.solver_options.tolerance = 1e-9;
  options.solver_options.max_iterations = 3;  // nsgs stops short on most steps
  options.fallback_solver = "ipm";             // with its own cap (fallback_max_iterations)
  Simulation sim(falling_packing(4, 3, R, true), options);
  int fallbacks = 0;
  for (int n = 0; n < 800; ++n) {
    const StepReport report = sim.step();
    if (report.contacts == 0) continue;
    INFO("step " << report.step << ": " << report.solver.message << "; fallback " << report.fallback << ", first error " << report.first_error << ", d " << report.dimension << ", contacts " << report.contacts);
    // The fallback runs exactly when nsgs did not converge, and never makes a step worse.
    if (report.fallback) {
      ++fallbacks;
      CHECK(report.solver.error <= report.first_error);
    }
    CHECK(report.solver.converged());
    CHECK(report.solver.error <= 1e-9);
  }
  CHECK(fallbacks > 20);
  Simulation plain(falling_packing(4, 3, R, true), [&] {
    StepOptions o = options;
    o.fallback_solver.clear();
    return o;
  }());
  int unconverged = 0;
  for (int n = 0; n < 800; ++n) unconverged += !plain.step().solver.converged();
  CHECK(unconverged > 20);  // without the fallback the same cap leaves steps unconverged
}

TEST_CASE("fallback_after tries the fallback every N iterations without disturbing the first backend", "[stepper]") {
  const double R = 0.01;
  StepOptions options;
  options.detection.alert_distance = 0.2 * R;
  options.solver_options.tolerance = 1e-9;
  options.solver_options.max_iterations = 5000;
  options.fallback_solver = "pg";
  options.fallback_after = 5;            // a pg try every 5 sweeps of nsgs
  options.fallback_try_iterations = 1;   // one pg iteration rarely finishes: nsgs goes on
  options.fallback_max_iterations = 1;
  Simulation sim(falling_packing(4, 3, R, true), options);
  StepOptions alone = options;
  alone.fallback_solver.clear();
  Simulation plain(falling_packing(4, 3, R, true), alone);
  int tried = 0, finished_by_nsgs = 0, compared = 0;
  bool same_so_far = true;  // no pg try has ended a step yet: both runs are the same steps
  for (int n = 0; n < 400; ++n) {
    const StepReport report = sim.step();
    const StepReport reference = plain.step();
    INFO("step " << report.step << ": " << report.solver.message << "; first iterations " << report.first_iterations
                 << ", fallback iterations " << report.fallback_iterations);
    CHECK(report.solver.converged());  // the whole cap is still there for nsgs
    CHECK(report.iterations() == (report.fallback ? report.first_iterations + report.fallback_iterations
                                                  : report.solver.iterations));
    if (report.fallback) {
      ++tried;
      CHECK(report.first_iterations >= 5);
      // At most one try per 5 sweeps, each of one pg iteration.
      CHECK(report.fallback_iterations >= 1);
      CHECK(report.fallback_iterations <= report.first_iterations / 5);
      if (report.solver.solver == "nsgs") ++finished_by_nsgs;
    }
    if (report.solver.solver == "pg") same_so_far = false;
    if (same_so_far) {
      // The tries do not touch nsgs: the same sweeps, the same state, bit for bit.
      ++compared;
      CHECK(report.first_iterations == reference.solver.iterations);
      CHECK(report.solver.error == reference.solver.error);
      CHECK(sim.bodies().x == plain.bodies().x);
      CHECK(sim.bodies().omega == plain.bodies().omega);
    }
  }
  CHECK(tried > 20);
  CHECK(finished_by_nsgs > 10);
  CHECK(compared > 20);
  StepOptions bad = options;
  bad.fallback_after = -1;
  CHECK(bad.validate().find("fallback_after") != std::string::npos);
}

TEST_CASE("StepOptions::validate names an unknown fallback backend", "[stepper]") {
  StepOptions options;
  options.fallback_solver = "typo";
  CHECK(options.validate().find("fallback_solver: unknown backend 'typo'") != std::string::npos);
}
