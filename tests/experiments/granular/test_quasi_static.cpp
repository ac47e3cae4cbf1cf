// The quasi-static check (experiments/granular/quasi_static.hpp): a hand-built balanced box by
// hand, a packing settled by the engine, and injected imbalances that must be caught.
#include <catch2/catch.hpp>

#include "contact/snapshot.hpp"
#include "experiments/granular/analysis.hpp"
#include "experiments/granular/biaxial.hpp"
#include "experiments/granular/config.hpp"
#include "experiments/granular/quasi_static.hpp"
#include "support.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

using namespace nscd;
using namespace nscd::test;

namespace {

constexpr double h = 2e-4;  // time step: impulses are force * h

// The 2x2 grid of disks of radius 1/2 in the box [-1, 1]^2 (walls built in the order
// left, right, bottom, top, so box_walls must find them by geometry): each disk pushes
// its side walls with f_h and its floor or roof with f_v, the disks push each other with
// the same forces. Static equilibrium: sigma_xx = f_h / (2R) = 1, sigma_yy = 3.
struct BalancedBox {
  Bodies bodies;
  Contacts contacts;
  int left_contact = -1;  // one contact of the left wall
  BalancedBox() {
    const double R = 0.5, t = 0.1, f_h = 1.0, f_v = 3.0;
    const int left = bodies.add_wall(-1.0 - t / 2, -1.0, -1.0 - t / 2, 1.0, t);
    const int right = bodies.add_wall(1.0 + t / 2, -1.0, 1.0 + t / 2, 1.0, t);
    const int floor = bodies.add_wall(-1.0, -1.0 - t / 2, 1.0, -1.0 - t / 2, t);
    const int roof = bodies.add_wall(-1.0, 1.0 + t / 2, 1.0, 1.0 + t / 2, t);
    const int bl = bodies.add_disk(-R, -R, R, 1.0), br = bodies.add_disk(R, -R, R, 1.0);
    const int tl = bodies.add_disk(-R, R, R, 1.0), tr = bodies.add_disk(R, R, R, 1.0);
    auto contact = [&](int i, int j, double px, double py, double nx, double ny, double f) {
      const int a = contacts.add(i, j, px, py, nx, ny, 0.0, ContactType::cc, contacts.size(), contact_key(i, j, 0));
      contacts.rn[a] = f * h;
      return a;
    };
    contact(tr, tl, 0.0, R, 1.0, 0.0, f_h);
    contact(bl, br, 0.0, -R, -1.0, 0.0, f_h);
    contact(tl, bl, -R, 0.0, 0.0, 1.0, f_v);
    contact(br, tr, R, 0.0, 0.0, -1.0, f_v);
    left_contact = contact(bl, left, -1.0, -R, 1.0, 0.0, f_h);
    contact(left, tl, -1.0, R, -1.0, 0.0, f_h);  // wall as body i: n from the disk to the wall
    for (int d : {br, tr}) contact(d, right, 1.0, bodies.y[d], -1.0, 0.0, f_h);
    for (int d : {bl, br}) contact(d, floor, bodies.x[d], -1.0, 0.0, 1.0, f_v);
    for (int d : {tl, tr}) contact(d, roof, bodies.x[d], 1.0, 0.0, -1.0, f_v);
  }
  QuasiStaticSample sample(double sigma0 = 1.0) const {
    const PackingAnalysis a = analyze_packing(bodies, contacts, h, box_inner_faces(bodies));
    return quasi_static_sample(bodies, contacts, h, a.stress, sigma0);
  }
};

// The driver's compacted packing of 100 RCRs (eta 0.3, the quick preset; isotropic
// compaction with friction 0), ready for the shear: its snapshot's path in `tmp`.
std::string compacted_packing(TempDir& tmp) {
  const std::string out = tmp.file("packing");
  const auto r = run_command(nscd_binary() +
                             " biaxial --preset quick --eta 0.3 --set particles=100,eps_q_max=0 --quiet --no-plots --out " +
                             out);
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  return out + "/snapshots/compacted.h5";
}

}  // namespace

TEST_CASE("quasi-static check: wall loads of a hand-built balanced box by hand", "[quasi_static]") {
  BalancedBox box;
  const BoxWalls walls = box_walls(box.bodies);
  CHECK(walls.left == 0);
  CHECK(walls.right == 1);
  CHECK(walls.bottom == 2);
  CHECK(walls.top == 3);
  const WallLoads loads = wall_loads(box.contacts, h, walls);
  CHECK(loads.left == Approx(2.0));
  CHECK(loads.right == Approx(2.0));
  CHECK(loads.bottom == Approx(6.0));
  CHECK(loads.top == Approx(6.0));
  const QuasiStaticSample s = box.sample();
  for (double ratio : s.wall_ratio) CHECK(ratio == Approx(1.0));
  CHECK(s.sigma_xx_over_sigma0 == Approx(1.0));
  CHECK(s.sigma_xx_over_wall == Approx(1.0));
  CHECK(s.sigma_yy_over_wall == Approx(1.0));
  CHECK(s.kinetic_over_pV == 0.0);  // at rest
  const QuasiStaticVerdict v = judge_quasi_static({s, s, s});
  CHECK(v.passed());
  CHECK(v.describe() == "passed");
  CHECK(v.worst_wall_mean_deviation == Approx(0.0).margin(1e-12));
  CHECK(v.worst_wall_std == Approx(0.0).margin(1e-12));

  // sigma0 = 1.04 (loads 4 % short of nominal on the side walls): still within 5 %, but
  // sigma_xx is 3.8 % off sigma0.
  const QuasiStaticVerdict off = judge_quasi_static({box.sample(1.04)});
  CHECK(off.walls_mean_ok);
  CHECK(off.walls[0].mean == Approx(1.0 / 1.04));
  CHECK(!off.sigma_xx_ok);
  CHECK(!off.passed());
  CHECK_THAT(off.describe(), Catch::Matchers::Contains("Love-Weber sigma_xx 0.962 sigma0"));
}

TEST_CASE("quasi-static check: an injected wall imbalance is caught", "[quasi_static]") {
  BalancedBox box;
  box.contacts.rn[box.left_contact] *= 1.5;  // the left wall carries 2.5 instead of 2
  const QuasiStaticSample s = box.sample();
  CHECK(s.wall_ratio[0] == Approx(1.25));
  CHECK(s.wall_ratio[2] == Approx(1.0));
  // Out of equilibrium, Love-Weber no longer equals the wall stress: the extra 0.5 N adds
  // 0.5 x 0.5 m (its arm from the disk's centre) to sigma_xx V = 4, so sigma_xx = 1.0625,
  // against (2.5 + 2) / (2 h) = 1.125 from the walls.
  CHECK(s.sigma_xx_over_sigma0 == Approx(1.0625));
  CHECK(s.sigma_xx_over_wall == Approx(1.0625 / 1.125));
  const QuasiStaticVerdict v = judge_quasi_static({s});
  CHECK(!v.walls_mean_ok);
  CHECK(v.walls_std_ok);
  CHECK(!v.sigma_xx_ok);
  CHECK(v.worst_wall_mean_deviation == Approx(0.25));
  CHECK_THAT(v.describe(), Catch::Matchers::Contains("left wall mean 1.250 of nominal"));
  CHECK_THAT(v.describe(), !Catch::Matchers::Contains("right wall"));

  // A top/bottom imbalance: the floor carries 1.2 of the roof's load.
  BalancedBox vertical;
  for (int a = 0; a < vertical.contacts.size(); ++a)
    if (vertical.contacts.body_j[a] == 2) vertical.contacts.rn[a] *= 1.2;
  const QuasiStaticSample t = vertical.sample();
  CHECK(t.wall_ratio[1] == Approx(1.2 / 1.1));
  CHECK(t.wall_ratio[3] == Approx(1.0 / 1.1));
  CHECK(!judge_quasi_static({t}).walls_mean_ok);
}

TEST_CASE("quasi-static check over a series: oscillating walls fail on the std, not on the mean", "[quasi_static]") {
  BalancedBox box;
  const QuasiStaticSample balanced = box.sample();
  std::vector<QuasiStaticSample> samples;
  for (int k = 0; k < 10; ++k) {
    QuasiStaticSample s = balanced;
    s.wall_ratio[0] = k % 2 ? 1.15 : 0.85;  // mean 1, std 0.15
    samples.push_back(s);
  }
  const QuasiStaticVerdict v = judge_quasi_static(samples);
  CHECK(v.walls_mean_ok);
  CHECK(!v.walls_std_ok);
  CHECK(v.sigma_xx_ok);
  CHECK(v.walls[0].std_dev == Approx(0.15));
  CHECK(v.worst_wall_std == Approx(0.15));
  CHECK_THAT(v.describe(), Catch::Matchers::Contains("left wall std 0.150 (bound 0.10)"));
  // No sample, or a NaN: every criterion that reads it fails.
  CHECK(!judge_quasi_static({}).walls_mean_ok);
  CHECK(!judge_quasi_static({}).passed());
  QuasiStaticSample empty = balanced;
  empty.wall_ratio[3] = std::nan("");
  CHECK(!judge_quasi_static({balanced, empty}).walls_mean_ok);
  CHECK(std::isnan(judge_quasi_static({balanced, empty}).worst_wall_mean_deviation));
}

TEST_CASE("quasi-static check: a packing settled by the engine balances within the target", "[quasi_static]") {
  // The compacted packing of the driver (isotropic compaction, friction 0), then held as
  // the compaction holds it (right and top walls pushed by sigma0 times their length, left
  // and bottom fixed) for 100 more steps, each one a sample of the check.
  TempDir tmp;
  Snapshot snap = read_snapshot(compacted_packing(tmp));
  REQUIRE(snap.metadata.at("compaction_converged") == "1");
  Simulation& sim = snap.simulation;
  const double sigma0 = 1e3;  // the quick preset's
  StepOptions o = sim.options();
  o.friction.set(0, 0, 0.0);  // as in the compaction
  sim.set_options(o);
  const BoxWalls walls = box_walls(sim.bodies());
  sim.bodies().control[walls.top][1] = DofControl::free;
  std::vector<QuasiStaticSample> samples;
  for (int k = 0; k < 100; ++k) {
    Bodies& b = sim.bodies();
    const BoxGeometry box = box_inner_faces(b);
    b.dof_value[walls.right][0] = -sigma0 * box.height();
    b.dof_value[walls.top][1] = -sigma0 * box.width();
    sim.step();
    const PackingAnalysis a = analyze_packing(sim.bodies(), sim.contacts(), o.time_step, box_inner_faces(sim.bodies()));
    samples.push_back(quasi_static_sample(sim.bodies(), sim.contacts(), o.time_step, a.stress, sigma0));
  }
  const QuasiStaticVerdict v = judge_quasi_static(samples);
  for (int w = 0; w < 4; ++w) {
    INFO(kWallNames[w] << " wall: " << v.walls[w].mean << " +- " << v.walls[w].std_dev);
    CHECK(std::abs(v.walls[w].mean - 1.0) <= 0.05);
    CHECK(v.walls[w].std_dev <= 0.10);
  }
  INFO("sigma_xx / sigma0 " << v.sigma_xx_over_sigma0.mean << " +- " << v.sigma_xx_over_sigma0.std_dev);
  CHECK(v.sigma_xx_ok);
  CHECK(v.kinetic_over_pV_max < 1e-3);
  CHECK(v.passed());

  // The same last state with the left wall's contact forces raised by 10 %: caught.
  const Bodies& b = sim.bodies();
  Contacts contacts = sim.contacts();
  for (int c = 0; c < contacts.size(); ++c)
    if (contacts.body_i[c] == walls.left || contacts.body_j[c] == walls.left) contacts.rn[c] *= 1.1;
  const PackingAnalysis altered = analyze_packing(b, contacts, o.time_step, box_inner_faces(b));
  const QuasiStaticSample t = quasi_static_sample(b, contacts, o.time_step, altered.stress, sigma0);
  CHECK(t.wall_ratio[0] == Approx(1.1 * samples.back().wall_ratio[0]));
  std::vector<QuasiStaticSample> injected = samples;
  for (auto& s : injected) s.wall_ratio[0] *= 1.1;
  CHECK(!judge_quasi_static(injected).walls_mean_ok);
  CHECK(!judge_quasi_static(injected).passed());
}

TEST_CASE("quasi-static check: the fixed wall's load is the pushed wall's plus the packing's acceleration", "[quasi_static][biaxial]") {
  // Momentum of the particles along x, step by step in the shear: the top and bottom
  // walls are frictionless, so P_x changes only by the lateral walls' impulses,
  // P_x(n + 1) - P_x(n) = (F_left - F_right) dt (formulation.md §1). What the fixed left
  // wall carries beyond the pushed right wall is the packing's acceleration (docs/results/
  // quasi-static.md), whatever the solver's error in each step.
  TempDir tmp;
  const std::string path = compacted_packing(tmp);
  Snapshot snap = read_snapshot(path);
  Simulation& sim = snap.simulation;
  Config config = biaxial_preset_config("quick");
  // With the right wall's dashpot too: it acts on the wall, not on the particles.
  const double damping_steps = GENERATE(0.0, 5.0);
  CAPTURE(damping_steps);
  BiaxialParameters p = BiaxialParameters::from_config(config);
  p.wall_damping_steps = damping_steps;
  ShearDrive drive = shear_drive(sim, snap.metadata, path);
  const BoxWalls walls = box_walls(sim.bodies());
  const auto momentum_x = [&] {
    const Bodies& b = sim.bodies();
    double px = 0.0;
    for (int k = 0; k < b.size(); ++k)
      if (b.shape[k] != ShapeKind::wall) px += b.mass[k] * b.vx[k];
    return px;
  };
  double worst = 0.0, swing = 0.0;
  for (int k = 0; k < 60; ++k) {
    drive_shear_walls(p, drive, sim);
    const double before = momentum_x();
    sim.step();
    advance_shear_drive(p, drive, sim);
    const WallLoads loads = wall_loads(sim.contacts(), sim.options().time_step, walls);
    const double scale = p.sigma0 * box_inner_faces(sim.bodies()).height() * sim.options().time_step;
    worst = std::max(worst, std::abs(momentum_x() - before - (loads.left - loads.right) * sim.options().time_step) / scale);
    swing = std::max(swing, std::abs(loads.left - loads.right) * sim.options().time_step / scale);
  }
  INFO("largest |F_left - F_right| / (sigma0 h): " << swing);
  CHECK(swing > 1e-3);  // the walls do differ: the check below is not 0 = 0
  CHECK(worst < 1e-9);
}

TEST_CASE("quasi-static check: unconverged solver steps counted per series row and over the shear", "[quasi_static][biaxial]") {
  // max_iterations = 3: most shear steps stop before the tolerance.
  TempDir tmp;
  const std::string out = tmp.file("run");
  const auto r = run_command(nscd_binary() +
                             " biaxial --preset quick --eta 0.3 --set particles=40,eps_q_max=0.01,series_every=5,"
                             "max_iterations=3 --quiet --no-plots --out " + out);
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.output, Catch::Matchers::Contains("quasi-static check of the residual state"));
  // Count them from the step history of the final state.
  const Snapshot compacted = read_snapshot(out + "/snapshots/compacted.h5");
  const Snapshot last = read_snapshot(out + "/checkpoint.h5");
  const long long start = std::stoll(compacted.metadata.at("shear_start_step"));
  const StepHistory& history = last.simulation.history();
  long long unconverged = 0;
  double worst = 0.0;
  for (int k = static_cast<int>(start); k < history.size(); ++k)
    if (history.status[k] != SolverStatus::converged) {
      ++unconverged;
      worst = std::max(worst, history.error[k]);
    }
  REQUIRE(unconverged > 0);
  // The series: per-row counts add up to the running total, which ends at the history's.
  std::ifstream series(out + "/series.csv");
  std::string line;
  std::getline(series, line);
  long long sum = 0, total = 0;
  double worst_row = 0.0;
  while (std::getline(series, line)) {
    std::vector<double> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(std::strtod(cell.c_str(), nullptr));
    REQUIRE(cells.size() == 36);
    // The walls' interval means (left, bottom, right, top): finite, the pushed right wall
    // near its nominal load, top and bottom about their mean.
    for (int w = 32; w < 36; ++w) CHECK(std::isfinite(cells[w]));
    CHECK(cells[33] + cells[35] == Approx(2.0).epsilon(1e-9));
    sum += static_cast<long long>(cells[29]);
    CHECK(static_cast<long long>(cells[30]) == sum);
    total = static_cast<long long>(cells[30]);
    worst_row = std::max(worst_row, cells[31]);
  }
  CHECK(total == unconverged);
  CHECK(worst_row == Approx(worst).epsilon(1e-9));
}

TEST_CASE("quasi-static check: the wall loads' interval mean, by hand", "[quasi_static]") {
  WallLoadSums sums;
  CHECK(std::isnan(sums.ratios()[0]));  // no step yet
  // Two steps: the left wall takes 0 then 3 (sigma0 h = 1 then 2): mean 1.5 over mean 1.5.
  sums.add({0.0, 1.0, 1.0, 3.0}, 1.0);
  sums.add({3.0, 2.0, 2.0, 2.0}, 2.0);
  const auto ratios = sums.ratios();
  CHECK(sums.steps == 2);
  CHECK(ratios[0] == Approx(1.0));        // left: 3 / 3
  CHECK(ratios[1] == Approx(3.0 / 4.0));  // bottom: 3 against the mean of 3 and 5
  CHECK(ratios[2] == Approx(1.0));        // right: 3 / 3
  CHECK(ratios[3] == Approx(5.0 / 4.0));  // top
}
