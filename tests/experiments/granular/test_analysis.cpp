// Micromechanical analysis (Azema & Radjai 2010, sections III-VII) on hand-built
// packings with known answers.
#include <catch2/catch.hpp>

#include "experiments/granular/analysis.hpp"

#include <algorithm>
#include <cmath>
#include <random>

using namespace nscd;

namespace {

constexpr double pi = 3.14159265358979323846;
constexpr double h = 2e-4;  // time step: impulses are force * h

// Sets the impulses of contact a from the forces (N) f_n along n and f_t along t.
void set_force(Contacts& c, int a, double f_n, double f_t) {
  c.rn[a] = f_n * h;
  c.rt[a] = f_t * h;
}

// A particle-particle contact with normal angle theta, branch vector l = l_n n + l_t t
// from a new disk j at `base` to a new disk i, and force (f_n, f_t) in the contact frame.
int add_dimer(Bodies& b, Contacts& c, double theta, double l_n, double l_t, double f_n, double f_t,
              ContactType type = ContactType::cc, double base = 0.0) {
  const double nx = std::cos(theta), ny = std::sin(theta);
  const double lx = l_n * nx - l_t * ny, ly = l_n * ny + l_t * nx;
  const int j = b.add_disk(base, 0.0, 0.1, 1.0);
  const int i = b.add_disk(base + lx, ly, 0.1, 1.0);
  const int a = c.add(i, j, base + 0.5 * lx, 0.5 * ly, nx, ny, 0.0, type, c.size(), contact_key(i, j, 0));
  set_force(c, a, f_n, f_t);
  return a;
}

// Angles theta_k, k = 0 .. n-1, at the quantiles (k + 1/2)/n of the density
// (1/pi)(1 + a cos 2(theta - theta0)) on [0, pi): a deterministic harmonic sample.
std::vector<double> harmonic_quantiles(int n, double a, double theta0) {
  std::vector<double> angles(n);
  auto cdf = [&](double t) { return (t + 0.5 * a * (std::sin(2.0 * (t - theta0)) + std::sin(2.0 * theta0))) / pi; };
  for (int k = 0; k < n; ++k) {
    const double u = (k + 0.5) / n;
    double t = pi * u;
    for (int it = 0; it < 50; ++it) t -= (cdf(t) - u) / ((1.0 + a * std::cos(2.0 * (t - theta0))) / pi);
    angles[k] = t;
  }
  return angles;
}

const BoxGeometry unit_box{0.0, 1.0, 0.0, 1.0};

AnalysisOptions dimer_options() {
  AnalysisOptions o;
  o.min_contacts_non_floating = 1;  // a dimer's disks have one contact each
  return o;
}

void check_all_zero(const FrameAnisotropies& a, double tol) {
  CHECK(std::abs(a.a_c) < tol);
  CHECK(std::abs(a.a_ln) < tol);
  CHECK(std::abs(a.a_lt) < tol);
  CHECK(std::abs(a.a_fn) < tol);
  CHECK(std::abs(a.a_ft) < tol);
}

}  // namespace

TEST_CASE("isotropic contact set: every anisotropy vanishes", "[analysis]") {
  Bodies b;
  Contacts c;
  const int n = 12;
  for (int k = 0; k < n; ++k) add_dimer(b, c, k * pi / n, 1.0, 0.0, 1.0, 0.3);
  const PackingAnalysis r = analyze_packing(b, c, h, unit_box, dimer_options());
  REQUIRE(r.statistics_contacts == n);
  check_all_zero(r.contact_frame, 1e-12);
  check_all_zero(r.branch_frame, 1e-12);
  CHECK(r.stress.p == Approx(n / 2.0));  // sum n (x) n = (n/2) I, V = 1
  CHECK(r.stress.q < 1e-12);
  CHECK(r.orientations.particles == 0);  // disks only
}

TEST_CASE("contacts along the axes: a_c, a_fn, a_ln by hand", "[analysis]") {
  SECTION("all along x: a_c = 2, q/p = 1 = half sum") {
    Bodies b;
    Contacts c;
    for (int k = 0; k < 4; ++k) add_dimer(b, c, 0.0, 1.0, 0.0, 1.0, 0.0);
    const PackingAnalysis r = analyze_packing(b, c, h, unit_box, dimer_options());
    CHECK(r.stress.theta_sigma == Approx(0.0).margin(1e-12));
    CHECK(r.contact_frame.a_c == Approx(2.0));
    CHECK(std::abs(r.contact_frame.a_fn) < 1e-12);
    CHECK(r.q_over_p == Approx(1.0));
    CHECK(r.contact_frame.half_sum() == Approx(1.0));
  }
  SECTION("3 along x (f = 2), 1 along y (f = 1): F = diag(3/4, 1/4), a_c = 1, a_fn = 10/7 - 1") {
    Bodies b;
    Contacts c;
    for (int k = 0; k < 3; ++k) add_dimer(b, c, 0.0, 1.0, 0.0, 2.0, 0.0);
    add_dimer(b, c, pi / 2, 1.0, 0.0, 1.0, 0.0);
    const PackingAnalysis r = analyze_packing(b, c, h, unit_box, dimer_options());
    CHECK(r.contact_tensors.fabric(0, 0) == Approx(0.75));
    CHECK(r.contact_tensors.fabric(1, 1) == Approx(0.25));
    CHECK(r.contact_frame.a_c == Approx(1.0));
    CHECK(r.contact_frame.a_fn == Approx(3.0 / 7.0));
    CHECK(std::abs(r.contact_frame.a_ln) < 1e-12);
    // sigma = diag(6, 1): q/p = 5/7 = (1/2)(a_c + a_fn) exactly here.
    CHECK(r.q_over_p == Approx(5.0 / 7.0));
    CHECK(r.contact_frame.half_sum() == Approx(5.0 / 7.0));
    // Disks: the branch frame is the contact frame.
    CHECK(r.branch_frame.a_c == Approx(r.contact_frame.a_c));
    CHECK(r.branch_frame.a_fn == Approx(r.contact_frame.a_fn));
    CHECK(r.theta_c == Approx(0.0).margin(1e-12));
  }
  SECTION("branch lengths 1 along x, 2 along y: a_ln = 2 (3 - 2)/5 - a_c = -0.6") {
    Bodies b;
    Contacts c;
    for (int k = 0; k < 3; ++k) add_dimer(b, c, 0.0, 1.0, 0.0, 2.0, 0.0);
    add_dimer(b, c, pi / 2, 2.0, 0.0, 1.0, 0.0);
    const PackingAnalysis r = analyze_packing(b, c, h, unit_box, dimer_options());
    CHECK(r.contact_frame.a_c == Approx(1.0));
    CHECK(r.contact_frame.a_ln == Approx(-0.6));
    CHECK(std::abs(r.contact_frame.a_lt) < 1e-12);
    CHECK(r.branch_frame.a_ln == Approx(-0.6));
  }
}

TEST_CASE("one RCR squeezed between two walls: sigma_yy = F d / V", "[analysis]") {
  Bodies b;
  const double t = 0.1;  // wall thickness
  const int bottom = b.add_wall(-2.5, -0.5 - t / 2, 2.5, -0.5 - t / 2, t);
  const int top = b.add_wall(-2.5, 0.5 + t / 2, 2.5, 0.5 + t / 2, t);
  b.add_wall(-2.0 - t / 2, -1.0, -2.0 - t / 2, 1.0, t);
  b.add_wall(2.0 + t / 2, -1.0, 2.0 + t / 2, 1.0, t);
  const BoxGeometry box = box_inner_faces(b);
  CHECK(box.x_min == Approx(-2.0));
  CHECK(box.x_max == Approx(2.0));
  CHECK(box.y_min == Approx(-0.5));
  CHECK(box.y_max == Approx(0.5));
  CHECK(wall_bodies(b) == std::vector<int>{0, 1, 2, 3});
  // Horizontal RCR, R' = 0.5, L = 2: its flat sides lie on both walls (ss line contacts,
  // two points each, one group), each side pushed by F.
  const int p = b.add_rcr(0.0, 0.0, 0.0, 0.5, 1.0, 1.0);
  Contacts c;
  const double F = 3.0;
  int lead = c.add(p, bottom, -1.0, -0.5, 0.0, 1.0, 0.0, ContactType::ss, 0, contact_key(p, bottom, 8));
  c.add(p, bottom, 1.0, -0.5, 0.0, 1.0, 0.0, ContactType::ss, lead, contact_key(p, bottom, 9));
  set_force(c, 0, 0.25 * F, 0.0);
  set_force(c, 1, 0.75 * F, 0.0);  // the resultant, not its split, is physical
  lead = c.add(p, top, -1.0, 0.5, 0.0, -1.0, 0.0, ContactType::ss, 2, contact_key(p, top, 8));
  c.add(p, top, 1.0, 0.5, 0.0, -1.0, 0.0, ContactType::ss, lead, contact_key(p, top, 9));
  set_force(c, 2, 0.25 * F, 0.0);  // the same split on top: no net torque
  set_force(c, 3, 0.75 * F, 0.0);
  const PackingAnalysis r = analyze_packing(b, c, h, box);
  const double V = 4.0, d = 1.0;  // d: distance between the two contact lines
  CHECK(r.stress.tensor(1, 1) == Approx(F * d / V));
  CHECK(std::abs(r.stress.tensor(0, 0)) < 1e-12);
  CHECK(std::abs(r.stress.tensor(0, 1)) < 1e-12);
  CHECK(r.stress.s1 == Approx(F * d / V));
  CHECK(r.stress.theta_sigma == Approx(pi / 2));
  CHECK(r.types[int(ContactType::ss)].stress(1, 1) == Approx(F * d / V));
  CHECK(r.solid_fraction == Approx((pi * 0.25 + 2.0 * 0.5 * 2.0) / V));
  // Held by the walls: two contacts (an ss pair once), not floating; no particle pair.
  CHECK(r.grouped_contacts == 2);
  CHECK(r.connectivity.floating == 0);
  CHECK(r.connectivity.wall_contacts == 2);
  CHECK(r.connectivity.z == Approx(2.0));
  CHECK(r.statistics_contacts == 0);
  // Lying along x across the vertical major stress: a_p = 2 cos(2 (0 - pi/2)) = -2.
  CHECK(r.orientations.particles == 1);
  CHECK(r.orientations.a_p == Approx(-2.0));
}

TEST_CASE("2x2 grid of disks in a box: p and q by hand", "[analysis]") {
  Bodies b;
  const double R = 0.5, t = 0.1;
  const int left = b.add_wall(-1.0 - t / 2, -1.0, -1.0 - t / 2, 1.0, t);
  const int right = b.add_wall(1.0 + t / 2, -1.0, 1.0 + t / 2, 1.0, t);
  const int floor = b.add_wall(-1.0, -1.0 - t / 2, 1.0, -1.0 - t / 2, t);
  const int roof = b.add_wall(-1.0, 1.0 + t / 2, 1.0, 1.0 + t / 2, t);
  const int bl = b.add_disk(-R, -R, R, 1.0), br = b.add_disk(R, -R, R, 1.0);
  const int tl = b.add_disk(-R, R, R, 1.0), tr = b.add_disk(R, R, R, 1.0);
  const double f_h = 1.0, f_v = 3.0;  // horizontal and vertical contact forces
  Contacts c;
  auto contact = [&](int i, int j, double px, double py, double nx, double ny, double f) {
    const int a = c.add(i, j, px, py, nx, ny, 0.0, ContactType::cc, c.size(), contact_key(i, j, 0));
    set_force(c, a, f, 0.0);
  };
  // Particle pairs, with both orientations of (i, j).
  contact(tr, tl, 0.0, R, 1.0, 0.0, f_h);
  contact(bl, br, 0.0, -R, -1.0, 0.0, f_h);
  contact(tl, bl, -R, 0.0, 0.0, 1.0, f_v);
  contact(br, tr, R, 0.0, 0.0, -1.0, f_v);
  // Walls push each disk back: n from the wall into the disk.
  for (int d : {bl, tl}) contact(d, left, -1.0, b.y[d], 1.0, 0.0, f_h);
  for (int d : {br, tr}) contact(d, right, 1.0, b.y[d], -1.0, 0.0, f_h);
  for (int d : {bl, br}) contact(d, floor, b.x[d], -1.0, 0.0, 1.0, f_v);
  for (int d : {tl, tr}) contact(d, roof, b.x[d], 1.0, 0.0, -1.0, f_v);
  const PackingAnalysis r = analyze_packing(b, c, h, box_inner_faces(b));
  // sigma_xx = f_h / (2R) (force 2 f_h on a side of height 4R), sigma_yy = f_v / (2R).
  CHECK(r.stress.tensor(0, 0) == Approx(1.0));
  CHECK(r.stress.tensor(1, 1) == Approx(3.0));
  CHECK(std::abs(r.stress.tensor(0, 1)) < 1e-12);
  CHECK(r.stress.p == Approx(2.0));
  CHECK(r.stress.q == Approx(1.0));
  CHECK(r.stress.s1 == Approx(3.0));
  CHECK(r.stress.s2 == Approx(1.0));
  CHECK(r.stress.theta_sigma == Approx(pi / 2));
  CHECK(r.solid_fraction == Approx(pi / 4));
  // Connectivity: each disk has two neighbours and two walls.
  CHECK(r.connectivity.z == Approx(4.0));
  CHECK(r.connectivity.particle_contacts == 4);
  CHECK(r.connectivity.wall_contacts == 8);
  CHECK(r.statistics_contacts == 4);
  // Fabric isotropic, normal forces 1 and 3 (<f> = 2): a_fn = 2 (6 - 2)/8 = 1; q/p = 1/2.
  CHECK(std::abs(r.contact_frame.a_c) < 1e-12);
  CHECK(r.contact_frame.a_fn == Approx(1.0));
  CHECK(r.contact_frame.half_sum() == Approx(r.q_over_p));
  // Weak network: the two horizontal contacts (f = 1 < 2), sigma_weak = diag(0.5, 0).
  CHECK(r.networks.weak_fraction == Approx(0.5));
  CHECK(r.networks.p_weak_over_p == Approx(0.125));
  CHECK(r.networks.q_weak_over_p == Approx(-0.125));
  CHECK(r.networks.p_strong_over_p == Approx(0.375));
  CHECK(r.networks.q_strong_over_p == Approx(0.375));
  CHECK(r.forces.mean_normal == Approx(2.0));
  std::vector<double> normal = r.forces.normal;
  std::sort(normal.begin(), normal.end());
  CHECK(normal == std::vector<double>{0.5, 0.5, 1.5, 1.5});
}

TEST_CASE("connectivity with the cascade: floating particles removed iteratively, ss pair once", "[analysis]") {
  Bodies b;
  // Particles 0..6, wall 7.
  const double xs[7] = {0.0, 1.0, 0.5, -1.0, 1.5, 2.5, -2.0};
  const double ys[7] = {0.0, 0.0, 0.9, 0.0, 1.8, 1.8, 0.0};
  for (int k = 0; k < 7; ++k) b.add_disk(xs[k], ys[k], 0.5, 1.0);
  const int wall = b.add_wall(0.0, 3.0, 3.0, 3.0, 0.1);
  Contacts c;
  auto contact = [&](int i, int j, ContactType type, double f) {
    const double dx = b.x[i] - b.x[j], dy = b.y[i] - b.y[j], d = std::hypot(dx, dy);
    const int a = c.add(i, j, b.x[j] + 0.5 * dx, b.y[j] + 0.5 * dy, dx / d, dy / d, 0.0, type, c.size(),
                        contact_key(i, j, 0));
    set_force(c, a, f, 0.0);
    return a;
  };
  contact(1, 0, ContactType::cc, 1.0);
  const int lead = contact(2, 1, ContactType::ss, 0.5);  // 1-2: a side-side pair of points
  const int second = c.add(2, 1, 0.8, 0.4, c.nx[lead], c.ny[lead], 0.0, ContactType::ss, lead, contact_key(2, 1, 9));
  set_force(c, second, 0.5, 0.0);
  contact(2, 0, ContactType::cc, 1.0);
  contact(0, 3, ContactType::cs, 1.0);
  contact(3, 6, ContactType::cc, 1.0);  // 6 hangs on 3 only: 6 floats, then 3 does
  contact(4, 2, ContactType::cs, 1.0);
  const int on_wall = c.add(4, wall, 1.5, 2.3, 0.0, -1.0, 0.0, ContactType::cs, c.size(), contact_key(4, wall, 4));
  set_force(c, on_wall, 1.0, 0.0);
  contact(5, 4, ContactType::cc, 0.0);  // not force-bearing: 5 has no contact
  AnalysisOptions cascade;
  cascade.floating_removal = FloatingRemoval::cascade;
  const PackingAnalysis r = analyze_packing(b, c, h, BoxGeometry{-3.0, 3.0, -1.0, 3.0}, cascade);

  CHECK(r.grouped_contacts == 8);
  CHECK(r.force_bearing_contacts == 7);
  const Connectivity& k = r.connectivity;
  CHECK(k.particles == 7);
  CHECK(k.floating == 3);
  CHECK(k.floating_fraction == Approx(3.0 / 7.0));
  CHECK(k.is_floating == std::vector<unsigned char>{0, 0, 0, 1, 0, 1, 1, 0});
  CHECK(k.particle_contacts == 4);  // 0-1, 1-2 (once), 0-2, 2-4
  CHECK(k.wall_contacts == 1);
  // c = 2, 2, 3, 2 for particles 0, 1, 2, 4: z = 9/4 = (2 N_pp + N_pw) / N_p.
  CHECK(k.z == Approx(9.0 / 4.0));
  REQUIRE(k.P_c.size() == 4);
  CHECK(k.P_c[0] == 0.0);
  CHECK(k.P_c[1] == 0.0);
  CHECK(k.P_c[2] == Approx(0.75));
  CHECK(k.P_c[3] == Approx(0.25));
  // Contact types over the statistics contacts (particle pairs): cc 0-1, 0-2; ss 1-2; cs 2-4.
  REQUIRE(r.statistics_contacts == 4);
  CHECK(r.types[int(ContactType::cc)].k == Approx(0.5));
  CHECK(r.types[int(ContactType::cs)].k == Approx(0.25));
  CHECK(r.types[int(ContactType::ss)].k == Approx(0.25));
  // Partial connectivity (walls count): cc 4 ends, ss 2, cs 2 + 1 (wall) over 4 particles.
  CHECK(r.types[int(ContactType::cc)].z == Approx(1.0));
  CHECK(r.types[int(ContactType::ss)].z == Approx(0.5));
  CHECK(r.types[int(ContactType::cs)].z == Approx(0.75));
  CHECK(r.types[int(ContactType::ss)].P_c == std::vector<double>{0.5, 0.5});
}

TEST_CASE("connectivity: the paper's single pass, the cascade, and a relative force threshold give their own answers",
          "[analysis]") {
  // Disks 0..7 and a wall (8). Grouped contacts and normal forces:
  //   A 1-0 1, B 2-1 (ss pair, 0.5 + 0.5), C 2-0 1, D 0-3 1, E 3-6 1, F 4-2 1, G 4-wall 1,
  //   H 5-4 0, I 7-1 1, J 7-2 0.001.
  // Mean f_n = 8.001 / 10, so the 1 % threshold (0.008) drops J, and only J.
  Bodies b;
  const double xs[8] = {0.0, 1.0, 0.5, -1.0, 1.5, 2.5, -2.0, 1.3};
  const double ys[8] = {0.0, 0.0, 0.9, 0.0, 1.8, 1.8, 0.0, 0.9};
  for (int k = 0; k < 8; ++k) b.add_disk(xs[k], ys[k], 0.5, 1.0);
  const int wall = b.add_wall(0.0, 3.0, 3.0, 3.0, 0.1);
  Contacts c;
  auto contact = [&](int i, int j, ContactType type, double f) {
    const double dx = b.x[i] - b.x[j], dy = b.y[i] - b.y[j], d = std::hypot(dx, dy);
    const int a = c.add(i, j, b.x[j] + 0.5 * dx, b.y[j] + 0.5 * dy, dx / d, dy / d, 0.0, type, c.size(),
                        contact_key(i, j, 0));
    set_force(c, a, f, 0.0);
    return a;
  };
  contact(1, 0, ContactType::cc, 1.0);                   // A
  const int lead = contact(2, 1, ContactType::ss, 0.5);  // B
  const int second = c.add(2, 1, 0.8, 0.4, c.nx[lead], c.ny[lead], 0.0, ContactType::ss, lead, contact_key(2, 1, 9));
  set_force(c, second, 0.5, 0.0);
  contact(2, 0, ContactType::cc, 1.0);  // C
  contact(0, 3, ContactType::cs, 1.0);  // D
  contact(3, 6, ContactType::cc, 1.0);  // E: 6 hangs on 3 only
  contact(4, 2, ContactType::cs, 1.0);  // F
  const int on_wall = c.add(4, wall, 1.5, 2.3, 0.0, -1.0, 0.0, ContactType::cs, c.size(), contact_key(4, wall, 4));
  set_force(c, on_wall, 1.0, 0.0);      // G
  contact(5, 4, ContactType::cc, 0.0);  // H: not force-bearing
  contact(7, 1, ContactType::cc, 1.0);  // I
  contact(7, 2, ContactType::cc, 1e-3); // J: force-bearing, but below 1 % of the mean
  const BoxGeometry box{-3.0, 3.0, -1.0, 3.0};
  const PackingAnalysis r = analyze_packing(b, c, h, box);
  const ConnectivityDefinitions& d = r.definitions;

  // The paper's (single pass, f_n > 0): c = 3, 3, 4, 2, 2, 0, 1, 2 for particles 0..7;
  // 5 and 6 float; 3 keeps its contact with the floating 6.
  CHECK(d.paper.is_floating == std::vector<unsigned char>{0, 0, 0, 0, 0, 1, 1, 0, 0});
  CHECK(d.paper.floating_fraction == Approx(2.0 / 8.0));
  CHECK(d.paper.z == Approx(16.0 / 6.0));
  CHECK_THAT(d.paper.P_c, Catch::Matchers::Approx(std::vector<double>{0.0, 0.0, 3.0 / 6.0, 2.0 / 6.0, 1.0 / 6.0}));
  // Cascade, f_n > 0: 6 floats, then 3 (one contact left); 0 keeps 2.
  CHECK(d.cascade.is_floating == std::vector<unsigned char>{0, 0, 0, 1, 0, 1, 1, 0, 0});
  CHECK(d.cascade.floating_fraction == Approx(3.0 / 8.0));
  CHECK(d.cascade.z == Approx(13.0 / 5.0));
  CHECK_THAT(d.cascade.P_c, Catch::Matchers::Approx(std::vector<double>{0.0, 0.0, 3.0 / 5.0, 1.0 / 5.0, 1.0 / 5.0}));
  // Single pass, 1 % threshold: J does not bear, so 7 floats too (one contact).
  CHECK(d.paper_threshold.is_floating == std::vector<unsigned char>{0, 0, 0, 0, 0, 1, 1, 1, 0});
  CHECK(d.paper_threshold.floating_fraction == Approx(3.0 / 8.0));
  CHECK(d.paper_threshold.z == Approx(13.0 / 5.0));
  CHECK_THAT(d.paper_threshold.P_c, Catch::Matchers::Approx(std::vector<double>{0.0, 0.0, 2.0 / 5.0, 3.0 / 5.0}));
  // Cascade, 1 % threshold: 6, 3, 7 float, and 1 and 0 fall to two contacts each.
  CHECK(d.cascade_threshold.is_floating == std::vector<unsigned char>{0, 0, 0, 1, 0, 1, 1, 1, 0});
  CHECK(d.cascade_threshold.floating_fraction == Approx(4.0 / 8.0));
  CHECK(d.cascade_threshold.z == Approx(9.0 / 4.0));
  CHECK_THAT(d.cascade_threshold.P_c, Catch::Matchers::Approx(std::vector<double>{0.0, 0.0, 3.0 / 4.0, 1.0 / 4.0}));

  // The headline is the paper's definition by default.
  const Connectivity& k = r.connectivity;
  CHECK(k.z == d.paper.z);
  CHECK(k.floating == 2);
  CHECK(k.is_floating == d.paper.is_floating);
  // Its network: the force-bearing contacts with no floating end (not E, not H).
  CHECK(r.force_bearing_contacts == 9);
  CHECK(k.particle_contacts == 7);  // A, B, C, D, F, I, J
  CHECK(k.wall_contacts == 1);
  CHECK(r.statistics_contacts == 7);
  // z_gamma over the contacts z counts (E for 3): cc A, C, I, J, E -> 9 ends; ss B 2; cs D, F, G 5.
  CHECK(r.types[int(ContactType::cc)].z == Approx(9.0 / 6.0));
  CHECK(r.types[int(ContactType::ss)].z == Approx(2.0 / 6.0));
  CHECK(r.types[int(ContactType::cs)].z == Approx(5.0 / 6.0));
  CHECK(r.types[0].z + r.types[1].z + r.types[2].z == Approx(k.z));

  // Options choose the headline: the cascade with the threshold reproduces that definition.
  AnalysisOptions o;
  o.floating_removal = FloatingRemoval::cascade;
  o.force_bearing_threshold = o.relative_force_threshold;
  const PackingAnalysis rc = analyze_packing(b, c, h, box, o);
  CHECK(rc.connectivity.z == d.cascade_threshold.z);
  CHECK(rc.connectivity.is_floating == d.cascade_threshold.is_floating);
  CHECK(rc.connectivity.z == Approx((2.0 * rc.connectivity.particle_contacts + rc.connectivity.wall_contacts) / 4.0));
}

TEST_CASE("sliding contacts: |f_t| >= mu f_n (1 - 1e-6)", "[analysis]") {
  Bodies b;
  Contacts c;
  add_dimer(b, c, 0.0, 1.0, 0.0, 1.0, 0.5);         // at the cone
  add_dimer(b, c, 0.5, 1.0, 0.0, 2.0, -0.9999999);  // within the tolerance
  add_dimer(b, c, 1.0, 1.0, 0.0, 1.0, 0.49);        // inside the cone
  add_dimer(b, c, 2.0, 1.0, 0.0, 1.0, 0.0);
  const PackingAnalysis r = analyze_packing(b, c, h, unit_box, dimer_options());
  CHECK(r.sliding_fraction == Approx(0.5));
}

TEST_CASE("harmonic contact set: q/p ~ (1/2) sum of anisotropies in both frames - partial quantities add up",
          "[analysis]") {
  // Eq. (P_theta) with theta_sigma = pi/2 (vertical compression), phi = theta - pi/2:
  // P ~ 1 + a_c cos 2 phi, l_n = 1 + a_ln cos 2 phi, l_t = -a_lt sin 2 phi,
  // f_n = 1 + a_fn cos 2 phi, f_t = -a_ft sin 2 phi (t = n rotated by +pi/2).
  const double a_c = 0.3, a_ln = -0.1, a_lt = -0.15, a_fn = 0.25, a_ft = 0.1;
  const int n = 6000;
  Bodies b;
  Contacts c;
  const ContactType types[3] = {ContactType::cc, ContactType::cs, ContactType::ss};
  const std::vector<double> angles = harmonic_quantiles(n, a_c, pi / 2);
  for (int k = 0; k < n; ++k) {
    const double phi = angles[k] - pi / 2;
    add_dimer(b, c, angles[k], 1.0 + a_ln * std::cos(2 * phi), -a_lt * std::sin(2 * phi),
              1.0 + a_fn * std::cos(2 * phi), -a_ft * std::sin(2 * phi), types[k % 3]);
  }
  const PackingAnalysis r = analyze_packing(b, c, h, unit_box, dimer_options());
  REQUIRE(r.statistics_contacts == n);
  CHECK(r.stress.theta_sigma == Approx(pi / 2).margin(1e-6));
  CHECK(r.contact_frame.a_c == Approx(a_c).margin(1e-3));
  // The other anisotropies come back up to second-order cross terms (e.g. a_fn ~
  // (a_fn + a_c)/(1 + a_fn a_c / 2) - a_c).
  CHECK(r.contact_frame.a_ln == Approx(a_ln).margin(0.03));
  CHECK(r.contact_frame.a_lt == Approx(a_lt).margin(0.03));
  CHECK(r.contact_frame.a_fn == Approx(a_fn).margin(0.03));
  CHECK(r.contact_frame.a_ft == Approx(a_ft).margin(0.03));
  CHECK(r.branch_frame.a_lt == 0.0);
  INFO("q/p " << r.q_over_p << " contact-frame half sum " << r.contact_frame.half_sum() << " branch-frame half sum "
              << r.branch_frame.half_sum());
  CHECK(r.contact_frame.half_sum() == Approx(r.q_over_p).epsilon(0.10));
  CHECK(r.branch_frame.half_sum() == Approx(r.q_over_p).epsilon(0.10));
  // The angular histograms follow 1 + a_c cos 2 phi: more contacts near vertical.
  const int bins = static_cast<int>(r.contact_orientations.size());
  CHECK(r.contact_orientations[bins / 2] > r.contact_orientations[0]);

  // Additive decomposition over cc, cs, ss (eqs. sigmacc_cs_ff, Chi_tensors_cs_cc_ff).
  Eigen::Matrix2d stress_sum = Eigen::Matrix2d::Zero();
  double k_sum = 0, q_sum = 0, p_sum = 0;
  FrameAnisotropies contact_sum, branch_sum;
  for (const ContactTypeStatistics& t : r.types) {
    stress_sum += t.stress;
    k_sum += t.k;
    q_sum += t.q_over_p;
    p_sum += t.p_over_p;
    CHECK(t.k == Approx(1.0 / 3.0));
    contact_sum.a_c += t.contact_frame.a_c;
    contact_sum.a_ln += t.contact_frame.a_ln;
    contact_sum.a_lt += t.contact_frame.a_lt;
    contact_sum.a_fn += t.contact_frame.a_fn;
    contact_sum.a_ft += t.contact_frame.a_ft;
    branch_sum.a_c += t.branch_frame.a_c;
    branch_sum.a_fn += t.branch_frame.a_fn;
    branch_sum.a_ft += t.branch_frame.a_ft;
  }
  CHECK((stress_sum - r.stress.tensor).norm() < 1e-12 * r.stress.tensor.norm());
  CHECK(k_sum == Approx(1.0));
  CHECK(p_sum == Approx(1.0));
  CHECK(q_sum == Approx(r.q_over_p));
  CHECK(contact_sum.a_c == Approx(r.contact_frame.a_c));
  CHECK(contact_sum.a_ln == Approx(r.contact_frame.a_ln));
  CHECK(contact_sum.a_lt == Approx(r.contact_frame.a_lt));
  CHECK(contact_sum.a_fn == Approx(r.contact_frame.a_fn));
  CHECK(contact_sum.a_ft == Approx(r.contact_frame.a_ft));
  CHECK(branch_sum.a_c == Approx(r.branch_frame.a_c));
  CHECK(branch_sum.a_fn == Approx(r.branch_frame.a_fn));
  CHECK(branch_sum.a_ft == Approx(r.branch_frame.a_ft));
  // Weak and strong networks share the whole stress here (no walls).
  CHECK(r.networks.p_weak_over_p + r.networks.p_strong_over_p == Approx(1.0));
  CHECK(r.networks.q_weak_over_p + r.networks.q_strong_over_p == Approx(r.q_over_p));
}

TEST_CASE("particle orientations: harmonic fit a_p and theta_p", "[analysis]") {
  Bodies b;
  const double a = -0.35;
  for (double angle : harmonic_quantiles(3000, a, pi / 2)) b.add_rcr(0.0, 0.0, angle, 0.3, 0.4, 1.0);
  b.add_disk(0.0, 0.0, 0.5, 1.0);  // no orientation: left out
  const OrientationStatistics o = particle_orientations(b, pi / 2, 18);
  CHECK(o.particles == 3000);
  CHECK(o.a_p == Approx(a).margin(1e-3));
  CHECK(o.magnitude == Approx(-a).margin(1e-3));
  CHECK(std::min(o.theta_p, pi - o.theta_p) < 1e-3);  // privileged direction horizontal
  double total = 0.0;
  for (double p : o.histogram) total += p;
  CHECK(total == Approx(1.0));
  CHECK(o.histogram[0] > o.histogram[9]);  // more near 0 than near pi/2
}

TEST_CASE("force pdf: exponents of a known law come back", "[analysis]") {
  // Density w_b (beta + 1) f^beta on [0, 1) and w_a alpha exp(-alpha (f - 1)) on [1, inf),
  // with w_b = (beta + 2)/(beta + 2 + alpha) so that the mean is exactly 1.
  auto sample = [](double alpha, double beta, int count, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> U(0.0, 1.0);
    std::exponential_distribution<double> E(alpha);
    const double w_below = (beta + 2.0) / (beta + 2.0 + alpha);
    std::vector<double> f(count);
    double mean = 0.0;
    for (double& x : f) {
      x = U(rng) < w_below ? std::pow(U(rng), 1.0 / (beta + 1.0)) : 1.0 + E(rng);
      mean += x / count;
    }
    for (double& x : f) x /= mean;
    return f;
  };
  SECTION("alpha 1.5, beta 0.3") {
    const PdfFit fit = fit_force_pdf(sample(1.5, 0.3, 100000, 11));
    INFO("alpha " << fit.exponential_rate << " beta " << fit.power_exponent);
    CHECK(fit.exponential_rate == Approx(1.5).epsilon(0.03));
    CHECK(fit.power_exponent == Approx(0.3).epsilon(0.05));
    CHECK(fit.bins_below >= 15);
    CHECK(fit.bins_above >= 15);
    // Prefactors: w_b (beta + 1) and w_a alpha at f = 1.
    CHECK(fit.density_below == Approx(2.3 / 3.8 * 1.3).epsilon(0.03));
    CHECK(fit.density_above == Approx(1.5 / 3.8 * 1.5).epsilon(0.03));
  }
  SECTION("alpha 0.88, beta -0.49 (the paper's f_n' at eta = 0.7)") {
    const PdfFit fit = fit_force_pdf(sample(0.88, -0.49, 100000, 12));
    INFO("alpha " << fit.exponential_rate << " beta " << fit.power_exponent);
    CHECK(fit.exponential_rate == Approx(0.88).epsilon(0.03));
    CHECK(fit.power_exponent == Approx(-0.49).epsilon(0.03));
  }
}

TEST_CASE("strains, dilatancy and the residual window", "[analysis]") {
  const BoxGeometry box0{0.0, 1.0, 0.0, 2.0};
  const BoxGeometry box{0.0, 1.1, 0.1, 1.9};
  const Strains s = strains(box, box0);
  CHECK(s.eps_1 == Approx(-std::log(0.9)));
  CHECK(s.eps_2 == Approx(-std::log(1.1)));
  CHECK(s.eps_q == Approx(std::log(1.1 / 0.9)));
  CHECK(s.eps_p == Approx(-std::log(1.1 * 1.8 / 2.0)));  // -ln(V / V0)

  // Dilating at sin psi = 0.3 until eps_q = 0.3, then isochoric.
  std::vector<double> eps_q, eps_p, q_over_p;
  for (int k = 0; k <= 100; ++k) {
    const double e = 0.005 * k + 0.0025;
    eps_q.push_back(e);
    eps_p.push_back(e < 0.3 ? 0.01 - 0.3 * e : 0.01 - 0.09);
    q_over_p.push_back(e < 0.1 ? 6.0 * e : 0.4 + 0.2 * std::exp(-(e - 0.1) / 0.03));
  }
  CHECK(dilatancy_sin_psi(eps_q, eps_p, 0.0, 0.25) == Approx(0.3));
  CHECK(dilatancy_sin_psi(eps_q, eps_p, 0.35, 0.5) == Approx(0.0).margin(1e-12));
  CHECK(std::isnan(dilatancy_sin_psi(eps_q, eps_p, 0.6, 0.7)));
  const std::vector<double> series = dilatancy_sin_psi_series(eps_q, eps_p, 0.05);
  CHECK(series[20] == Approx(0.3));
  CHECK(series[90] == Approx(0.0).margin(1e-12));

  // Peak at eps_q = 0.0975, last eps_q 0.5025: the last half after the peak is eps_q >= 0.3.
  const std::vector<int> after_peak = residual_window(eps_q, q_over_p);
  REQUIRE(!after_peak.empty());
  CHECK(after_peak.front() == 60);
  CHECK(after_peak.back() == 100);
  ResidualWindowOptions threshold;
  threshold.rule = ResidualRule::eps_q_at_least;
  threshold.eps_q_min = 0.2;
  CHECK(residual_window(eps_q, q_over_p, threshold).front() == 40);
  const SeriesStatistics residual = series_statistics(q_over_p, after_peak);
  CHECK(residual.samples == 41);
  CHECK(residual.mean == Approx(0.4).margin(1e-3));

  const SeriesStatistics known = series_statistics({1.0, 2.0, 3.0, 4.0, 100.0}, {0, 1, 2, 3});
  CHECK(known.mean == Approx(2.5));
  CHECK(known.std_dev == Approx(std::sqrt(1.25)));
}

TEST_CASE("analysis input errors", "[analysis]") {
  Bodies b;
  Contacts c;
  add_dimer(b, c, 0.0, 1.0, 0.0, 1.0, 0.0);
  CHECK_THROWS_AS(analyze_packing(b, c, 0.0, unit_box), std::invalid_argument);
  CHECK_THROWS_AS(analyze_packing(b, c, h, BoxGeometry{0.0, 0.0, 0.0, 1.0}), std::invalid_argument);
  c.add(1, 0, 0.5, 0.0, 1.0, 0.0, 0.0, ContactType::ss, 5, contact_key(1, 0, 9));  // group out of range
  CHECK_THROWS_AS(analyze_packing(b, c, h, unit_box), std::invalid_argument);
  Bodies three_walls;
  three_walls.add_wall(0, 0, 1, 0, 0.1);
  three_walls.add_wall(0, 1, 1, 1, 0.1);
  three_walls.add_wall(0, 0, 0, 1, 0.1);
  CHECK_THROWS_AS(box_inner_faces(three_walls), std::invalid_argument);
}
