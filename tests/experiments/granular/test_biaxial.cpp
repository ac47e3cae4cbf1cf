// The biaxial driver end to end on a tiny packing: physical sanity of the whole chain
// (deposition, compaction, shear, analysis, summary), the CLI's bad input, and a run
// killed with SIGKILL at several moments that resumes to the same final state, bit for bit.
#include <catch2/catch.hpp>

#include "contact/snapshot.hpp"
#include "contact/stepper.hpp"
#include "experiments/granular/analysis.hpp"
#include "experiments/granular/biaxial.hpp"
#include "experiments/granular/config.hpp"
#include "experiments/granular/input_error.hpp"
#include "formulation/fclib.hpp"
#include "support.hpp"

#include <algorithm>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>
#include <vector>

using namespace nscd;
using namespace nscd::test;
namespace fs = std::filesystem;

namespace {

// A tiny, fast run: 40 disks or RCR, eps_q up to 0.02.
// `more`: further --set items, each with its leading comma.
std::string tiny_args(double eta, const std::string& out, const std::string& more = "") {
  std::ostringstream a;
  a << nscd_binary() << " biaxial --preset quick --eta " << eta
    << " --set particles=40,eps_q_max=0.02,checkpoint_every=50,series_every=10" << more << " --quiet --no-plots --out "
    << out;
  return a.str();
}

std::map<std::string, double> read_summary(const std::string& path) {
  Config c;
  c.read_file(path);
  std::map<std::string, double> out;
  for (const auto& [k, v] : c.values()) out[k] = std::strtod(v.c_str(), nullptr);
  return out;
}

}  // namespace

TEST_CASE("biaxial end to end on a tiny packing: physical sanity", "[biaxial]") {
  for (double eta : {0.0, 0.5}) {
    INFO("eta " << eta);
    TempDir tmp;
    const std::string out = tmp.file("run");
    const auto r = run_command(tiny_args(eta, out));
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    for (const char* f : {"parameters.toml", "series.csv", "summary.toml", "checkpoint.h5", "snapshots/compacted.h5"})
      CHECK(fs::exists(fs::path(out) / f));
    auto s = read_summary(out + "/summary.toml");
    CHECK(s["sin_phi.mean"] > 0.0);
    CHECK(s["sin_phi.mean"] < 1.0);
    CHECK(s["solid_fraction.mean"] > 0.6);
    CHECK(s["solid_fraction.mean"] < 0.95);
    CHECK(s["z.mean"] >= 2.0);
    CHECK(s["z.mean"] <= 6.0);
    // Side-side contacts counted as their two points can only add to z (none for disks).
    CHECK(s["z_points.initial"] >= s["z.initial"]);
    if (eta == 0.0) CHECK(s["z_points.initial"] == s["z.initial"]);
    // Contact types add up to 1 (last row of the series: k_cc, k_cs, k_ss are columns 16-18).
    {
      std::ifstream series(out + "/series.csv");
      std::string line, last;
      while (std::getline(series, line))
        if (!line.empty()) last = line;
      std::vector<double> cells;
      std::stringstream ss(last);
      std::string cell;
      while (std::getline(ss, cell, ',')) cells.push_back(std::strtod(cell.c_str(), nullptr));
      REQUIRE(cells.size() >= 18);
      CHECK(cells[15] + cells[16] + cells[17] == Approx(1.0).margin(1e-9));
      if (eta == 0.0) CHECK(cells[15] == 1.0);  // disks: cap-cap only
    }
    // The quasi-static check: its columns in the series, its verdict in the summary, and
    // the unconverged steps counted as the step history has them.
    {
      std::ifstream series(out + "/series.csv");
      std::string header;
      std::getline(series, header);
      CHECK_THAT(header, Catch::Matchers::EndsWith(
                             ",left_load_ratio,bottom_load_ratio,right_load_ratio,top_load_ratio,sigma_xx_over_sigma0,"
                             "sigma_xx_over_wall,sigma_yy_over_wall,kinetic_over_pV,unconverged_steps,unconverged_total,"
                             "unconverged_error_max,left_load_ratio_interval,bottom_load_ratio_interval,"
                             "right_load_ratio_interval,top_load_ratio_interval"));
      CHECK((s["quasi_static.passed"] == 0.0 || s["quasi_static.passed"] == 1.0));
      CHECK(s["quasi_static.passed"] ==
            (s["quasi_static.walls_mean_ok"] * s["quasi_static.walls_std_ok"] * s["quasi_static.sigma_xx_ok"]));
      CHECK(s.count("right_load_ratio.mean") == 1);
      CHECK(s.count("left_load_ratio_interval.std") == 1);
      CHECK((s["quasi_static_interval.passed"] == 0.0 || s["quasi_static_interval.passed"] == 1.0));
      CHECK(s["kinetic_over_pV.mean"] > 0.0);
      const Snapshot compacted = read_snapshot(out + "/snapshots/compacted.h5");
      const Snapshot last = read_snapshot(out + "/checkpoint.h5");
      const long long start = std::stoll(compacted.metadata.at("shear_start_step"));
      const StepHistory& history = last.simulation.history();
      int unconverged = 0;
      for (int k = static_cast<int>(start); k < history.size(); ++k) unconverged += history.status[k] != SolverStatus::converged;
      CHECK(s["unconverged_steps.total"] == unconverged);
      CHECK(s["unconverged_steps.residual"] <= unconverged);
    }
    // Penetration (in units of r_min) stays below 5 %: the stated tolerance of the driver.
    CHECK(s["max_penetration.max"] < 0.05);
    // No particle outside the box, in the final state.
    const Snapshot snap = read_snapshot(out + "/checkpoint.h5");
    const Bodies& b = snap.simulation.bodies();
    const int n = b.size();
    const double x_min = b.x[n - 4] + b.radius[n - 4], y_min = b.y[n - 3] + b.radius[n - 3];
    const double x_max = b.x[n - 2] - b.radius[n - 2], y_max = b.y[n - 1] - b.radius[n - 1];
    for (int k = 0; k < n - 4; ++k) {
      CHECK(b.x[k] > x_min);
      CHECK(b.x[k] < x_max);
      CHECK(b.y[k] > y_min);
      CHECK(b.y[k] < y_max);
    }
  }
}

// Issue 13, item 3: at the quick preset's shear rate every step of the shear ends below the
// tolerance, the first steps after the shear starts (the hardest of a run) included.
// 400 RCR particles, eta 0.3, to eps_q 0.03; at I = 1e-3 this run has a step that ends at
// 1.2e-4 near eps_q 0.005.
TEST_CASE("biaxial: the quick preset's run ends every shear step converged", "[biaxial]") {
  TempDir tmp;
  const std::string out = tmp.file("run");
  const auto r = run_command(nscd_binary() + " biaxial --preset quick --eta 0.3 --seed 1 --set eps_q_max=0.03 "
                             "--quiet --no-plots --out " + out);
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  auto s = read_summary(out + "/summary.toml");
  CHECK(s.count("unconverged_steps.total") == 1);
  CHECK(s["unconverged_steps.total"] == 0);
  CHECK(s["unconverged_error.max"] == 0);
  // The run did shear: eps_q reached its end.
  std::ifstream series(out + "/series.csv");
  std::string line, last;
  while (std::getline(series, line))
    if (!line.empty()) last = line;
  std::stringstream ss(last);
  std::string cell;
  std::vector<double> cells;
  while (std::getline(ss, cell, ',')) cells.push_back(std::strtod(cell.c_str(), nullptr));
  REQUIRE(cells.size() > 5);
  CHECK(cells[4] >= 0.03 - 1e-3);  // eps_q, the fifth column
}

TEST_CASE("biaxial: a run killed at random moments resumes to the same final state", "[biaxial][resume]") {
  // With the right wall's dashpot too: its reference velocity is part of the checkpoint.
  const std::string more = GENERATE(as<std::string>{}, "", ",wall_damping_steps=5");
  CAPTURE(more);
  TempDir tmp;
  const std::string straight = tmp.file("straight");
  REQUIRE(run_command(tiny_args(0.3, straight, more)).exit_code == 0);
  const Snapshot reference = read_snapshot(straight + "/checkpoint.h5");

  const std::string killed = tmp.file("killed");
  // Start, kill with SIGKILL after a delay, resume, kill again...: three kill points.
  int kills = 0;
  for (int delay_ms : {300, 700, 1100}) {
    const bool fresh = !fs::exists(fs::path(killed) / "checkpoint.h5");
    const std::string command =
        fresh ? tiny_args(0.3, killed, more) : nscd_binary() + " biaxial --resume --quiet --no-plots --out " + killed;
    const std::string shell = "(" + command + " > /dev/null 2>&1 & pid=$!; sleep " +
                              std::to_string(delay_ms / 1000.0) + "; kill -9 $pid 2>/dev/null && echo killed; wait $pid)";
    const auto r = run_command(shell);
    if (r.output.find("killed") != std::string::npos) ++kills;
    if (!fs::exists(fs::path(killed) / "checkpoint.h5")) {
      // Killed before the first checkpoint: start over (nothing to resume from).
      fs::remove_all(killed);
    }
  }
  WARN(kills << " of 3 runs were killed before they finished");
  // Finish the run.
  if (fs::exists(fs::path(killed) / "checkpoint.h5")) {
    const auto r = run_command(nscd_binary() + " biaxial --resume --quiet --no-plots --out " + killed);
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
  } else {
    REQUIRE(run_command(tiny_args(0.3, killed, more)).exit_code == 0);
  }
  const Snapshot resumed = read_snapshot(killed + "/checkpoint.h5");
  const Bodies& a = reference.simulation.bodies();
  const Bodies& b = resumed.simulation.bodies();
  REQUIRE(a.size() == b.size());
  CHECK(reference.simulation.step_index() == resumed.simulation.step_index());
  bool identical = true;
  for (int k = 0; k < a.size(); ++k)
    identical = identical && a.x[k] == b.x[k] && a.y[k] == b.y[k] && a.theta[k] == b.theta[k] && a.vx[k] == b.vx[k] &&
                a.vy[k] == b.vy[k] && a.omega[k] == b.omega[k];
  CHECK(identical);
  // The time series is the same, row for row.
  std::ifstream s1(straight + "/series.csv"), s2(killed + "/series.csv");
  std::stringstream t1, t2;
  t1 << s1.rdbuf();
  t2 << s2.rdbuf();
  CHECK(t1.str() == t2.str());
}

TEST_CASE("biaxial --packing shears another run's compacted packing: the straight run's shear, bit for bit", "[biaxial]") {
  TempDir tmp;
  const std::string compacted = tmp.file("compacted"), straight = tmp.file("straight"), sheared = tmp.file("sheared");
  const std::string sample = " --preset quick --eta 0.3 --set particles=40,checkpoint_every=50,series_every=10";
  REQUIRE(run_command(nscd_binary() + " biaxial" + sample + ",eps_q_max=0 --quiet --no-plots --out " + compacted).exit_code ==
          0);
  REQUIRE(run_command(tiny_args(0.3, straight)).exit_code == 0);
  const auto r = run_command(nscd_binary() + " biaxial" + sample + ",eps_q_max=0.02 --packing " + compacted +
                             " --quiet --no-plots --out " + sheared);
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  // Same packing, same settings: the same shear as the run that compacted it itself.
  CHECK(read_file(straight + "/series.csv") == read_file(sheared + "/series.csv"));
  CHECK(read_file(straight + "/summary.toml") == read_file(sheared + "/summary.toml"));
  CHECK_THAT(read_file(sheared + "/parameters.toml"), Catch::Matchers::Contains("packing = \"" + compacted));

  // Other shear settings on it: the shear starts from the packing's positions, with this
  // run's time step and the top wall's speed of its inertia number.
  const std::string slower = tmp.file("slower");
  const auto s = run_command(nscd_binary() + " biaxial" + sample + ",eps_q_max=0.005,inertia_number=1e-4,time_step=4e-4 --packing " +
                             compacted + "/snapshots/compacted.h5 --quiet --no-plots --out " + slower);
  INFO(s.output);
  REQUIRE(s.exit_code == 0);
  const Snapshot source = read_snapshot(compacted + "/snapshots/compacted.h5");
  const Snapshot start = read_snapshot(slower + "/snapshots/compacted.h5");
  const Bodies& a = source.simulation.bodies();
  const Bodies& b = start.simulation.bodies();
  REQUIRE(a.size() == b.size());
  bool same_positions = true;
  for (int k = 0; k < a.size(); ++k) same_positions = same_positions && a.x[k] == b.x[k] && a.y[k] == b.y[k] && a.theta[k] == b.theta[k];
  CHECK(same_positions);
  CHECK(start.simulation.options().time_step == 4e-4);
  const double quick_inertia = find_biaxial_preset("quick")->parameters.inertia_number;  // v_y is proportional to I
  CHECK(std::stod(start.metadata.at("top_velocity")) ==
        Approx(std::stod(source.metadata.at("top_velocity")) * 1e-4 / quick_inertia).epsilon(1e-12));

  // A packing made with another sample is refused before anything is written.
  for (const std::string& bad : {std::string(" --preset quick --eta 0.4 --set particles=40"),
                                 std::string(" --preset quick --eta 0.3 --set particles=41"),
                                 std::string(" --preset quick --eta 0.3 --set particles=40,sigma0=2000")}) {
    INFO(bad);
    const std::string out = tmp.file("refused");
    const auto x = run_command(nscd_binary() + " biaxial" + bad + " --packing " + compacted + " --out " + out);
    CHECK(x.exit_code == 2);
    CHECK_THAT(x.output, Catch::Matchers::Contains("packing: " + compacted + " was made with"));
    CHECK(std::count(x.output.begin(), x.output.end(), '\n') == 1);
    CHECK(!fs::exists(out));
  }
  const auto checkpoint = run_command(nscd_binary() + " biaxial" + sample + " --packing " + compacted +
                                      "/checkpoint.h5 --out " + tmp.file("c"));
  CHECK(checkpoint.exit_code == 2);
  CHECK_THAT(checkpoint.output, Catch::Matchers::Contains("is not a run's snapshots/compacted.h5"));
  CHECK(!fs::exists(tmp.file("c")));
  const auto missing = run_command(nscd_binary() + " biaxial" + sample + " --packing " + tmp.file("none") + " --out " + tmp.file("m"));
  CHECK(missing.exit_code == 2);
  CHECK_THAT(missing.output, Catch::Matchers::Contains("compacted.h5 does not exist"));
  CHECK(!fs::exists(tmp.file("m")));
}

TEST_CASE("biaxial CLI: bad input is one line, exit code 2, nothing written", "[biaxial][cli]") {
  TempDir tmp;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--eta 1.5", "eta"},
      {"--eta -0.1", "eta"},
      {"--set particles=0", "particles"},
      {"--set sigma0=-1", "sigma0"},
      {"--set bogus=1", "bogus"},
      {"--preset huge", "preset"},
      {"--tol -1", "tolerance"},
      {"--solver nope", "nope"},
      {"--eta 0.3 --dump-step 0", "dump-step"},
      {"--eta 0.3 --dump-step x", "dump-step"},
  };
  for (const auto& [args, message] : cases) {
    INFO(args);
    const std::string out = tmp.file("bad");
    const auto r = run_command(nscd_binary() + " biaxial " + args + " --out " + out);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.output, Catch::Matchers::Contains(message));
    CHECK(std::count(r.output.begin(), r.output.end(), '\n') == 1);
    CHECK(!fs::exists(out));
  }
  const auto r = run_command(nscd_binary() + " biaxial --resume --out " + tmp.file("nothing"));
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.output, Catch::Matchers::Contains("does not exist"));
}

TEST_CASE("biaxial --dump-step writes the step's problem with the engine's warm start", "[biaxial]") {
  TempDir tmp;
  const std::string out = tmp.file("run");
  const auto r = run_command(tiny_args(0.3, out) + " --dump-step 30");
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const std::string dump = out + "/dumps/step_30.hdf5";
  REQUIRE(fs::exists(dump));
  // The dumped problem is an FCLIB file nscd solve reads, with /guesses/1 (the warm start).
  const auto solved = run_command(nscd_binary() + " solve " + dump + " --guess 1 --tol 1e-6");
  INFO(solved.output);
  CHECK(solved.exit_code == 0);
  CHECK_THAT(solved.output, Catch::Matchers::Contains("\"status\": \"converged\""));
}

TEST_CASE("biaxial --summarize rewrites the summary of a finished run, identical", "[biaxial]") {
  TempDir tmp;
  const std::string out = tmp.file("run");
  REQUIRE(run_command(tiny_args(0.4, out)).exit_code == 0);
  auto read = [](const std::string& path) {
    std::ifstream in(path);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
  };
  const std::string before = read(out + "/summary.toml");
  REQUIRE(!before.empty());
  fs::remove(out + "/summary.toml");
  const auto r = run_command(nscd_binary() + " biaxial --summarize --no-plots --out " + out);
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  CHECK(read(out + "/summary.toml") == before);
  // --summarize takes its parameters from the run: other options are refused.
  const auto bad = run_command(nscd_binary() + " biaxial --summarize --eta 0.2 --out " + out);
  CHECK(bad.exit_code == 2);
  CHECK_THAT(bad.output, Catch::Matchers::Contains("--eta"));
  const auto missing = run_command(nscd_binary() + " biaxial --summarize --out " + tmp.file("none"));
  CHECK(missing.exit_code == 2);
}

TEST_CASE("biaxial with eps_q_max = 0 compacts only and bench-step --from times its shear", "[biaxial]") {
  TempDir tmp;
  const std::string out = tmp.file("packing");
  const auto r = run_command(nscd_binary() +
                             " biaxial --preset quick --eta 0.3 --set particles=40,eps_q_max=0 --quiet --no-plots --out " +
                             out);
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.output, Catch::Matchers::Contains("compaction only"));
  CHECK(fs::exists(out + "/snapshots/compacted.h5"));
  CHECK(!fs::exists(out + "/summary.toml"));
  const Snapshot snap = read_snapshot(out + "/snapshots/compacted.h5");
  CHECK(snap.metadata.at("stage") == "biaxial");  // ready for the shear: friction on, top wall moving

  const auto bench = run_command(nscd_binary() + " bench-step --from " + out + " --steps 5");
  INFO(bench.output);
  REQUIRE(bench.exit_code == 0);
  CHECK_THAT(bench.output, Catch::Matchers::Contains("Biaxial shear from compacted packings"));
  CHECK_THAT(bench.output, Catch::Matchers::Contains("       40 "));  // the row of the 40 particles
  const auto missing = run_command(nscd_binary() + " bench-step --from " + tmp.file("none"));
  CHECK(missing.exit_code == 2);
  CHECK_THAT(missing.output, Catch::Matchers::Contains("compacted.h5 does not exist"));

  // --per-step: one CSV line per timed step; --dump-steps: the step's problem with its
  // warm start, readable by the FCLIB reader.
  const std::string csv = tmp.file("steps.csv");
  const auto detailed = run_command(nscd_binary() + " bench-step --from " + out + " --steps 3 --anderson 2 --per-step " +
                                    csv + " --dump-steps 2");
  INFO(detailed.output);
  REQUIRE(detailed.exit_code == 0);
  std::ifstream in(csv);
  std::string line;
  std::vector<std::string> lines;
  while (std::getline(in, line)) lines.push_back(line);
  REQUIRE(lines.size() == 4);
  CHECK(lines[0] == "run,step,contacts,sweeps,error,converged,seconds");
  CHECK(lines[3].rfind(out + ",3,", 0) == 0);
  const FclibFile dumped = read_fclib(out + "/dumps/shear_step_2.hdf5");
  CHECK(dumped.kind == FclibKind::local);
  CHECK(dumped.local.contacts() > 0);
  CHECK(dumped.guesses.size() == 1);
  // --tol replaces the run's own tolerance (1e-4 here, which its steps end just below).
  const auto converged_errors = [](const std::string& file) {
    std::vector<double> errors;  // run,step,contacts,sweeps,error,converged,seconds
    const auto rows = read_csv(file);
    for (std::size_t k = 1; k < rows.size(); ++k)
      if (rows[k].size() == 7 && rows[k][5] == "1") errors.push_back(std::stod(rows[k][4]));
    return errors;
  };
  double worst_own = 0.0;
  for (double e : converged_errors(csv)) worst_own = std::max(worst_own, e);
  CHECK(worst_own > 1e-5);
  const std::string tight_csv = tmp.file("tight.csv");
  const auto tight = run_command(nscd_binary() + " bench-step --from " + out + " --steps 3 --tol 1e-5 --per-step " + tight_csv);
  INFO(tight.output);
  REQUIRE(tight.exit_code == 0);
  const std::vector<double> tight_errors = converged_errors(tight_csv);
  CHECK(!tight_errors.empty());
  for (double e : tight_errors) CHECK(e <= 1e-5);
  // Bad nsgs flags are refused before anything is printed or written.
  const auto bad = run_command(nscd_binary() + " bench-step --from " + out + " --sweep sideways");
  CHECK(bad.exit_code == 2);
  CHECK_THAT(bad.output, Catch::Matchers::Contains("option --sweep: 'sideways'"));
  CHECK_THAT(bad.output, !Catch::Matchers::Contains("Biaxial shear"));
  const auto orphan = run_command(nscd_binary() + " bench-step --per-step " + csv);
  CHECK(orphan.exit_code == 2);
  CHECK_THAT(orphan.output, Catch::Matchers::Contains("option --per-step: needs --from"));

  // --snapshot NAME: the shear from RUN/snapshots/NAME.h5 (here a copy of the compacted
  // packing), its dumps named after it; a bad or missing name is refused.
  fs::copy_file(out + "/snapshots/compacted.h5", out + "/snapshots/later.h5");
  const auto later = run_command(nscd_binary() + " bench-step --from " + out + " --snapshot later --steps 2 --dump-steps 1");
  INFO(later.output);
  REQUIRE(later.exit_code == 0);
  CHECK_THAT(later.output, Catch::Matchers::Contains("snapshots later.h5, 2 timed steps"));
  CHECK(read_fclib(out + "/dumps/later_step_1.hdf5").local.contacts() > 0);
  const auto absent = run_command(nscd_binary() + " bench-step --from " + out + " --snapshot eps_q_0.5000");
  CHECK(absent.exit_code == 2);
  CHECK_THAT(absent.output, Catch::Matchers::Contains("eps_q_0.5000.h5 does not exist"));
  const auto escape = run_command(nscd_binary() + " bench-step --from " + out + " --snapshot ../x");
  CHECK(escape.exit_code == 2);
  CHECK_THAT(escape.output, Catch::Matchers::Contains("option --snapshot: '../x' is not a snapshot name"));
  const auto alone = run_command(nscd_binary() + " bench-step --snapshot later");
  CHECK(alone.exit_code == 2);
  CHECK_THAT(alone.output, Catch::Matchers::Contains("option --snapshot: needs --from"));
}

TEST_CASE("drive_shear_walls: sigma0 on the right wall, the top wall's speed ramped over shear_ramp_steps", "[biaxial]") {
  BiaxialParameters p;
  p.particles = 20;
  p.eta = 0.3;
  const int ramp = GENERATE(0, 4);
  p.shear_ramp_steps = ramp;
  Simulation sim(build_biaxial_scene(p), biaxial_step_options(p));
  const int n = sim.bodies().size();
  const ShearDrive drive{n - 2, n - 1, 0.02, sim.step_index()};  // walls: left, bottom, right, top
  sim.bodies().control[n - 2][0] = DofControl::free;
  sim.bodies().control[n - 1][1] = DofControl::velocity;
  for (int k = 0; k < 6; ++k) {
    drive_shear_walls(p, drive, sim);
    const Bodies& b = sim.bodies();
    const double expected = ramp > 0 && k < ramp ? 0.02 * (k + 1) / ramp : 0.02;
    CHECK(b.dof_value[n - 1][1] == Approx(-expected).epsilon(1e-15));
    CHECK(b.vy[n - 1] == Approx(-expected).epsilon(1e-15));
    CHECK(b.dof_value[n - 2][0] == Approx(-p.sigma0 * box_inner_faces(b).height()).epsilon(1e-15));
    sim.step();
  }
}

TEST_CASE("the right wall's dashpot: c = particle mass / (K h) towards an exponential mean of its velocity", "[biaxial]") {
  BiaxialParameters p;
  p.particles = 20;
  p.eta = 0.3;
  p.wall_damping_steps = 4.0;
  p.wall_damping_reference_steps = 10.0;
  Simulation sim(build_biaxial_scene(p), biaxial_step_options(p));
  const int n = sim.bodies().size(), right = n - 2;
  double particle_mass = 0.0;
  for (int k = 0; k < n; ++k)
    if (sim.bodies().shape[k] != ShapeKind::wall) particle_mass += sim.bodies().mass[k];
  const double c = particle_mass / (4.0 * p.time_step);
  ShearDrive drive{right, n - 1, 0.02, sim.step_index(), 0.01};
  sim.bodies().control[right][0] = DofControl::free;
  sim.bodies().control[n - 1][1] = DofControl::velocity;
  for (int k = 0; k < 6; ++k) {
    drive_shear_walls(p, drive, sim);
    const Bodies& b = sim.bodies();
    CHECK(b.damping[right][0] == Approx(c).epsilon(1e-14));
    CHECK(b.damping[right][1] == 0.0);
    CHECK(b.dof_value[right][0] ==
          Approx(-p.sigma0 * box_inner_faces(b).height() + c * drive.reference_velocity).epsilon(1e-14));
    sim.step();
    const double before = drive.reference_velocity;
    advance_shear_drive(p, drive, sim);
    CHECK(drive.reference_velocity == Approx(before + (sim.bodies().vx[right] - before) / 10.0).epsilon(1e-14));
  }
  // Without the dashpot: no damping, sigma0 alone, the reference left alone.
  p.wall_damping_steps = 0.0;
  drive_shear_walls(p, drive, sim);
  CHECK(sim.bodies().damping[right][0] == 0.0);
  CHECK(sim.bodies().dof_value[right][0] == Approx(-p.sigma0 * box_inner_faces(sim.bodies()).height()).epsilon(1e-15));
  const double kept = drive.reference_velocity;
  sim.step();
  advance_shear_drive(p, drive, sim);
  CHECK(drive.reference_velocity == kept);
  // Bad values are refused by name.
  p.wall_damping_steps = -1.0;
  CHECK_THAT(p.validate(), Catch::Matchers::Contains("wall_damping_steps must be a finite number >= 0"));
  p.wall_damping_steps = 1.0;
  p.wall_damping_reference_steps = 0.5;
  CHECK_THAT(p.validate(), Catch::Matchers::Contains("wall_damping_reference_steps must be a finite number >= 1"));
}

TEST_CASE("the presets' solver settings: Anderson mixing for quick and small, plain sweeps for paper", "[biaxial]") {
  const std::string preset = GENERATE(as<std::string>{}, "quick", "small", "paper");
  Config c;
  c.set_from_argument("preset=" + preset);
  const BiaxialParameters p = BiaxialParameters::from_config(c);
  CHECK(p.anderson_memory == (preset == "paper" ? 0 : 2));
  CHECK(biaxial_step_options(p).solver_options.nsgs.anderson_memory == p.anderson_memory);
  // The run's parameters.toml records the value used.
  CHECK_THAT(c.to_toml(), Catch::Matchers::Contains("anderson_memory = " + std::to_string(p.anderson_memory)));
  Config overridden;
  overridden.set_from_argument("preset=" + preset);
  overridden.set_from_argument("anderson_memory=5");
  CHECK(BiaxialParameters::from_config(overridden).anderson_memory == 5);
}

TEST_CASE("the presets' hybrid policy: pg tries every 5000 sweeps for small and none for quick and paper", "[biaxial]") {
  const std::string preset = GENERATE(as<std::string>{}, "quick", "small", "paper");
  Config c;
  c.set_from_argument("preset=" + preset);
  const BiaxialParameters p = BiaxialParameters::from_config(c);
  const StepOptions o = biaxial_step_options(p);
  CHECK(o.fallback_solver == (preset == "small" ? "pg" : ""));
  CHECK(o.fallback_after == (preset == "small" ? 5000 : 0));
  CHECK(o.fallback_max_iterations == (preset == "small" ? 2000 : 200));
  CHECK(o.fallback_try_iterations == (preset == "small" ? 2000 : 20));
  CHECK(o.validate().empty());
  CHECK_THAT(c.to_toml(), Catch::Matchers::Contains("fallback_after = " + std::to_string(p.fallback_after)));
  for (const char* bad : {"fallback_after=-1", "fallback_max_iterations=0", "fallback_try_iterations=0"}) {
    Config b;
    b.set_from_argument("preset=" + preset);
    b.set_from_argument(bad);
    const std::string key = std::string(bad).substr(0, std::string(bad).find('='));
    CHECK_THROWS_AS(BiaxialParameters::from_config(b), InputError);
    CHECK_THROWS_WITH(BiaxialParameters::from_config(b), Catch::Matchers::StartsWith(key + " must be"));
  }
}

TEST_CASE("the presets: defined once, their values the keys of parameters.toml", "[biaxial]") {
  CHECK(biaxial_preset_names() == "quick, small, paper");
  REQUIRE(find_biaxial_preset("small") != nullptr);
  CHECK(find_biaxial_preset("large") == nullptr);
  CHECK(find_biaxial_preset("quick")->parameters.particles == 400);
  CHECK(find_biaxial_preset("small")->parameters.particles == 2000);
  CHECK(find_biaxial_preset("paper")->parameters.particles == 13000);
  CHECK(find_biaxial_preset("paper")->parameters.eps_q_max == 0.4);
  const Config paper = biaxial_preset_config("paper");
  CHECK(paper.values().at("particles") == "13000");
  CHECK(paper.values().at("preset") == "paper");
  Config unknown;
  unknown.set("preset", "large");
  CHECK_THROWS_WITH(BiaxialParameters::from_config(unknown), "preset: 'large' is not one of quick, small, paper");
  CHECK_THROWS_AS(BiaxialParameters::from_config(unknown), InputError);
}

TEST_CASE("shear_drive: the stage of a checkpoint's metadata, by its name", "[biaxial][resume]") {
  BiaxialParameters p;
  p.particles = 20;
  Simulation sim(build_biaxial_scene(p), biaxial_step_options(p));
  Metadata m = {{"h0", "1"},           {"l0", "1"},
                {"top_velocity", "0.5"}, {"last_fraction", "0.8"},
                {"compaction_steps", "10"}, {"compaction_converged", "1"},
                {"next_snapshot", "0"},  {"shear_start_step", "7"}};
  m["stage"] = "biaxial";
  const ShearDrive drive = shear_drive(sim, m, "run/checkpoint.h5");
  CHECK(drive.top_velocity == 0.5);
  CHECK(drive.start_step == 7);
  CHECK(drive.top == sim.bodies().size() - 1);
  m["stage"] = "done";
  CHECK(shear_drive(sim, m, "run/checkpoint.h5").start_step == 7);
  m["stage"] = "compaction";
  CHECK_THROWS_WITH(shear_drive(sim, m, "run/checkpoint.h5"),
                    "run/checkpoint.h5: the packing is not compacted yet (stage compaction)");
  m["stage"] = "shear";  // the enum's name is not a stage name of the files
  CHECK_THROWS_AS(shear_drive(sim, m, "run/checkpoint.h5"), InputError);
  m.erase("stage");
  CHECK_THROWS_WITH(shear_drive(sim, m, "run/checkpoint.h5"), "run/checkpoint.h5: not a biaxial checkpoint (no stage)");
}

TEST_CASE("nscd biaxial --help prints every preset's parameters", "[biaxial][cli]") {
  const auto help = run_command(nscd_binary() + " biaxial --help");
  CHECK(help.exit_code == 0);
  // The table's row of a key: its values for quick, small and paper.
  auto row = [&](const std::string& key) {
    std::istringstream lines(help.output);
    std::string line;
    while (std::getline(lines, line)) {
      std::istringstream words(line);
      std::string first;
      words >> first;
      if (first != key) continue;
      std::vector<std::string> values;
      for (std::string w; words >> w;) values.push_back(w);
      return values;
    }
    return std::vector<std::string>{};
  };
  CHECK(row("parameter") == std::vector<std::string>{"quick", "small", "paper"});
  CHECK(row("particles") == std::vector<std::string>{"400", "2000", "13000"});
  CHECK(row("anderson_memory") == std::vector<std::string>{"2", "2", "0"});
  CHECK(row("eps_q_max") == std::vector<std::string>{"0.15", "0.4", "0.4"});
  CHECK(row("alert_fraction") == std::vector<std::string>{"0.2", "0.2", "0.2"});
  CHECK_THAT(help.output, Catch::Matchers::Contains("solver tolerance per step (default 0.0001)"));
}

TEST_CASE("biaxial: the presets remove overlaps by projection - older runs resume by velocity", "[biaxial][resume]") {
  for (const auto& preset : biaxial_presets()) CHECK(preset.parameters.overlap_removal == "projection");
  Config written_before;  // a parameters.toml from a build without overlap_removal
  written_before.set("preset", "quick");
  complete_resumed_config(written_before);
  CHECK(BiaxialParameters::from_config(written_before).overlap_removal == "velocity");
  Config written_after;
  written_after.set("preset", "quick");
  written_after.set("overlap_removal", "projection");
  complete_resumed_config(written_after);
  CHECK(BiaxialParameters::from_config(written_after).overlap_removal == "projection");
}
