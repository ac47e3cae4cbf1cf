// nscd drop: particles dropped into a box under gravity, snapshots of the settling
// pile, and a picture of the packing with its force network (see drop_command.hpp;
// the scene: experiments/granular/drop.hpp).
//
//   nscd drop [--particles N] [--eta E] [--mu MU] [--wall-mu MU] [--seed S] [--time T]
//             [--time-step H] [--snapshot-every K] [--solver NAME --tol T] --out DIR
//   (defaults: DropParameters; nscd drop --help prints them)

#include "experiments/cli/drop_command.hpp"

#include "contact/snapshot.hpp"
#include "contact/stepper.hpp"
#include "experiments/cli/cli.hpp"
#include "experiments/granular/drop.hpp"

#include <algorithm>
#include <cstdlib>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <random>
#include <sstream>
#include <stdexcept>

namespace nscd {

namespace fs = std::filesystem;

namespace {

std::string exact(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace

// ------------------------------------------------------------------------ CLI

namespace {

using cli::number;

// The help quotes DropParameters' in-class defaults.
const std::vector<cli::OptionSpec>& drop_options() {
  static const std::vector<cli::OptionSpec> specs = [] {
    const DropParameters d;
    return std::vector<cli::OptionSpec>{
        {"particles", true, "number of particles (default " + std::to_string(d.particles) + ")", "N"},
        {"eta", true, "elongation of the rounded-cap rectangles, in [0, 1) (default " + number(d.eta) + "; 0: disks)", "E"},
        {"mu", true, "particle-particle friction coefficient (default " + number(d.mu) + ")", "MU"},
        {"wall-mu", true, "particle-wall friction coefficient (default " + number(d.wall_mu) + ")", "MU"},
        {"seed", true, "seed of the sizes, positions and orientations (default " + std::to_string(d.seed) + ")", "S"},
        {"time", true, "simulated time in seconds (default " + number(d.time) + ")", "T"},
        {"time-step", true, "time step in seconds (default " + number(d.time_step) + ")", "H"},
        {"snapshot-every", true, "steps between snapshots (default " + std::to_string(d.snapshot_every) + ")", "K"},
        {"solver", true, "contact solver backend (default " + d.solver + ")", "NAME"},
        {"tol", true, "solver tolerance per step (default " + number(d.tolerance) + ")", "T"},
        {"out", true, "the run's folder (created)", "DIR"},
        {"quiet", false, "no progress line"},
        {"no-plot", false, "skip the picture (scripts/plot_packing.py)"},
        {"help", false, "show this help"},
    };
  }();
  return specs;
}

std::string format_duration(double s) {
  char buf[32];
  if (s >= 60) std::snprintf(buf, sizeof buf, "%dm%02ds", int(s / 60), int(std::fmod(s, 60)));
  else std::snprintf(buf, sizeof buf, "%.1fs", s);
  return buf;
}

std::string quoted(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// Runs scripts/plot_packing.py on the snapshot with /usr/bin/python3 (or $NSCD_PYTHON, which
// the tests use to play a machine without it); empty on success, else one line saying why not.
std::string plot_packing(const std::string& snapshot, const std::string& png) {
  const char* env = std::getenv("NSCD_PYTHON");
  const std::string python = env && *env ? env : "/usr/bin/python3";
  const std::string script = std::string(NSCD_SOURCE_DIR) + "/scripts/plot_packing.py";
  if (!fs::exists(python)) return "no " + python;
  if (!fs::exists(script)) return "no " + script;
  const std::string command = quoted(python) + " " + quoted(script) + " " + quoted(snapshot) + " --out " + quoted(png) + " 2>&1";
  FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe) return "cannot run " + python;
  std::string output;
  char buffer[4096];
  while (std::size_t n = std::fread(buffer, 1, sizeof buffer, pipe)) output.append(buffer, n);
  const int status = ::pclose(pipe);
  if (status == 0 && fs::exists(png)) return "";
  // The last non-empty line of the script's output says why.
  std::string last, line;
  std::istringstream lines(output);
  while (std::getline(lines, line))
    if (!line.empty()) last = line;
  return last.empty() ? "plot_packing.py failed" : last;
}

// The parameters from the options, each checked (UsageError naming the option).
DropParameters drop_parameters(const cli::Arguments& args) {
  DropParameters p;
  p.particles = args.integer("particles", p.particles, 1);
  p.eta = args.real("eta", p.eta);
  if (!(p.eta >= 0.0 && p.eta < 1.0)) throw cli::UsageError("option --eta: must be in [0, 1) (got " + args.text("eta", "") + ")");
  p.mu = args.real("mu", p.mu);
  if (!(p.mu >= 0.0)) throw cli::UsageError("option --mu: must be >= 0 (got " + args.text("mu", "") + ")");
  p.wall_mu = args.real("wall-mu", p.wall_mu);
  if (!(p.wall_mu >= 0.0)) throw cli::UsageError("option --wall-mu: must be >= 0 (got " + args.text("wall-mu", "") + ")");
  p.seed = static_cast<std::uint64_t>(args.integer("seed", static_cast<int>(p.seed), 0));
  p.time = args.positive("time", p.time);
  const double default_time_step = p.time_step;
  p.time_step = args.positive("time-step", p.time_step);
  if (p.time / p.time_step > 1e9)
    throw cli::UsageError("option --time: more than 1e9 steps of --time-step " + args.text("time-step", number(default_time_step)));
  p.snapshot_every = args.integer("snapshot-every", p.snapshot_every, 1);
  p.solver = args.text("solver", p.solver);
  if (!find_solver(p.solver))
    throw cli::UsageError("option --solver: unknown backend '" + p.solver + "' (known: " + solver_names() + ")");
  p.tolerance = args.positive("tol", p.tolerance);
  return p;
}

// What the run measured, for the closing line.
struct DropOutcome {
  long long steps = 0, unconverged = 0;
  double seconds = 0.0, ek = 0.0, support = 0.0, max_penetration = 0.0;
  int contacts = 0;
  std::string last_snapshot;
};

// The steps, one row of series.csv each, a snapshot every snapshot_every steps and at
// the end; support: the walls' share of the weight.
DropOutcome run_drop(const DropParameters& p, Simulation& sim, const Metadata& metadata, const fs::path& dir,
                     double weight, bool quiet) {
  const int particles = p.particles;
  DropOutcome o;
  o.steps = std::max(1LL, static_cast<long long>(std::ceil(p.time / p.time_step - 1e-9)));
  std::ostringstream series;
  series << "step,time,kinetic_energy,contacts,iterations,error,max_penetration,support_over_weight\n";
  series.precision(9);
  auto snapshot = [&]() {
    char name[40];
    std::snprintf(name, sizeof name, "step_%06lld.h5", sim.step_index());
    o.last_snapshot = (dir / "snapshots" / name).string();
    write_snapshot(o.last_snapshot, sim, metadata);
    cli::write_text_atomically((dir / "series.csv").string(), series.str());
  };
  snapshot();

  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  auto last_report = start;
  BodyForces forces;
  for (long long s = 1; s <= o.steps; ++s) {
    const StepReport r = sim.step();
    if (!r.solver.converged()) ++o.unconverged;
    const Bodies& b = sim.bodies();
    o.ek = kinetic_energy(b);
    double penetration = 0.0;
    for (double g : sim.contacts().gap) penetration = std::max(penetration, -g);
    o.max_penetration = std::max(o.max_penetration, penetration);
    sim.contact_forces(forces);
    double wall_fy = 0.0;
    for (int k = particles; k < b.size(); ++k) wall_fy += forces.fy[k];
    o.support = -wall_fy / weight;  // the walls push the particles up by -(force on the walls)
    o.contacts = r.contacts;
    series << r.step << ',' << r.time << ',' << o.ek << ',' << r.contacts << ',' << r.iterations() << ','
           << r.solver.error << ',' << penetration << ',' << o.support << '\n';
    if (s % p.snapshot_every == 0 || s == o.steps) snapshot();
    const auto now = Clock::now();
    if (!quiet && (std::chrono::duration<double>(now - last_report).count() > 0.25 || s == o.steps)) {
      last_report = now;
      const double elapsed = std::chrono::duration<double>(now - start).count();
      std::fprintf(stderr, "\r[drop] t %.3f/%.3f s  step %lld/%lld  Ek %.2e J  contacts %d  %.0f steps/s  ETA %s    ",
                   r.time, p.time, s, o.steps, o.ek, r.contacts, s / std::max(elapsed, 1e-9),
                   format_duration(elapsed / s * (o.steps - s)).c_str());
      std::fflush(stderr);
    }
  }
  if (!quiet) std::fprintf(stderr, "\n");
  o.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return o;
}

}  // namespace

int drop_command(int argc, char** argv) {
  cli::Arguments args(argc, argv, 2, drop_options());
  if (args.has("help")) {
    std::cout << "usage: nscd drop [--particles N] [--eta E] [--mu MU] [--wall-mu MU] [--seed S] [--time T]\n"
                 "                 [--time-step H] [--snapshot-every K] [--solver NAME --tol T] --out DIR\n\n"
                 "Drops rounded-cap rectangles into a box (floor and two side walls) under gravity and lets\n"
                 "them settle (Moreau-Jean, theta 0.5). Writes DIR/series.csv (one row per step),\n"
                 "DIR/snapshots/step_XXXXXX.h5 and DIR/packing.png (the last snapshot with its force network).\n\n"
                 "options:\n"
              << cli::help_text(drop_options());
    return 0;
  }
  const DropParameters p = drop_parameters(args);
  if (!args.positional().empty()) throw cli::UsageError("unexpected argument '" + args.positional()[0] + "'");
  if (!args.has("out")) throw cli::UsageError("option --out is required");
  const std::string out = args.text("out", "");
  cli::check_output_folder(out, "out");
  if (fs::exists(fs::path(out) / "series.csv"))
    throw cli::UsageError("option --out: " + out + " already holds a run (series.csv); use another folder");
  const bool quiet = args.has("quiet");

  DropScene scene = build_drop_scene(p);
  const StepOptions options = drop_step_options(p);
  if (std::string why = options.validate(); !why.empty()) throw cli::UsageError(why);
  const int particles = p.particles;
  double total_mass = 0.0, potential = 0.0, pile_top = 0.0;
  for (int k = 0; k < particles; ++k) {
    total_mass += scene.bodies.mass[k];
    potential += scene.bodies.mass[k] * kDropGravity * scene.bodies.y[k];
  }
  const double weight = total_mass * kDropGravity;
  const Metadata metadata = {{"command", "drop"},
                             {"particles", std::to_string(p.particles)},
                             {"eta", exact(p.eta)},
                             {"mu", exact(p.mu)},
                             {"wall_mu", exact(p.wall_mu)},
                             {"seed", std::to_string(p.seed)},
                             {"r_min", exact(p.r_min)},
                             {"width", exact(scene.width)},
                             {"weight", exact(weight)},
                             {"initial_potential_energy", exact(potential)}};

  const fs::path dir(out);
  fs::create_directories(dir / "snapshots");
  Simulation sim(std::move(scene.bodies), options);
  const DropOutcome o = run_drop(p, sim, metadata, dir, weight, quiet);
  {
    const Bodies& b = sim.bodies();
    for (int k = 0; k < particles; ++k) pile_top = std::max(pile_top, b.y[k] + b.radius[k] + b.half_length[k]);
  }

  std::string picture = "packing.png";
  if (!args.has("no-plot")) {
    const std::string png = (dir / "packing.png").string();
    if (std::string why = plot_packing(o.last_snapshot, png); !why.empty()) {
      std::fprintf(stderr, "nscd drop: packing.png not drawn (%s); the snapshots are complete\n", why.c_str());
      picture.clear();
    }
  } else {
    picture.clear();
  }
  double final_penetration = 0.0;
  for (double g : sim.contacts().gap) final_penetration = std::max(final_penetration, -g);
  const std::string short_steps =
      o.unconverged ? ", " + std::to_string(o.unconverged) + " steps short of the solver tolerance" : "";
  std::printf(
      "nscd drop: %d particles, %.3g s in %lld steps (%s); final Ek %.2e J (%.1e of the initial m g h), %d contacts, "
      "walls carry %.3f of the weight, penetration %.2g r_min at the end (%.2g at most)%s, pile height %.3g m; "
      "results in %s (series.csv, snapshots/%s)\n",
      particles, sim.time(), o.steps, format_duration(o.seconds).c_str(), o.ek, o.ek / potential, o.contacts, o.support,
      final_penetration / p.r_min, o.max_penetration / p.r_min, short_steps.c_str(), pile_top, out.c_str(),
      picture.empty() ? "" : ", packing.png");
  return 0;
}

}  // namespace nscd
