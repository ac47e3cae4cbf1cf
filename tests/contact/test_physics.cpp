// Known answers of the Moreau-Jean stepper (formulation.md §1): free fall, resting
// contacts, stick / slip / rolling on inclines, line contacts, collisions, imposed
// velocities and forces. Contacts come from the ContactDetector.
#include <catch2/catch.hpp>

#include "contact/stepper.hpp"

#include <algorithm>
#include <cmath>

using namespace nscd;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kG = 9.81;

double relative(double value, double expected) { return std::abs(value - expected) / std::abs(expected); }

StepOptions options_with_alert(double alert) {
  StepOptions options;
  options.detection.alert_distance = alert;
  return options;
}

// An inclined wall through the origin at angle `a` (rad), 1 m long, with its upper
// surface on the line through the origin; returns the body index.
int add_incline(Bodies& bodies, double a, double thickness) {
  const double c = std::cos(a), s = std::sin(a), depth = 0.5 * thickness;  // centre line below the surface
  return bodies.add_wall(-0.5 * c + s * depth, -0.5 * s - c * depth, 0.5 * c + s * depth, 0.5 * s - c * depth,
                         thickness);
}

// Velocity along the incline, downwards (m/s), and across it (m/s).
double down_slope(const Bodies& b, int k, double a) { return -(b.vx[k] * std::cos(a) + b.vy[k] * std::sin(a)); }
double across_slope(const Bodies& b, int k, double a) { return -b.vx[k] * std::sin(a) + b.vy[k] * std::cos(a); }

}  // namespace

TEST_CASE("free fall with theta = 0.5 is the exact parabola", "[physics]") {
  Bodies bodies;
  bodies.add_disk(0.0, 10.0, 0.01, 1000.0);
  bodies.vx[0] = 0.2;
  bodies.vy[0] = 0.3;
  StepOptions options;
  options.time_step = 1e-3;
  Simulation sim(bodies, options);
  for (int n = 1; n <= 1000; ++n) {
    sim.step();
    const double t = n * options.time_step;
    REQUIRE(relative(sim.bodies().y[0], 10.0 + 0.3 * t - 0.5 * kG * t * t) < 1e-12);
    REQUIRE(relative(sim.bodies().x[0], 0.2 * t) < 1e-12);
    REQUIRE(relative(sim.bodies().vy[0], 0.3 - kG * t) < 1e-12);
  }
  CHECK(sim.step_index() == 1000);
  CHECK(sim.time() == Approx(1.0).epsilon(1e-12));
}

TEST_CASE("free fall with theta = 1 follows the backward Euler formula", "[physics]") {
  // v_n = v0 - n g h,  y_n = y0 + h sum_{k=1..n} v_k = y0 + n h v0 - g h^2 n (n + 1) / 2.
  Bodies bodies;
  bodies.add_disk(0.0, 1.0, 0.01, 1000.0);
  bodies.vy[0] = 0.3;
  StepOptions options;
  options.time_step = 1e-3;
  options.theta = 1.0;
  Simulation sim(bodies, options);
  const double h = options.time_step;
  for (int n = 1; n <= 1000; ++n) {
    sim.step();
    REQUIRE(relative(sim.bodies().vy[0], 0.3 - n * kG * h) < 1e-12);
    REQUIRE(relative(sim.bodies().y[0], 1.0 + n * h * 0.3 - kG * h * h * n * (n + 1) / 2.0) < 1e-12);
  }
}

TEST_CASE("a disk resting on a fixed wall carries m g h and does not move", "[physics]") {
  const double R = 0.01, t = 0.002;
  Bodies bodies;
  bodies.add_wall(-0.1, 0.0, 0.1, 0.0, t);
  const int disk = bodies.add_disk(0.0, 0.5 * t + R, R, 1000.0);
  StepOptions options = options_with_alert(0.1 * R);
  options.solver_options.tolerance = 1e-10;
  Simulation sim(bodies, options);
  const double m = bodies.mass[disk], h = sim.options().time_step;
  for (int n = 0; n < 1000; ++n) {
    const StepReport report = sim.step();
    REQUIRE(report.contacts == 1);
    REQUIRE(report.dimension == 1);  // particle-wall mu = 0 by default
    REQUIRE(relative(sim.contacts().rn[0], m * kG * h) < 1e-8);
  }
  CHECK(std::abs(sim.bodies().y[disk] - (0.5 * t + R)) < 1e-12 * R);
  CHECK(std::abs(sim.bodies().vy[disk]) < 1e-12);
  CHECK(sim.bodies().x[disk] == 0.0);
}

TEST_CASE("a pyramid of disks in a box stays at rest", "[physics]") {
  const double R = 0.01, t = 0.002;
  const bool frictionless = GENERATE(true, false);
  // Plain sweeps (the engine's default) and Anderson mixing: without its safeguards the
  // mixed pile sank 1e-5 R (self-stress along W's null space loosened the tolerance).
  const int anderson = GENERATE(0, 2);
  INFO("frictionless " << frictionless << ", anderson memory " << anderson);
  Bodies bodies;
  bodies.add_wall(-t, -0.5 * t, 6 * R + t, -0.5 * t, t);         // floor: surface y = 0
  bodies.add_wall(-0.5 * t, -t, -0.5 * t, 8 * R, t);             // left: x = 0
  bodies.add_wall(6 * R + 0.5 * t, -t, 6 * R + 0.5 * t, 8 * R, t);  // right: x = 6 R
  const double row = std::sqrt(3.0) * R;
  for (double x : {R, 3 * R, 5 * R}) bodies.add_disk(x, R, R, 1000.0);
  for (double x : {2 * R, 4 * R}) bodies.add_disk(x, R + row, R, 1000.0);
  bodies.add_disk(3 * R, R + 2 * row, R, 1000.0);

  StepOptions options = options_with_alert(0.05 * R);
  if (frictionless) options.friction.set(0, 0, 0.0);
  options.solver_options.nsgs.anderson_memory = anderson;
  Simulation sim(bodies, options);
  double deepest = 0.0;
  for (int n = 0; n < 10000; ++n) {
    const StepReport report = sim.step();
    REQUIRE(report.contacts == 14);
    REQUIRE(report.solver.converged());
    REQUIRE(report.dimension == (frictionless ? 1 : 2));
    for (double g : sim.contacts().gap) deepest = std::min(deepest, g);
  }
  CHECK(-deepest < 1e-6 * R);
  double drift = 0.0, speed = 0.0;
  for (int k = 3; k < sim.bodies().size(); ++k) {
    drift = std::max({drift, std::abs(sim.bodies().x[k] - bodies.x[k]), std::abs(sim.bodies().y[k] - bodies.y[k])});
    speed = std::max({speed, std::abs(sim.bodies().vx[k]), std::abs(sim.bodies().vy[k])});
  }
  CHECK(drift < 1e-6 * R);
  // The velocity left is the last step's solver residual: err <= tol (1e-6) relative to
  // max(||q||, ||r||, ||u||), and ||q|| >= g h (the free fall of a step) summed over the
  // 14 contacts: a few tol g h (1.2e-6 g h measured with mixing, whose iterates change
  // with round-off; below 1e-6 g h with plain sweeps).
  CHECK(speed < 4 * sim.options().solver_options.tolerance * kG * sim.options().time_step);
  // The floor carries the whole weight.
  BodyForces forces;
  sim.contact_forces(forces);
  double weight = 0.0;
  for (int k = 3; k < sim.bodies().size(); ++k) weight += sim.bodies().mass[k] * kG;
  CHECK(relative(forces.fy[0], -weight) < 1e-5);
}

TEST_CASE("a block on an incline sticks when tan a <= mu, else slides at g (sin a - mu cos a)", "[physics]") {
  const double R = 0.01, t = 0.002;
  const auto [degrees, mu] = GENERATE(std::pair{20.0, 0.5}, std::pair{26.0, 0.5}, std::pair{30.0, 0.3},
                                      std::pair{40.0, 0.2});
  const double a = degrees * kPi / 180.0;
  Bodies bodies;
  add_incline(bodies, a, t);
  const int disk = bodies.add_disk(-std::sin(a) * R, std::cos(a) * R, R, 1000.0);
  bodies.control[disk][2] = DofControl::velocity;  // no rolling: a sliding block
  StepOptions options = options_with_alert(0.1 * R);
  options.friction.set(0, 1, mu);
  options.solver_options.tolerance = 1e-12;
  Simulation sim(bodies, options);
  const int steps = 2000;
  for (int n = 0; n < steps; ++n) {
    const StepReport report = sim.step();
    REQUIRE(report.contacts == 1);
    REQUIRE(report.dimension == 2);
  }
  const double time = steps * options.time_step;
  if (std::tan(a) <= mu) {
    CHECK(std::abs(sim.bodies().vx[disk]) < 1e-12);
    CHECK(std::abs(sim.bodies().vy[disk]) < 1e-12);
  } else {
    const double acceleration = kG * (std::sin(a) - mu * std::cos(a));
    CHECK(relative(down_slope(sim.bodies(), disk, a), acceleration * time) < 1e-6);
    CHECK(std::abs(across_slope(sim.bodies(), disk, a)) < 1e-9);
  }
}

TEST_CASE("a disk free to turn rolls down an incline at 2/3 g sin a", "[physics]") {
  // Rolling without slip (tan a <= 3 mu): m a = m g sin a - f, I alpha = f R, a = alpha R.
  const double R = 0.01, t = 0.002, a = 30.0 * kPi / 180.0;
  Bodies bodies;
  add_incline(bodies, a, t);
  const int disk = bodies.add_disk(-std::sin(a) * R, std::cos(a) * R, R, 1000.0);
  StepOptions options = options_with_alert(0.1 * R);
  options.friction.set(0, 1, 0.5);
  options.solver_options.tolerance = 1e-12;
  Simulation sim(bodies, options);
  const int steps = 2000;
  for (int n = 0; n < steps; ++n) sim.step();
  const double speed = (2.0 / 3.0) * kG * std::sin(a) * steps * options.time_step;
  CHECK(relative(down_slope(sim.bodies(), disk, a), speed) < 1e-6);
  CHECK(relative(sim.bodies().omega[disk] * R, speed) < 1e-6);  // rolls: contact point at rest
}

TEST_CASE("an RCR lying on an incline sticks or slides on its two-point line contact", "[physics]") {
  const double r = 0.004, half = 0.01, t = 0.002;
  const auto [degrees, mu] = GENERATE(std::pair{20.0, 0.5}, std::pair{35.0, 0.4});
  const double a = degrees * kPi / 180.0;
  Bodies bodies;
  add_incline(bodies, a, t);
  const int rcr = bodies.add_rcr(-std::sin(a) * r, std::cos(a) * r, a, r, half, 1000.0);
  StepOptions options = options_with_alert(0.1 * r);
  options.friction.set(0, 1, mu);
  options.solver_options.tolerance = 1e-12;
  Simulation sim(bodies, options);
  const int steps = 2000;
  for (int n = 0; n < steps; ++n) {
    const StepReport report = sim.step();
    REQUIRE(report.contacts == 2);
    REQUIRE(sim.contacts().type[0] == ContactType::ss);
    REQUIRE(sim.contacts().group[1] == sim.contacts().group[0]);
    REQUIRE(sim.contacts().rn[0] > 0.0);
    REQUIRE(sim.contacts().rn[1] > 0.0);
  }
  const double time = steps * options.time_step;
  if (std::tan(a) <= mu) {
    CHECK(std::abs(sim.bodies().vx[rcr]) < 1e-12);
    CHECK(std::abs(sim.bodies().vy[rcr]) < 1e-12);
  } else {
    CHECK(relative(down_slope(sim.bodies(), rcr, a), kG * (std::sin(a) - mu * std::cos(a)) * time) < 1e-6);
  }
  CHECK(std::abs(sim.bodies().omega[rcr]) < 1e-9);
  CHECK(std::abs(across_slope(sim.bodies(), rcr, a)) < 1e-9);
}

TEST_CASE("an RCR lying flat on a wall: two impulses balance weight and moment", "[physics]") {
  const double r = 0.004, half = 0.012, t = 0.002;
  Bodies bodies;
  bodies.add_wall(-0.1, -0.5 * t, 0.1, -0.5 * t, t);
  const int rcr = bodies.add_rcr(0.003, r, 0.0, r, half, 1000.0);
  StepOptions options = options_with_alert(0.1 * r);
  options.solver_options.tolerance = 1e-12;
  Simulation sim(bodies, options);
  const double weight = bodies.mass[rcr] * kG;
  for (int n = 0; n < 100; ++n) sim.step();
  const Contacts& c = sim.contacts();
  REQUIRE(c.size() == 2);
  CHECK(c.type[0] == ContactType::ss);
  CHECK(relative(c.rn[0] + c.rn[1], weight * sim.options().time_step) < 1e-9);
  BodyForces forces;
  sim.contact_forces(forces);
  CHECK(relative(forces.fy[rcr], weight) < 1e-9);
  CHECK(std::abs(forces.moment[rcr]) < 1e-9 * weight * half);
  CHECK(std::abs(sim.bodies().theta[rcr]) < 1e-12);
  CHECK(std::abs(sim.bodies().y[rcr] - r) < 1e-12);
}

TEST_CASE("two disks colliding without restitution end with equal normal velocities", "[physics]") {
  // No gravity, mu = 0: plastic impact along the normal, tangential velocities kept.
  const double r1 = 0.01, r2 = 0.015;
  const double angle = GENERATE(0.0, 0.6);  // normal direction: head on, or oblique
  const double nx = std::cos(angle), ny = std::sin(angle);
  Bodies bodies;
  const int a = bodies.add_disk(0.0, 0.0, r1, 1000.0);
  const int b = bodies.add_disk((r1 + r2) * nx, (r1 + r2) * ny, r2, 800.0);
  bodies.vx[a] = 1.0;
  bodies.vy[a] = 0.25;
  bodies.vx[b] = -0.5;
  StepOptions options = options_with_alert(0.01 * r1);
  options.gravity_on = false;
  options.friction.set(0, 0, 0.0);
  Simulation sim(bodies, options);
  const double ma = bodies.mass[a], mb = bodies.mass[b];
  const auto energy = [&](const Bodies& s) {
    return 0.5 * ma * (s.vx[a] * s.vx[a] + s.vy[a] * s.vy[a]) + 0.5 * mb * (s.vx[b] * s.vx[b] + s.vy[b] * s.vy[b]);
  };
  const StepReport report = sim.step();
  REQUIRE(report.contacts == 1);
  const Bodies& s = sim.bodies();
  const double una = s.vx[a] * nx + s.vy[a] * ny, unb = s.vx[b] * nx + s.vy[b] * ny;
  CHECK(std::abs(una - unb) < 1e-12);
  CHECK(std::abs((-s.vx[a] * ny + s.vy[a] * nx) - (-bodies.vx[a] * ny + bodies.vy[a] * nx)) < 1e-12);
  CHECK(std::abs((-s.vx[b] * ny + s.vy[b] * nx) - (-bodies.vx[b] * ny + bodies.vy[b] * nx)) < 1e-12);
  CHECK(std::abs(ma * s.vx[a] + mb * s.vx[b] - (ma * bodies.vx[a] + mb * bodies.vx[b])) < 1e-12 * ma);
  CHECK(std::abs(ma * s.vy[a] + mb * s.vy[b] - (ma * bodies.vy[a] + mb * bodies.vy[b])) < 1e-12 * ma);
  CHECK(energy(s) < energy(bodies));
  double previous = energy(s);
  for (int n = 0; n < 50; ++n) {
    sim.step();
    CHECK(energy(sim.bodies()) <= previous * (1.0 + 1e-12));
    previous = energy(sim.bodies());
  }
}

TEST_CASE("a wall with an imposed velocity moves exactly at it and carries a disk along", "[physics]") {
  const double R = 0.01, t = 0.002, v = 0.05, w = -0.02;
  Bodies bodies;
  const int wall = bodies.add_wall(-0.5 * t, -0.1, -0.5 * t, 0.1, t);
  bodies.dof_value[wall] = {v, w, 0.0};
  const int disk = bodies.add_disk(R, 0.0, R, 1000.0);
  StepOptions options = options_with_alert(0.1 * R);
  options.gravity_on = false;
  Simulation sim(bodies, options);
  sim.step();
  CHECK(std::abs(sim.bodies().vx[disk] - v) < 1e-12);  // pushed: u_N = 0 after the step
  CHECK(sim.bodies().vx[wall] == v);
  for (int n = 1; n < 100; ++n) sim.step();
  const double h = options.time_step;
  CHECK(std::abs(sim.bodies().x[wall] - (bodies.x[wall] + 100 * h * v)) < 1e-15);
  CHECK(std::abs(sim.bodies().y[wall] - (bodies.y[wall] + 100 * h * w)) < 1e-15);
  CHECK(sim.bodies().theta[wall] == bodies.theta[wall]);
}

TEST_CASE("a piston pushed by a force onto a disk reaches r_N = F h", "[physics]") {
  const double R = 0.01, t = 0.002, F = 3.0;
  Bodies bodies;
  const int floor = bodies.add_wall(-0.1, -0.5 * t, 0.1, -0.5 * t, t);
  const int disk = bodies.add_disk(0.0, R, R, 1000.0);
  const int piston = bodies.add_wall(-0.1, 2 * R + 0.5 * t, 0.1, 2 * R + 0.5 * t, t, 0.2);
  bodies.control[piston][1] = DofControl::free;
  bodies.dof_value[piston][1] = -F;
  StepOptions options = options_with_alert(0.1 * R);
  options.gravity_on = false;
  options.solver_options.tolerance = 1e-12;
  Simulation sim(bodies, options);
  const double h = options.time_step;
  for (int n = 0; n < 200; ++n) {
    const StepReport report = sim.step();
    REQUIRE(report.contacts == 2);
    REQUIRE(report.unknowns == 3);  // the disk's x, y and the piston's y (rotation dropped: mu = 0)
  }
  for (int a = 0; a < 2; ++a) CHECK(relative(sim.contacts().rn[a], F * h) < 1e-8);
  BodyForces forces;
  sim.contact_forces(forces);
  CHECK(relative(forces.fy[piston], F) < 1e-8);
  CHECK(relative(forces.fy[floor], -F) < 1e-8);
  CHECK(std::abs(forces.fy[disk]) < 1e-8 * F);
  CHECK(std::abs(sim.bodies().y[piston] - bodies.y[piston]) < 1e-12);
}

TEST_CASE("the positive gap term keeps an overlap - the signed one with theta = 1 removes it in one step",
          "[physics]") {
  const double R = 0.01, t = 0.002, overlap = 1e-4 * R;
  Bodies bodies;
  bodies.add_wall(-0.1, -0.5 * t, 0.1, -0.5 * t, t);
  const int disk = bodies.add_disk(0.0, R - overlap, R, 1000.0);
  StepOptions options;
  options.detection.alert_distance = 0.1 * R;
  options.solver_options.tolerance = 1e-12;
  SECTION("positive (default)") {
    Simulation sim(bodies, options);
    for (int n = 0; n < 100; ++n) sim.step();
    CHECK(sim.contacts().gap[0] == Approx(-overlap).epsilon(1e-9));
    CHECK(std::abs(sim.bodies().vy[disk]) < 1e-12);
  }
  SECTION("signed, theta = 1") {
    options.gap_term = GapTerm::signed_gap;
    options.theta = 1.0;
    Simulation sim(bodies, options);
    sim.step();
    CHECK(std::abs(sim.bodies().y[disk] - R) < 1e-12 * R);
    CHECK(sim.bodies().vy[disk] == Approx(overlap / options.time_step).epsilon(1e-9));
  }
  SECTION("positive, a velocity push-out of half the overlap per step") {
    options.overlap_correction = 0.5;
    Simulation sim(bodies, options);
    sim.step();
    // u_N = c |g| / (h theta): the push-out is a velocity, kept after the step.
    CHECK(sim.bodies().vy[disk] == Approx(0.5 * overlap / (options.time_step * options.theta)).epsilon(1e-9));
  }
  SECTION("positive, a projection of half the overlap per step: positions move, velocities do not") {
    options.overlap_correction = 0.5;
    options.overlap_removal = OverlapRemoval::projection;
    Simulation sim(bodies, options);
    double expected = overlap;
    for (int n = 0; n < 10; ++n) {
      const StepReport report = sim.step();
      CHECK(report.projected_overlaps == 1);
      CHECK(report.projection_status == SolverStatus::converged);
      expected *= 0.5;
      CHECK(std::abs(sim.bodies().y[disk] - (R - expected)) < 1e-6 * overlap);
      CHECK(std::abs(sim.bodies().vy[disk]) < 1e-12);
    }
  }
}

TEST_CASE("the overlap projection moves two overlapping disks apart by their masses", "[physics]") {
  // Disks of masses m and 3 m overlapping by delta, no gravity, at rest: the projection
  // of the whole overlap (c = 1) moves them apart by 3/4 delta and 1/4 delta, momentum
  // and velocities untouched; the general path and the nsgs fallback (lemke has no d = 1)
  // give the same positions.
  const double R = 0.01, delta = 1e-5;
  Bodies bodies;
  const int light = bodies.add_disk(0.0, 0.0, R, 1000.0);
  const int heavy = bodies.add_disk(2.0 * R - delta, 0.0, R * std::sqrt(3.0), 1000.0);
  bodies.x[heavy] = R + R * std::sqrt(3.0) - delta;
  StepOptions options;
  options.gravity_on = false;
  options.detection.alert_distance = 0.1 * R;
  options.solver_options.tolerance = 1e-12;
  options.overlap_correction = 1.0;
  options.overlap_removal = OverlapRemoval::projection;
  const std::string solver = GENERATE(std::string("nsgs"), std::string("lemke"));
  options.solver = solver;
  Simulation sim(bodies, options);
  const StepReport report = sim.step();
  REQUIRE(report.contacts == 1);
  CHECK(report.projected_overlaps == 1);
  const double moved_light = bodies.x[light] - sim.bodies().x[light];
  const double moved_heavy = sim.bodies().x[heavy] - bodies.x[heavy];
  CHECK(moved_light == Approx(0.75 * delta).epsilon(1e-9));
  CHECK(moved_heavy == Approx(0.25 * delta).epsilon(1e-9));
  CHECK(sim.bodies().vx[light] == 0.0);
  CHECK(sim.bodies().vx[heavy] == 0.0);
  CHECK(std::abs(sim.bodies().y[light]) < 1e-15);
}

TEST_CASE("with the signed gap term and theta = 0.5 a plastic impact rebounds two steps later", "[physics]") {
  // Touching disks approaching at U: step 1 ends with u_N = 0 and the overlap h U / 2
  // (x+ uses the mean velocity); step 2 pushes it out at U / (h theta) * h / 2 = U.
  const double R = 0.01, U = 0.5;
  Bodies bodies;
  const int a = bodies.add_disk(0.0, 0.0, R, 1000.0);
  const int b = bodies.add_disk(2 * R, 0.0, R, 1000.0);
  bodies.vx[a] = U;
  StepOptions options;
  options.gravity_on = false;
  options.gap_term = GapTerm::signed_gap;
  options.detection.alert_distance = 0.1 * R;
  options.solver_options.tolerance = 1e-12;
  Simulation sim(bodies, options);
  sim.step();
  CHECK(std::abs(sim.bodies().vx[b] - sim.bodies().vx[a]) < 1e-12);
  CHECK(sim.contacts().gap[0] == Approx(0.0).margin(1e-15));
  sim.step();
  CHECK(sim.contacts().gap[0] == Approx(-0.5 * options.time_step * U).epsilon(1e-9));
  CHECK(sim.bodies().vx[b] - sim.bodies().vx[a] == Approx(U).epsilon(1e-9));
}
