// `nscd drop` end to end on a tiny pile: the particles settle inside the box, without
// overlaps, at rest, and the walls carry their weight; the initial scene has no
// overlaps; bad options exit 2 with one line naming the option and write nothing; a
// machine without python still gets its simulation.
#include <catch2/catch.hpp>

#include "contact/detection.hpp"
#include "contact/snapshot.hpp"
#include "experiments/granular/drop.hpp"
#include "support.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

using namespace nscd;
using namespace nscd::test;
namespace fs = std::filesystem;

namespace {

constexpr double kGravity = 9.81;
constexpr double kRmin = 1e-3;  // DropParameters::r_min

// 20 particles, 0.4 s of simulated time (2000 steps): they land by 0.1 s and rest from 0.2 s.
std::string tiny_drop(const std::string& out, const std::string& extra) {
  return nscd_binary() + " drop --particles 20 --time 0.4 --snapshot-every 500 --quiet " + extra + " --out " + out;
}

int count_lines(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  int n = 0;
  while (std::getline(in, line))
    if (!line.empty()) ++n;
  return n;
}

struct Box {
  int floor = -1, left = -1, right = -1;
  double x_min = 0, x_max = 0, y_min = 0, y_top = 0;
};

// The scene's walls: particles first, then the floor, the left and the right wall.
Box find_box(const Bodies& b) {
  const int n = b.size();
  REQUIRE(n >= 4);
  for (int k = n - 3; k < n; ++k) REQUIRE(b.shape[k] == ShapeKind::wall);
  Box box;
  box.floor = n - 3;
  box.left = n - 2;
  box.right = n - 1;
  box.x_min = b.x[box.left] + b.radius[box.left];
  box.x_max = b.x[box.right] - b.radius[box.right];
  box.y_min = b.y[box.floor] + b.radius[box.floor];
  box.y_top = b.y[box.left] + b.half_length[box.left];
  return box;
}

// Every particle's extent inside the box, to `tolerance` (m).
void check_inside(const Bodies& b, const Box& box, double tolerance) {
  for (int k = 0; k < box.floor; ++k) {
    INFO("particle " << k);
    REQUIRE(b.shape[k] != ShapeKind::wall);
    const double ex = b.half_length[k] * std::abs(std::cos(b.theta[k])) + b.radius[k];
    const double ey = b.half_length[k] * std::abs(std::sin(b.theta[k])) + b.radius[k];
    CHECK(b.x[k] - ex >= box.x_min - tolerance);
    CHECK(b.x[k] + ex <= box.x_max + tolerance);
    CHECK(b.y[k] - ey >= box.y_min - tolerance);
    CHECK(b.y[k] + ey <= box.y_top);
  }
}

// The largest overlap of the bodies as they are (fresh detection, alert distance 0).
double max_overlap(const Bodies& b) {
  ContactDetector detector;
  Contacts contacts;
  DetectionOptions options;
  options.alert_distance = 0.0;
  detector.detect(b, options, contacts);
  double overlap = 0.0;
  for (double g : contacts.gap) overlap = std::max(overlap, -g);
  return overlap;
}

struct Pile {
  double weight = 0.0;     // N
  double potential = 0.0;  // initial m g y summed (J)
};

Pile pile_of(const Bodies& initial) {
  Pile p;
  for (int k = 0; k < initial.size(); ++k)
    if (initial.shape[k] != ShapeKind::wall) {
      p.weight += initial.mass[k] * kGravity;
      p.potential += initial.mass[k] * kGravity * initial.y[k];
    }
  return p;
}

bool have_matplotlib() {
  return run_command("/usr/bin/python3 -c 'import matplotlib, h5py, numpy'").exit_code == 0;
}

}  // namespace

TEST_CASE("drop: the initial scene has no overlaps and lies inside the box", "[drop]") {
  for (std::uint64_t seed : {1, 2, 3}) {
    for (double eta : {0.0, 0.4, 0.7}) {
      INFO("seed " << seed << " eta " << eta);
      DropParameters p;
      p.particles = 150;
      p.eta = eta;
      p.seed = seed;
      const DropScene scene = build_drop_scene(p);
      REQUIRE(scene.bodies.size() == p.particles + 3);
      CHECK(max_overlap(scene.bodies) == 0.0);
      const Box box = find_box(scene.bodies);
      CHECK(box.x_max == Approx(scene.width));
      check_inside(scene.bodies, box, 0.0);
      // The circles of the particles keep off the walls (the scene leaves 0.1 r_min or more).
      ContactDetector detector;
      Contacts contacts;
      DetectionOptions near;
      near.alert_distance = 0.05 * kRmin;
      detector.detect(scene.bodies, near, contacts);
      CHECK(contacts.size() == 0);
    }
  }
  DropParameters same;
  same.particles = 50;
  CHECK(build_drop_scene(same).bodies.x == build_drop_scene(same).bodies.x);
}

TEST_CASE("drop: a tiny pile settles in the box, without overlaps, and the walls carry its weight", "[drop]") {
  TempDir tmp;
  const bool plots = have_matplotlib();

  // Friction with the walls 0: the floor alone carries the weight.
  {
    const std::string out = tmp.file("frictionless-walls");
    const auto r = run_command(tiny_drop(out, "--wall-mu 0 --no-plot"));
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    CHECK_THAT(r.output, Catch::Matchers::Contains("results in " + out));
    CHECK(count_lines(out + "/series.csv") == 2001);  // header + one row per step
    for (const char* f : {"step_000000.h5", "step_000500.h5", "step_001000.h5", "step_001500.h5", "step_002000.h5"})
      CHECK(fs::exists(fs::path(out) / "snapshots" / f));
    CHECK_FALSE(fs::exists(fs::path(out) / "packing.png"));

    const Snapshot initial = read_snapshot(out + "/snapshots/step_000000.h5");
    const Snapshot last = read_snapshot(out + "/snapshots/step_002000.h5");
    const Bodies& b = last.simulation.bodies();
    const Box box = find_box(b);
    const Pile pile = pile_of(initial.simulation.bodies());
    CHECK(last.simulation.time() == Approx(0.4));
    CHECK(last.metadata.at("command") == "drop");

    check_inside(b, box, 1e-3 * kRmin);
    CHECK(max_overlap(b) < 1e-3 * kRmin);  // docs/engine.md: overlaps at rest below 1e-3 r_min
    CHECK(kinetic_energy(b) < 1e-6 * pile.potential);

    // Sum of the normal impulses on the floor over h: the weight, within 2 %.
    const Contacts& c = last.simulation.contacts();
    double floor_rn = 0.0;
    int floor_contacts = 0;
    for (int a = 0; a < c.size(); ++a)
      if (c.body_i[a] == box.floor || c.body_j[a] == box.floor) {
        floor_rn += c.rn[a];
        ++floor_contacts;
      }
    CHECK(floor_contacts >= 3);
    CHECK(floor_rn / last.simulation.options().time_step == Approx(pile.weight).epsilon(0.02));
  }

  // Friction 0.5 with the walls (the default): the walls together carry it.
  {
    const std::string out = tmp.file("default");
    // Solver tolerance 1e-6: each particle's balance is limited by it (measured: the
    // worst particle is 4 % off at the default 1e-5, 0.25 % at 1e-6, 0.02 % at 1e-7).
    const auto r = run_command(tiny_drop(out, plots ? "--tol 1e-6" : "--tol 1e-6 --no-plot"));
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    const Snapshot initial = read_snapshot(out + "/snapshots/step_000000.h5");
    const Snapshot last = read_snapshot(out + "/snapshots/step_002000.h5");
    const Bodies& b = last.simulation.bodies();
    const Box box = find_box(b);
    const Pile pile = pile_of(initial.simulation.bodies());
    check_inside(b, box, 1e-3 * kRmin);
    CHECK(max_overlap(b) < 1e-3 * kRmin);
    CHECK(kinetic_energy(b) < 1e-6 * pile.potential);
    BodyForces forces;
    last.simulation.contact_forces(forces);
    const double carried = -(forces.fy[box.floor] + forces.fy[box.left] + forces.fy[box.right]);
    CHECK(carried == Approx(pile.weight).epsilon(0.02));
    // The contacts hold every particle up against its own weight (at rest).
    for (int k = 0; k < box.floor; ++k) CHECK(forces.fy[k] == Approx(b.mass[k] * kGravity).epsilon(0.03));
    if (plots) {
      CHECK(fs::exists(fs::path(out) / "packing.png"));
      CHECK(fs::file_size(fs::path(out) / "packing.png") > 10000);
      CHECK_THAT(r.output, Catch::Matchers::Contains("packing.png"));
    }
  }
}

TEST_CASE("drop: bad options exit 2 with one line naming the option and write nothing", "[drop]") {
  TempDir tmp;
  const std::string out = tmp.file("bad");
  struct Case {
    const char* args;
    const char* option;
  };
  for (const Case& c : {Case{"--particles 0", "--particles"}, Case{"--particles many", "--particles"},
                        Case{"--eta 1", "--eta"}, Case{"--eta -0.1", "--eta"}, Case{"--mu -1", "--mu"},
                        Case{"--wall-mu x", "--wall-mu"}, Case{"--seed -1", "--seed"}, Case{"--time 0", "--time"},
                        Case{"--time-step -2e-4", "--time-step"}, Case{"--time 1e6 --time-step 1e-6", "--time"},
                        Case{"--snapshot-every 0", "--snapshot-every"}, Case{"--solver nope", "--solver"},
                        Case{"--tol 0", "--tol"}, Case{"--bogus 1", "--bogus"}}) {
    const auto r = run_command(nscd_binary() + " drop " + c.args + " --out " + out);
    INFO(c.args << ": " << r.output);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.output, Catch::Matchers::Contains(c.option));
    CHECK(std::count(r.output.begin(), r.output.end(), '\n') == 1);
    CHECK_FALSE(fs::exists(out));
  }
  {
    const auto r = run_command(nscd_binary() + " drop --particles 5");
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.output, Catch::Matchers::Contains("--out"));
  }
  {
    const auto r = run_command(nscd_binary() + " drop --out " + tmp.file("missing/parent/dir"));
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.output, Catch::Matchers::Contains("--out"));
  }
  {
    // A folder that already holds a run is not overwritten.
    const std::string run = tmp.file("run");
    fs::create_directories(run);
    std::ofstream(run + "/series.csv") << "step\n";
    const auto r = run_command(nscd_binary() + " drop --out " + run);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.output, Catch::Matchers::Contains("--out"));
    CHECK_FALSE(fs::exists(run + "/snapshots"));
  }
  {
    const auto r = run_command(nscd_binary() + " drop --help");
    CHECK(r.exit_code == 0);
    for (const char* o : {"--particles", "--eta", "--mu", "--wall-mu", "--seed", "--time", "--time-step",
                          "--snapshot-every", "--solver", "--tol", "--out"})
      CHECK_THAT(r.output, Catch::Matchers::Contains(o));
    CHECK_THAT(run_command(nscd_binary() + " --help").output, Catch::Matchers::Contains("drop"));
  }
}

TEST_CASE("drop: without python or matplotlib the run says so in one line and succeeds", "[drop]") {
  TempDir tmp;
  // A python that fails as plot_packing.py does without matplotlib (one line, exit 3).
  const std::string fake = tmp.file("python3");
  std::ofstream(fake) << "#!/bin/sh\necho \"plot_packing.py: No module named 'matplotlib': no picture\" >&2\nexit 3\n";
  fs::permissions(fake, fs::perms::owner_all);
  for (const std::string& python : {tmp.file("no/python3"), fake}) {
    INFO(python);
    const std::string out = tmp.file("run-" + std::to_string(python.size()));
    const auto r = run_command("NSCD_PYTHON='" + python + "' " + nscd_binary() +
                               " drop --particles 10 --time 0.02 --quiet --out " + out);
    INFO(r.output);
    CHECK(r.exit_code == 0);
    CHECK(fs::exists(out + "/snapshots/step_000100.h5"));
    CHECK(count_lines(out + "/series.csv") == 101);
    CHECK_FALSE(fs::exists(out + "/packing.png"));
    CHECK(std::count(r.output.begin(), r.output.end(), '\n') == 2);  // the warning and the result line
    CHECK_THAT(r.output, Catch::Matchers::Contains("packing.png not drawn"));
  }
  // plot_packing.py itself, with a python that lacks numpy: one line, exit 3.
  const auto bare = run_command("/usr/bin/python3 -S -c 'import numpy' 2>/dev/null");
  if (bare.exit_code != 0) {
    const auto r = run_command("/usr/bin/python3 -S " + source_dir() + "/scripts/plot_packing.py x.h5");
    CHECK(r.exit_code == 3);
    CHECK(std::count(r.output.begin(), r.output.end(), '\n') == 1);
    CHECK_THAT(r.output, Catch::Matchers::Contains("no picture"));
  }
}
