// The biaxial test driver (see biaxial.hpp for the protocol and the folder layout).

#include "experiments/granular/biaxial.hpp"

#include "contact/snapshot.hpp"
#include "contact/stepper.hpp"
#include "experiments/granular/analysis.hpp"
#include "experiments/granular/biaxial_summary.hpp"
#include "experiments/granular/deposition.hpp"
#include "experiments/granular/input_error.hpp"
#include "experiments/granular/quasi_static.hpp"
#include "experiments/granular/xdmf.hpp"
#include "formulation/temporary_file.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <random>
#include <sstream>

namespace nscd {

namespace fs = std::filesystem;

// ------------------------------------------------------------------ parameters

const std::vector<BiaxialPreset>& biaxial_presets() {
  static const std::vector<BiaxialPreset> presets = [] {
    BiaxialParameters quick;  // the in-class defaults, but for the shear rate
    BiaxialParameters small = quick;
    // A 4x slower shear than the protocol's bound I = 1e-3 at 400 particles: the residual
    // state passes the quasi-static check on the walls' interval means in 22 of 24 runs
    // (3 seeds x 8 eta; the other two miss the contact-stress bound; 3 of 24 at 1e-3),
    // every step converges (8 unconverged before),
    // E_kin / (p V) falls 16x (docs/results/quasi-static.md).
    quick.inertia_number = 2.5e-4;
    small.preset = "small";
    small.particles = 2000;
    small.eps_q_max = 0.4;
    // At 2000 particles the fixed wall's swing is the packing's momentum changes, fed by
    // the shear's rearrangements: it falls with the shear rate. I = 1.25e-4 with a
    // 3e-5 tolerance left the walls' interval means within the check in 22 of 24 runs (3
    // seeds) but failed at 3 of 8 etas of seed 1 (0.101-0.112, 0 of 24 runs at I = 1e-3);
    // 0.75 of both, (9.375e-5, 2.25e-5), passes at the seven etas measured (seed 1: 0.072-
    // 0.074 where the former failed, 0.046-0.063 at the others), at 1.6-1.8 times
    // its sweeps per run and with the same contact network. The tolerance scales with I
    // (tol / I = 0.24): it puts each step at the knee of its error curve, where the
    // network's numbers stay those of the former setting (docs/results/quasi-static.md,
    // last sections). The top
    // wall reaches v_y over 20 steps, about the inertial time sqrt(m / p) (22 steps), so
    // that the first shear steps are not a shock through the rigid packing: they then
    // converge (the first step ended at the 20000-sweep cap in 6 of 8 runs without it).
    small.inertia_number = 9.375e-5;
    small.tolerance = 2.25e-5;
    small.shear_ramp_steps = 20;
    // The hybrid policy (StepOptions::fallback_after): every 5000 sweeps of a step nsgs has
    // not finished, up to 2000 pg iterations from nsgs' iterate while nsgs goes on, and
    // 2000 more where nsgs ends at its cap. The residual state's rare cap hits are nsgs
    // cycling a few contacts just above the tolerance, which pg ends (docs/engine.md); the
    // steps nsgs finishes in fewer sweeps (nearly all) are untouched. Tries every 500
    // sweeps take fewer iterations on the same problems, but on a whole run (eta 0.7) they
    // left 3 steps unconverged and cost 19 % more: pg's solutions, taken on many more
    // steps, are worse warm starts for the next steps (docs/engine.md).
    small.fallback_solver = "pg";
    small.fallback_after = 5000;
    small.fallback_try_iterations = 2000;
    small.fallback_max_iterations = 2000;
    // nsgs' cap per step: 50000 sweeps. The two steps of five eta 0.7 runs that ended above
    // the tolerance at 20000 (in the residual state, 5-9 % above it, after every try) are
    // ended by nsgs itself at 23,086 and 46,057 sweeps from their warm starts; fb-newton from
    // the 20000-sweep iterate ended one of them in 6 Newton steps and left the other 0.5 %
    // above the tolerance, pg in 2000 iterations neither (docs/engine.md). Steps that
    // converge before 20000 sweeps (all others) are the same.
    small.max_iterations = 50000;
    BiaxialParameters paper = small;
    paper.fallback_solver = "none";  // not measured at 13000 particles and tol 1e-4
    paper.fallback_after = 0;
    paper.fallback_max_iterations = 200;
    paper.fallback_try_iterations = 20;
    paper.max_iterations = 20000;  // the cap its sweep ran with (docs/results/sweep-paper)
    paper.preset = "paper";
    paper.particles = 13000;
    paper.anderson_memory = 0;  // plain sweeps are faster at this size (BiaxialParameters)
    // The paper's own bound I = 1e-3 and the engine's 1e-4: at 13000 particles the swing at
    // I = 1e-3 is 2.6 times that at 2000, and the small preset's settings would take days
    // per run on one core (docs/results/sweep-paper/README.md). It keeps small's 20-step ramp.
    paper.inertia_number = 1e-3;
    paper.tolerance = 1e-4;
    return std::vector<BiaxialPreset>{{quick.preset, "a few minutes on one core", quick},
                                      {small.preset, "five times the particles, to the paper's strain", small},
                                      {paper.preset, "the paper's sample size (hours)", paper}};
  }();
  return presets;
}

std::string biaxial_preset_names() {
  std::string names;
  for (const BiaxialPreset& preset : biaxial_presets()) names += (names.empty() ? "" : ", ") + preset.name;
  return names;
}

const BiaxialPreset* find_biaxial_preset(const std::string& name) {
  for (const BiaxialPreset& preset : biaxial_presets())
    if (preset.name == name) return &preset;
  return nullptr;
}

Config biaxial_preset_config(const std::string& name) {
  Config c;
  c.set("preset", name);
  BiaxialParameters::from_config(c);
  return c;
}

void complete_resumed_config(Config& config) {
  if (!config.has("overlap_removal")) config.set("overlap_removal", "velocity");
}

BiaxialParameters BiaxialParameters::from_config(Config& c) {
  const std::string name = c.text("preset", biaxial_presets().front().name);
  const BiaxialPreset* preset = find_biaxial_preset(name);
  if (!preset) throw InputError("preset: '" + name + "' is not one of " + biaxial_preset_names());
  BiaxialParameters p = preset->parameters;
  p.particles = c.integer("particles", p.particles);
  p.eta = c.real("eta", p.eta);
  p.seed = static_cast<std::uint64_t>(c.integer("seed", static_cast<int>(p.seed)));
  p.r_min = c.real("r_min", p.r_min);
  p.r_max_ratio = c.real("r_max_ratio", p.r_max_ratio);
  p.density = c.real("density", p.density);
  p.sigma0 = c.real("sigma0", p.sigma0);
  p.mu_particles = c.real("mu_particles", p.mu_particles);
  p.mu_walls = c.real("mu_walls", p.mu_walls);
  p.inertia_number = c.real("inertia_number", p.inertia_number);
  p.eps_q_max = c.real("eps_q_max", p.eps_q_max);
  p.shear_ramp_steps = c.integer("shear_ramp_steps", p.shear_ramp_steps);
  p.time_step = c.real("time_step", p.time_step);
  p.theta = c.real("theta", p.theta);
  p.solver = c.text("solver", p.solver);
  p.fallback_solver = c.text("fallback_solver", p.fallback_solver);
  p.fallback_after = c.integer("fallback_after", p.fallback_after);
  p.fallback_max_iterations = c.integer("fallback_max_iterations", p.fallback_max_iterations);
  p.fallback_try_iterations = c.integer("fallback_try_iterations", p.fallback_try_iterations);
  p.tolerance = c.real("tolerance", p.tolerance);
  p.max_iterations = c.integer("max_iterations", p.max_iterations);
  p.anderson_memory = c.integer("anderson_memory", p.anderson_memory);
  p.threads = c.integer("threads", p.threads);
  p.sweep = c.text("sweep", p.sweep);
  p.alert_fraction = c.real("alert_fraction", p.alert_fraction);
  p.verlet_skin_fraction = c.real("verlet_skin_fraction", p.verlet_skin_fraction);
  p.overlap_correction = c.real("overlap_correction", p.overlap_correction);
  p.overlap_removal = c.text("overlap_removal", p.overlap_removal);
  p.wall_mass_ratio = c.real("wall_mass_ratio", p.wall_mass_ratio);
  p.wall_damping_steps = c.real("wall_damping_steps", p.wall_damping_steps);
  p.wall_damping_reference_steps = c.real("wall_damping_reference_steps", p.wall_damping_reference_steps);
  p.compaction_inertia_number = c.real("compaction_inertia_number", p.compaction_inertia_number);
  p.compaction_kinetic_ratio = c.real("compaction_kinetic_ratio", p.compaction_kinetic_ratio);
  p.compaction_fraction_change = c.real("compaction_fraction_change", p.compaction_fraction_change);
  p.compaction_force_balance = c.real("compaction_force_balance", p.compaction_force_balance);
  p.compaction_check_every = c.integer("compaction_check_every", p.compaction_check_every);
  p.compaction_max_steps = c.integer("compaction_max_steps", p.compaction_max_steps);
  p.series_every = c.integer("series_every", p.series_every);
  p.snapshot_every = c.real("snapshot_every", p.snapshot_every);
  p.checkpoint_every = c.integer("checkpoint_every", p.checkpoint_every);
  p.xdmf = c.integer("xdmf", p.xdmf);
  p.packing = c.text("packing", p.packing);
  if (auto unused = c.unused_keys(); !unused.empty()) throw InputError("unknown parameter '" + unused[0] + "'");
  if (std::string why = p.validate(); !why.empty()) throw InputError(why);
  return p;
}

std::string BiaxialParameters::validate() const {
  std::ostringstream m;
  auto positive = [&](const char* name, double v) {
    if (m.tellp() == 0 && !(v > 0.0)) m << name << " must be > 0 (got " << v << ")";
  };
  if (particles < 1) m << "particles must be >= 1 (got " << particles << ")";
  else if (!(eta >= 0.0 && eta < 1.0)) m << "eta must be in [0, 1) (got " << eta << ")";
  positive("r_min", r_min);
  positive("density", density);
  positive("sigma0", sigma0);
  positive("inertia_number", inertia_number);
  if (m.tellp() == 0 && !(eps_q_max >= 0.0)) m << "eps_q_max must be >= 0 (got " << eps_q_max << ")";
  positive("time_step", time_step);
  positive("tolerance", tolerance);
  positive("alert_fraction", alert_fraction);
  if (m.tellp() == 0 && !(verlet_skin_fraction >= 0.0 && std::isfinite(verlet_skin_fraction)))
    m << "verlet_skin_fraction must be a finite number >= 0 (got " << verlet_skin_fraction << ")";
  positive("wall_mass_ratio", wall_mass_ratio);
  if (m.tellp() == 0 && !(wall_damping_steps >= 0.0 && std::isfinite(wall_damping_steps)))
    m << "wall_damping_steps must be a finite number >= 0 (0: no dashpot; got " << wall_damping_steps << ")";
  if (m.tellp() == 0 && !(wall_damping_reference_steps >= 1.0 && std::isfinite(wall_damping_reference_steps)))
    m << "wall_damping_reference_steps must be a finite number >= 1 (got " << wall_damping_reference_steps << ")";
  positive("compaction_inertia_number", compaction_inertia_number);
  positive("compaction_kinetic_ratio", compaction_kinetic_ratio);
  positive("compaction_fraction_change", compaction_fraction_change);
  positive("compaction_force_balance", compaction_force_balance);
  positive("snapshot_every", snapshot_every);
  if (m.tellp() != 0) return m.str();
  if (!(r_max_ratio >= 1.0)) m << "r_max_ratio must be >= 1 (got " << r_max_ratio << ")";
  else if (!(mu_particles >= 0.0) || !(mu_walls >= 0.0)) m << "mu_particles and mu_walls must be >= 0";
  else if (!(theta >= 0.5 && theta <= 1.0)) m << "theta must be in [0.5, 1] (got " << theta << ")";
  else if (!(overlap_correction >= 0.0 && overlap_correction <= 1.0)) m << "overlap_correction must be in [0, 1]";
  else if (overlap_removal != "velocity" && overlap_removal != "projection")
    m << "overlap_removal must be velocity or projection (got '" << overlap_removal << "')";
  else if (!find_solver(solver)) m << "solver: unknown backend '" << solver << "' (known: " << solver_names() << ")";
  else if (fallback_solver != "none" && !find_solver(fallback_solver))
    m << "fallback_solver: unknown backend '" << fallback_solver << "' (known: none, " << solver_names() << ")";
  else if (max_iterations < 1) m << "max_iterations must be >= 1";
  else if (fallback_after < 0) m << "fallback_after must be >= 0 (0: the fallback only at max_iterations; got " << fallback_after << ")";
  else if (fallback_max_iterations < 1) m << "fallback_max_iterations must be >= 1 (got " << fallback_max_iterations << ")";
  else if (fallback_try_iterations < 1) m << "fallback_try_iterations must be >= 1 (got " << fallback_try_iterations << ")";
  else if (shear_ramp_steps < 0) m << "shear_ramp_steps must be >= 0 (got " << shear_ramp_steps << ")";
  else if (anderson_memory < 0) m << "anderson_memory must be >= 0 (got " << anderson_memory << ")";
  else if (threads < 0) m << "threads must be >= 0 (0: OMP_NUM_THREADS if set, else 1; got " << threads << ")";
  else if (SweepOrder order; !parse_sweep_order(sweep, order))
    m << "sweep: '" << sweep << "' is not one of forward, backward, symmetric, shuffled, coloured, domains";
  else if (compaction_check_every < 1 || compaction_max_steps < 1) m << "compaction_check_every and compaction_max_steps must be >= 1";
  else if (series_every < 1 || checkpoint_every < 1) m << "series_every and checkpoint_every must be >= 1";
  else if (xdmf != 0 && xdmf != 1) m << "xdmf must be 0 or 1 (got " << xdmf << ")";
  return m.str();
}

namespace {

std::string exact(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

double metadata_real(const Metadata& m, const std::string& key, const std::string& path) {
  auto it = m.find(key);
  if (it == m.end()) throw InputError(path + ": checkpoint metadata lacks '" + key + "'");
  return std::strtod(it->second.c_str(), nullptr);
}

// Indices of the four walls, in the order the scene builds them.
// The box's walls by body index; the driver's scenes create them left, bottom, right, top.
using Walls = BoxWalls;

Walls find_walls(const Bodies& b) {
  Walls w;
  std::vector<int> walls;
  for (int k = 0; k < b.size(); ++k)
    if (b.shape[k] == ShapeKind::wall) walls.push_back(k);
  if (walls.size() != 4) throw InputError("the scene must have exactly 4 walls");
  w.left = walls[0];
  w.bottom = walls[1];
  w.right = walls[2];
  w.top = walls[3];
  return w;
}

double particle_area(const Bodies& b) {
  constexpr double pi = 3.14159265358979323846;
  double a = 0.0;
  for (int k = 0; k < b.size(); ++k)
    if (b.shape[k] != ShapeKind::wall) a += pi * b.radius[k] * b.radius[k] + 4.0 * b.radius[k] * b.half_length[k];
  return a;
}

double particle_mass(const Bodies& b) {
  double m = 0.0;
  for (int k = 0; k < b.size(); ++k)
    if (b.shape[k] != ShapeKind::wall) m += b.mass[k];
  return m;
}

double mean_particle_mass(const Bodies& b) {
  int n = 0;
  for (int k = 0; k < b.size(); ++k) n += b.shape[k] != ShapeKind::wall;
  return n ? particle_mass(b) / n : 0.0;
}

}  // namespace

// Deposition, RCR inscription, and the four walls around the pile (paper II.C).
Bodies build_biaxial_scene(const BiaxialParameters& p) {
  DepositionOptions d;
  d.particles = p.particles;
  d.r_min = p.r_min;
  d.r_max_ratio = p.r_max_ratio;
  d.seed = p.seed;
  double width = 0.0;
  const auto disks = deposit_disks(d, &width);
  Bodies b;
  std::mt19937_64 rng(p.seed * 6364136223846793005ULL + 1442695040888963407ULL);
  std::uniform_real_distribution<double> angle(0.0, 3.14159265358979323846);
  double height = 0.0;
  for (const auto& disk : disks) {
    height = std::max(height, disk.y + disk.radius);
    const double theta = angle(rng);
    if (p.eta > 0.0)
      b.add_rcr(disk.x, disk.y, theta, rcr_cap_radius(disk.radius, p.eta), rcr_half_length(disk.radius, p.eta),
                p.density, 0);
    else
      b.add_disk(disk.x, disk.y, disk.radius, p.density, 0);
  }
  const double t = 2.0 * p.r_min;  // wall thickness
  const double wall_mass = p.wall_mass_ratio * mean_particle_mass(b) * std::sqrt(double(p.particles));
  // Inner faces at x = 0, x = width, y = 0, y = height; long enough to stay closed
  // while the box deforms.
  b.add_wall(-0.5 * t, -0.25 * height, -0.5 * t, 1.75 * height, t, wall_mass, 1);          // left
  b.add_wall(-0.25 * width, -0.5 * t, 1.75 * width, -0.5 * t, t, wall_mass, 1);            // bottom
  b.add_wall(width + 0.5 * t, -0.25 * height, width + 0.5 * t, 1.75 * height, t, wall_mass, 1);  // right
  b.add_wall(-0.25 * width, height + 0.5 * t, 1.75 * width, height + 0.5 * t, t, wall_mass, 1);  // top
  return b;
}

StepOptions biaxial_step_options(const BiaxialParameters& p) {
  StepOptions o;
  o.time_step = p.time_step;
  o.theta = p.theta;
  o.gravity_on = false;
  o.detection.alert_distance = p.alert_fraction * p.r_min;
  o.detection.verlet_skin = p.verlet_skin_fraction * p.r_min;
  o.overlap_correction = p.overlap_correction;
  o.overlap_removal = p.overlap_removal == "projection" ? OverlapRemoval::projection : OverlapRemoval::velocity;
  o.solver = p.solver;
  o.fallback_solver = p.fallback_solver == "none" ? std::string() : p.fallback_solver;
  o.fallback_after = p.fallback_after;
  o.fallback_max_iterations = p.fallback_max_iterations;
  o.fallback_try_iterations = p.fallback_try_iterations;
  o.solver_options.tolerance = p.tolerance;
  o.solver_options.max_iterations = p.max_iterations;
  o.solver_options.nsgs.anderson_memory = p.anderson_memory;
  parse_sweep_order(p.sweep, o.solver_options.nsgs.sweep);
  o.threads = p.threads;
  // check_every and nsgs.skip_after: the engine's (time_stepping_solver_options).
  o.friction.set(0, 0, 0.0);
  o.friction.set(0, 1, 0.0);
  o.friction.set(1, 1, 0.0);
  return o;
}

const char* const kPackingKeys[8] = {"particles", "eta", "seed", "r_min", "r_max_ratio", "density", "sigma0",
                                     "wall_mass_ratio"};

std::string resolve_packing(const BiaxialParameters& p) {
  const fs::path given(p.packing);
  const bool file = given.extension() == ".h5";
  const fs::path compacted = file ? given : given / "snapshots" / "compacted.h5";
  const fs::path folder = file ? given.parent_path().parent_path() : given;
  if (file && given.filename() != "compacted.h5")
    throw InputError("packing: " + given.string() + " is not a run's snapshots/compacted.h5 (give the run's folder)");
  if (!fs::is_regular_file(compacted))
    throw InputError("packing: " + compacted.string() +
                     " does not exist (a run's folder: nscd biaxial with eps_q_max = 0 prepares one)");
  const fs::path params = folder / "parameters.toml";
  if (!fs::is_regular_file(params))
    throw InputError("packing: " + params.string() + " does not exist (the parameters the packing was made with)");
  Config source;
  source.read_file(params.string());
  complete_resumed_config(source);
  // The sample's keys, compared as the numbers both runs used.
  auto sample = [](const BiaxialParameters& q) {
    return std::map<std::string, double>{{"particles", q.particles}, {"eta", q.eta}, {"seed", double(q.seed)},
                                         {"r_min", q.r_min}, {"r_max_ratio", q.r_max_ratio}, {"density", q.density},
                                         {"sigma0", q.sigma0}, {"wall_mass_ratio", q.wall_mass_ratio}};
  };
  const std::map<std::string, double> run_values = sample(p);
  BiaxialParameters made;
  try {
    made = BiaxialParameters::from_config(source);
  } catch (const InputError& e) {
    throw InputError("packing: " + params.string() + ": " + e.what());
  }
  const std::map<std::string, double> made_values = sample(made);
  for (const char* key : kPackingKeys)
    if (run_values.at(key) != made_values.at(key)) {
      std::ostringstream m;
      m.precision(15);
      m << "packing: " << folder.string() << " was made with " << key << " = " << made_values.at(key)
        << ", this run has " << key << " = " << run_values.at(key) << " (the sample's parameters must be the packing's)";
      throw InputError(m.str());
    }
  return compacted.string();
}

namespace {

// The stage's name in a checkpoint's metadata ("stage"): the only place where the
// stages are strings, so that the run folders of every version resume.
const char* stage_name(BiaxialStage stage) {
  switch (stage) {
    case BiaxialStage::compaction: return "compaction";
    case BiaxialStage::shear: return "biaxial";
    case BiaxialStage::done: return "done";
  }
  return "done";
}

BiaxialStage stage_from_name(const std::string& name, const std::string& path) {
  for (BiaxialStage stage : {BiaxialStage::compaction, BiaxialStage::shear, BiaxialStage::done})
    if (name == stage_name(stage)) return stage;
  throw InputError(path + ": not a biaxial checkpoint (stage '" + name + "')");
}

// Driver state kept in the checkpoint's metadata (exact decimal forms).
struct DriverState {
  BiaxialStage stage = BiaxialStage::compaction;
  double h0 = 0, l0 = 0;             // box at the end of compaction
  double top_velocity = 0;           // v_y (m/s), downward
  double last_fraction = 0;          // solid fraction at the last compaction check
  long long compaction_steps = 0;
  bool compaction_converged = false;
  int next_snapshot = 0;             // index of the next eps_q snapshot
  long long shear_start_step = 0;    // step index at the end of the compaction
  WallLoadSums interval_loads;       // the wall loads of the shear steps since the last series row
  double right_reference_velocity = 0;  // ShearDrive::reference_velocity (m/s)
};

Metadata to_metadata(const DriverState& s) {
  return {{"stage", stage_name(s.stage)},
          {"h0", exact(s.h0)},
          {"l0", exact(s.l0)},
          {"top_velocity", exact(s.top_velocity)},
          {"last_fraction", exact(s.last_fraction)},
          {"compaction_steps", std::to_string(s.compaction_steps)},
          {"compaction_converged", s.compaction_converged ? "1" : "0"},
          {"next_snapshot", std::to_string(s.next_snapshot)},
          {"shear_start_step", std::to_string(s.shear_start_step)},
          {"interval_load_left", exact(s.interval_loads.left)},
          {"interval_load_bottom", exact(s.interval_loads.bottom)},
          {"interval_load_right", exact(s.interval_loads.right)},
          {"interval_load_top", exact(s.interval_loads.top)},
          {"interval_load_nominal", exact(s.interval_loads.lateral_nominal)},
          {"interval_load_steps", std::to_string(s.interval_loads.steps)},
          {"right_reference_velocity", exact(s.right_reference_velocity)}};
}

DriverState from_metadata(const Metadata& m, const std::string& path) {
  DriverState s;
  auto it = m.find("stage");
  if (it == m.end()) throw InputError(path + ": not a biaxial checkpoint (no stage)");
  s.stage = stage_from_name(it->second, path);
  s.h0 = metadata_real(m, "h0", path);
  s.l0 = metadata_real(m, "l0", path);
  s.top_velocity = metadata_real(m, "top_velocity", path);
  s.last_fraction = metadata_real(m, "last_fraction", path);
  s.compaction_steps = static_cast<long long>(metadata_real(m, "compaction_steps", path));
  s.compaction_converged = metadata_real(m, "compaction_converged", path) != 0.0;
  s.next_snapshot = static_cast<int>(metadata_real(m, "next_snapshot", path));
  // Checkpoints written before the ramp existed: their shear started without one.
  s.shear_start_step = m.count("shear_start_step") ? static_cast<long long>(metadata_real(m, "shear_start_step", path)) : 0;
  // Checkpoints written before the interval loads existed: the interval starts again.
  if (m.count("interval_load_steps")) {
    s.interval_loads.left = metadata_real(m, "interval_load_left", path);
    s.interval_loads.bottom = metadata_real(m, "interval_load_bottom", path);
    s.interval_loads.right = metadata_real(m, "interval_load_right", path);
    s.interval_loads.top = metadata_real(m, "interval_load_top", path);
    s.interval_loads.lateral_nominal = metadata_real(m, "interval_load_nominal", path);
    s.interval_loads.steps = static_cast<long long>(metadata_real(m, "interval_load_steps", path));
  }
  // Checkpoints written before the wall's dashpot existed had none: its reference starts at 0.
  if (m.count("right_reference_velocity")) s.right_reference_velocity = metadata_real(m, "right_reference_velocity", path);
  return s;
}

const char* kSeriesHeader =
    "step,time,eps_1,eps_2,eps_q,eps_p,q_over_p,p,q,solid_fraction,z,floating_fraction,inertia_number,contacts,"
    "sliding_fraction,k_cc,k_cs,k_ss,iterations,error,max_penetration,"
    // The quasi-static check (experiments/granular/quasi_static.hpp): each wall's load over its
    // nominal load, the Love-Weber stress over sigma0 and over the wall stresses, E_kin /
    // (p V); the solver steps whose status is not converged since the previous row and
    // since the start of the shear, and the largest error among those since the previous row;
    // each wall's mean load over the steps since the previous row over its mean nominal load
    // (WallLoadSums: what a load cell reads).
    "left_load_ratio,bottom_load_ratio,right_load_ratio,top_load_ratio,sigma_xx_over_sigma0,sigma_xx_over_wall,"
    "sigma_yy_over_wall,kinetic_over_pV,unconverged_steps,unconverged_total,unconverged_error_max,"
    "left_load_ratio_interval,bottom_load_ratio_interval,right_load_ratio_interval,top_load_ratio_interval";

// Solver steps whose status is not converged, and the largest error among them.
struct UnconvergedSteps {
  long long count = 0;
  double worst_error = 0.0;
  void add(SolverStatus status, double error) {
    if (status == SolverStatus::converged) return;
    ++count;
    worst_error = std::max(worst_error, error);
  }
};

class Series {
 public:
  void add(const std::string& row, long long step) {
    rows_.push_back(row);
    steps_.push_back(step);
  }
  long long last_step(long long otherwise) const { return steps_.empty() ? otherwise : steps_.back(); }
  void truncate_after(long long step) {
    while (!steps_.empty() && steps_.back() > step) {
      steps_.pop_back();
      rows_.pop_back();
    }
  }
  std::string csv() const {
    std::string out = std::string(kSeriesHeader) + "\n";
    for (const auto& r : rows_) out += r + "\n";
    return out;
  }
  void read(const std::string& path) {
    std::ifstream in(path);
    std::string line;
    if (!std::getline(in, line)) return;
    while (std::getline(in, line))
      if (!line.empty()) add(line, std::atoll(line.c_str()));
  }

 private:
  std::vector<std::string> rows_;
  std::vector<long long> steps_;
};

}  // namespace

ShearDrive shear_drive(const Simulation& simulation, const Metadata& metadata, const std::string& path) {
  const DriverState state = from_metadata(metadata, path);
  if (state.stage != BiaxialStage::shear && state.stage != BiaxialStage::done)
    throw InputError(path + ": the packing is not compacted yet (stage " + stage_name(state.stage) + ")");
  const Walls walls = find_walls(simulation.bodies());
  return {walls.right, walls.top, state.top_velocity, state.shear_start_step, state.right_reference_velocity};
}

// Right wall: sigma0 times the current height (if its x is free); top wall: its imposed
// velocity, ramped as (k + 1) / shear_ramp_steps over the first shear steps k.
void drive_shear_walls(const BiaxialParameters& p, const ShearDrive& drive, Simulation& simulation) {
  Bodies& bodies = simulation.bodies();
  if (bodies.control[drive.right][0] == DofControl::free) {
    // The dashpot -c (v - v_ref) as damping c and the force c v_ref (Bodies::damping).
    const double c = p.wall_damping_steps > 0.0
                         ? particle_mass(bodies) / (p.wall_damping_steps * p.time_step)
                         : 0.0;
    bodies.damping[drive.right][0] = c;
    bodies.dof_value[drive.right][0] = -p.sigma0 * box_inner_faces(bodies).height() + c * drive.reference_velocity;
  }
  const long long k = simulation.step_index() - drive.start_step;
  const double ramp =
      p.shear_ramp_steps > 0 && k < p.shear_ramp_steps ? double(k + 1) / double(p.shear_ramp_steps) : 1.0;
  bodies.dof_value[drive.top][1] = -drive.top_velocity * ramp;
  bodies.vy[drive.top] = -drive.top_velocity * ramp;
}

void advance_shear_drive(const BiaxialParameters& p, ShearDrive& drive, const Simulation& simulation) {
  if (!(p.wall_damping_steps > 0.0)) return;
  drive.reference_velocity += (simulation.bodies().vx[drive.right] - drive.reference_velocity) /
                              p.wall_damping_reference_steps;
}

namespace {

using Clock = std::chrono::steady_clock;

// One run of the test in its folder: the state the stages share, and the stages
// (compaction, then the shear), each a member function that ends by moving the state
// to the next stage and writing a checkpoint.
class BiaxialRun {
 public:
  BiaxialRun(const BiaxialParameters& p, const std::string& folder, bool resume,
             const std::function<void(const BiaxialProgress&)>& progress, const BiaxialExtras& extras)
      : p_(p), dir_(folder), checkpoint_(dir_ / "checkpoint.h5"), progress_(progress), extras_(extras) {
    fs::create_directories(dir_ / "snapshots");
    const bool from_packing = !resume && !p_.packing.empty();
    if (resume)
      open_checkpoint();
    else if (from_packing)
      open_packing();
    else
      sim_ = std::make_unique<Simulation>(build_biaxial_scene(p_), biaxial_step_options(p_));
    walls_ = find_walls(sim_->bodies());
    area_particles_ = particle_area(sim_->bodies());
    m_mean_ = mean_particle_mass(sim_->bodies());
    analysis_options_.friction = p_.mu_particles;
    start_step_ = sim_->step_index();
    if (from_packing) start_shear_from_packing();
  }

  // The remaining stages, in order, from the one the run is in.
  BiaxialResult run() {
    if (state_.stage == BiaxialStage::compaction) {
      compact();
      start_shear();
    }
    if (state_.stage == BiaxialStage::shear) shear();
    BiaxialResult result;
    result.steps = sim_->step_index() - start_step_;
    result.seconds = std::chrono::duration<double>(Clock::now() - wall_start_).count();
    result.compaction_converged = state_.compaction_converged;
    return result;
  }

 private:
  void open_checkpoint();
  // A snapshot read through BiaxialExtras::guard_read when the caller gives one.
  Snapshot read_guarded(const std::string& path) const {
    std::optional<Snapshot> read;
    if (extras_.guard_read)
      extras_.guard_read(path, [&] { read.emplace(read_snapshot(path)); });
    else
      read.emplace(read_snapshot(path));
    return std::move(*read);
  }
  // A new run on another run's compacted packing (BiaxialParameters::packing): its state,
  // then this run's shear settings on it (the straight run's start_shear from there on).
  void open_packing();
  void start_shear_from_packing();
  // The shear's step options: the run's numerics with the shear's friction.
  StepOptions shear_step_options() const {
    StepOptions o = biaxial_step_options(p_);
    o.friction.set(0, 0, p_.mu_particles);
    o.friction.set(0, 1, p_.mu_walls);
    return o;
  }
  double shear_top_velocity(double h0) const {
    const double strain_rate = p_.inertia_number / std::sqrt(m_mean_ / p_.sigma0);  // I = epsdot sqrt(m / p)
    return strain_rate * h0;
  }
  // Stage compaction: until the packing is at rest under sigma0 (or the step limit).
  void compact();
  void approach_walls();
  void push_walls();
  void release_loaded_walls(BodyForces& forces);
  ShearDrive shear_drive_of_state() const {
    return {walls_.right, walls_.top, state_.top_velocity, state_.shear_start_step, state_.right_reference_velocity};
  }
  bool compaction_check(BodyForces& forces);
  // Compaction -> shear: the reference box, v_y, the shear's friction, compacted.h5.
  void start_shear();
  // Stage shear: until eps_q_max, sampling the series and writing the snapshots.
  void shear();
  // Where this process's shear began (a resumed run: at the checkpoint), for the rates of
  // the progress line.
  struct ProgressOrigin {
    Clock::time_point time;
    long long step = 0;
    double eps_q = 0.0;
  };
  void sample_series(const StepReport& r, const BoxGeometry& b, const Strains& e, const ProgressOrigin& origin);
  void write_due_snapshots(double eps_q);

  BoxGeometry box() const { return box_inner_faces(sim_->bodies()); }
  void report_progress(const BiaxialProgress& pr) const {
    if (progress_) progress_(pr);
  }
  // The step's local problem as FCLIB, for the steps asked for (BiaxialExtras).
  void dump_if_asked() {
    const long long n = sim_->step_index();
    if (std::find(extras_.dump_steps.begin(), extras_.dump_steps.end(), n) == extras_.dump_steps.end()) return;
    fs::create_directories(dir_ / "dumps");
    sim_->dump_step((dir_ / "dumps" / ("step_" + std::to_string(n) + ".hdf5")).string());
  }
  void write_checkpoint() {
    write_text_atomically<InputError>((dir_ / "series.csv").string(), series_.csv());
    write_snapshot(checkpoint_.string(), *sim_, to_metadata(state_));
  }
  // A snapshot of snapshots/, with its XDMF description beside it (experiments/granular/xdmf.hpp).
  void write_snapshot_files(const std::string& path) {
    write_snapshot(path, *sim_, to_metadata(state_));
    if (p_.xdmf) write_xdmf(path, *sim_);
  }

  const BiaxialParameters& p_;
  const fs::path dir_, checkpoint_;
  const std::function<void(const BiaxialProgress&)>& progress_;
  const BiaxialExtras& extras_;
  const Clock::time_point wall_start_ = Clock::now();
  Clock::time_point last_report_ = wall_start_;
  DriverState state_;
  Series series_;
  std::unique_ptr<Simulation> sim_;
  Walls walls_;
  double area_particles_ = 0.0, m_mean_ = 0.0;
  AnalysisOptions analysis_options_;
  long long start_step_ = 0;
  // Unconverged solver steps of the shear, and since the last series row.
  UnconvergedSteps unconverged_total_, unconverged_interval_;
};

void BiaxialRun::open_checkpoint() {
  Snapshot snap = read_guarded(checkpoint_.string());
  state_ = from_metadata(snap.metadata, checkpoint_.string());
  sim_ = std::make_unique<Simulation>(std::move(snap.simulation));
  StepOptions options = sim_->options();  // threads are not in a checkpoint: this run's
  options.threads = p_.threads;
  sim_->set_options(options);
  series_.read((dir_ / "series.csv").string());
  series_.truncate_after(sim_->step_index());
}

void BiaxialRun::open_packing() {
  const std::string path = resolve_packing(p_);
  Snapshot read = read_guarded(path);
  state_ = from_metadata(read.metadata, path);
  if (state_.stage != BiaxialStage::shear || state_.next_snapshot != 0)
    throw InputError("packing: " + path + " is not a compacted packing (a run's snapshots/compacted.h5)");
  sim_ = std::make_unique<Simulation>(std::move(read.simulation));
}

// As start_shear, from the packing's state at the end of its compaction: this run's
// options and v_y (from its inertia number), the packing's box, clock and warm start.
void BiaxialRun::start_shear_from_packing() {
  sim_->set_options(shear_step_options());
  state_.top_velocity = shear_top_velocity(state_.h0);
  state_.right_reference_velocity = sim_->bodies().vx[walls_.right];
  drive_shear_walls(p_, shear_drive_of_state(), *sim_);
  write_snapshot_files((dir_ / "snapshots" / "compacted.h5").string());
  write_checkpoint();
}

// Approach: the right and top walls move inwards at a constant speed (inertia number
// compaction_inertia_number) until the particles push back on each with sigma0 times
// its length; from then on the wall is pushed by that force. A stress applied to the
// loose deposit at once would slam the walls into it (the RCR inscribed in the
// deposited disks leave it very loose at large eta).
void BiaxialRun::approach_walls() {
  Bodies& bodies = sim_->bodies();
  const BoxGeometry b = box();
  const double rate = p_.compaction_inertia_number / std::sqrt(m_mean_ / p_.sigma0);
  bodies.control[walls_.right][0] = DofControl::velocity;
  bodies.dof_value[walls_.right][0] = -rate * b.width();
  bodies.control[walls_.top][1] = DofControl::velocity;
  bodies.dof_value[walls_.top][1] = -rate * b.height();
}

// Compaction: the right and top walls pushed by sigma0 times the length of the face they load.
void BiaxialRun::push_walls() {
  const BoxGeometry b = box();
  Bodies& bodies = sim_->bodies();
  if (bodies.control[walls_.right][0] == DofControl::free) bodies.dof_value[walls_.right][0] = -p_.sigma0 * b.height();
  if (bodies.control[walls_.top][1] == DofControl::free) bodies.dof_value[walls_.top][1] = -p_.sigma0 * b.width();
}

// A wall still approaching is pushed by a force from the step on which the particles
// load it with sigma0 times its length.
void BiaxialRun::release_loaded_walls(BodyForces& forces) {
  Bodies& bodies = sim_->bodies();
  const BoxGeometry b = box();
  sim_->contact_forces(forces);
  if (bodies.control[walls_.right][0] == DofControl::velocity && forces.fx[walls_.right] >= p_.sigma0 * b.height())
    bodies.control[walls_.right][0] = DofControl::free;
  if (bodies.control[walls_.top][1] == DofControl::velocity && forces.fy[walls_.top] >= p_.sigma0 * b.width())
    bodies.control[walls_.top][1] = DofControl::free;
}

// True when the compaction ends: both walls pushed, E_kin < compaction_kinetic_ratio
// sigma0 V, the solid fraction steady and the pushed walls' forces balanced (or the
// step limit reached).
bool BiaxialRun::compaction_check(BodyForces& forces) {
  const BoxGeometry b = box();
  const double nu = area_particles_ / b.area();
  sim_->contact_forces(forces);
  const double top_force = forces.fy[walls_.top], right_force = forces.fx[walls_.right];
  // Particles push the top wall up and the right wall to the right.
  const double top_balance = std::abs(top_force - p_.sigma0 * b.width()) / (p_.sigma0 * b.width());
  const double right_balance = std::abs(right_force - p_.sigma0 * b.height()) / (p_.sigma0 * b.height());
  const double ek = kinetic_energy(sim_->bodies());
  const double fraction_change = std::abs(nu - state_.last_fraction) / nu;
  const bool steady = state_.last_fraction > 0.0 && fraction_change <= p_.compaction_fraction_change;
  state_.last_fraction = nu;
  const bool pushed = sim_->bodies().control[walls_.right][0] == DofControl::free &&
                      sim_->bodies().control[walls_.top][1] == DofControl::free;
  const bool done = pushed && ek < p_.compaction_kinetic_ratio * p_.sigma0 * b.area() && steady &&
                    top_balance < p_.compaction_force_balance && right_balance < p_.compaction_force_balance;
  if (std::getenv("NSCD_DEBUG_COMPACTION"))
    std::fprintf(stderr, "\n[compaction check] step %lld pushed %d ek/(s0 V) %.2e dnu %.2e top %.2e right %.2e\n",
                 sim_->step_index(), pushed, ek / (p_.sigma0 * b.area()), fraction_change, top_balance, right_balance);
  BiaxialProgress pr;
  pr.stage = BiaxialStage::compaction;
  pr.step = sim_->step_index();
  pr.solid_fraction = nu;
  report_progress(pr);
  if (!done && state_.compaction_steps < p_.compaction_max_steps) return false;
  state_.compaction_converged = done;
  return true;
}

void BiaxialRun::compact() {
  if (state_.compaction_steps == 0) approach_walls();
  BodyForces forces;
  while (true) {
    push_walls();
    sim_->step();
    dump_if_asked();
    ++state_.compaction_steps;
    release_loaded_walls(forces);
    if (state_.compaction_steps % p_.compaction_check_every == 0 || state_.compaction_steps >= p_.compaction_max_steps)
      if (compaction_check(forces)) break;
    if (sim_->step_index() % p_.checkpoint_every == 0) write_checkpoint();
  }
}

// Start of the biaxial test: the reference box, v_y from the target inertia number.
void BiaxialRun::start_shear() {
  const BoxGeometry b = box();
  state_.h0 = b.height();
  state_.l0 = b.width();
  state_.top_velocity = shear_top_velocity(state_.h0);
  state_.stage = BiaxialStage::shear;
  state_.next_snapshot = 0;
  state_.shear_start_step = sim_->step_index();
  sim_->set_options(shear_step_options());
  sim_->bodies().control[walls_.top][1] = DofControl::velocity;
  state_.right_reference_velocity = sim_->bodies().vx[walls_.right];
  drive_shear_walls(p_, shear_drive_of_state(), *sim_);
  write_snapshot_files((dir_ / "snapshots" / "compacted.h5").string());
  write_checkpoint();
}

// One row of series.csv (kSeriesHeader), and a progress report every 2 s.
void BiaxialRun::sample_series(const StepReport& r, const BoxGeometry& b, const Strains& e,
                               const ProgressOrigin& origin) {
  const PackingAnalysis a = analyze_packing(sim_->bodies(), sim_->contacts(), p_.time_step, b, analysis_options_);
  double penetration = 0.0;
  for (double g : sim_->contacts().gap) penetration = std::max(penetration, -g);
  const double strain_rate = state_.top_velocity / b.height();
  const double inertia = a.stress.p > 0.0 ? strain_rate * std::sqrt(m_mean_ / a.stress.p) : 0.0;
  std::ostringstream row;
  row.precision(10);
  row << sim_->step_index() << ',' << sim_->time() << ',' << e.eps_1 << ',' << e.eps_2 << ',' << e.eps_q << ','
      << e.eps_p << ',' << a.q_over_p << ',' << a.stress.p << ',' << a.stress.q << ',' << a.solid_fraction << ','
      << a.connectivity.z << ',' << a.connectivity.floating_fraction << ',' << inertia << ',' << a.grouped_contacts
      << ',' << a.sliding_fraction << ',' << a.types[0].k << ',' << a.types[1].k << ',' << a.types[2].k << ','
      << r.iterations() << ',' << r.solver.error << ',' << penetration / p_.r_min;
  const QuasiStaticSample check = quasi_static_sample(sim_->bodies(), sim_->contacts(), p_.time_step, a.stress, p_.sigma0);
  for (double ratio : check.wall_ratio) row << ',' << ratio;
  row << ',' << check.sigma_xx_over_sigma0 << ',' << check.sigma_xx_over_wall << ',' << check.sigma_yy_over_wall << ','
      << check.kinetic_over_pV << ',' << unconverged_interval_.count << ',' << unconverged_total_.count << ','
      << unconverged_interval_.worst_error;
  for (double ratio : state_.interval_loads.ratios()) row << ',' << ratio;
  unconverged_interval_ = {};
  state_.interval_loads = {};
  series_.add(row.str(), sim_->step_index());
  const auto now = Clock::now();
  if (std::chrono::duration<double>(now - last_report_).count() <= 2.0 && e.eps_q < p_.eps_q_max) return;
  last_report_ = now;
  BiaxialProgress pr;
  pr.stage = BiaxialStage::shear;
  pr.step = sim_->step_index();
  pr.eps_q = e.eps_q;
  pr.q_over_p = a.q_over_p;
  pr.solid_fraction = a.solid_fraction;
  pr.inertia_number = inertia;
  const double elapsed = std::chrono::duration<double>(now - origin.time).count();
  const double steps = double(sim_->step_index() - origin.step);
  const double strain_done = e.eps_q - origin.eps_q;  // by this process (not what a resumed run inherited)
  pr.steps_per_second = elapsed > 0 ? steps / elapsed : 0.0;
  pr.eta_seconds = strain_done > 0 && elapsed > 0 ? elapsed * (p_.eps_q_max - e.eps_q) / strain_done : 0.0;
  report_progress(pr);
}

// The snapshots at every snapshot_every of eps_q passed, and the last one at eps_q_max.
void BiaxialRun::write_due_snapshots(double eps_q) {
  while (eps_q >= (state_.next_snapshot + 1) * p_.snapshot_every - 1e-12 || eps_q >= p_.eps_q_max) {
    char name[64];
    std::snprintf(name, sizeof name, "eps_q_%.4f.h5", std::min(eps_q, (state_.next_snapshot + 1) * p_.snapshot_every));
    ++state_.next_snapshot;
    write_snapshot_files((dir_ / "snapshots" / name).string());
    if (eps_q >= p_.eps_q_max) break;
  }
}

void BiaxialRun::shear() {
  const BoxGeometry box0{0.0, state_.l0, 0.0, state_.h0};
  double eps_q = strains(box(), box0).eps_q;
  const ProgressOrigin origin{Clock::now(), sim_->step_index(), eps_q};
  ShearDrive drive = shear_drive_of_state();
  // Unconverged steps of the shear and since the last series row, from the step history
  // (entry k is step k + 1), so that a resumed run counts what the straight one does.
  const StepHistory& history = sim_->history();
  const long long last_row = std::max(series_.last_step(state_.shear_start_step), state_.shear_start_step);
  for (long long k = state_.shear_start_step; k < history.size(); ++k) {
    unconverged_total_.add(history.status[k], history.error[k]);
    if (k >= last_row) unconverged_interval_.add(history.status[k], history.error[k]);
  }
  while (eps_q < p_.eps_q_max) {
    drive_shear_walls(p_, drive, *sim_);
    const StepReport r = sim_->step();
    advance_shear_drive(p_, drive, *sim_);
    state_.right_reference_velocity = drive.reference_velocity;
    unconverged_total_.add(r.solver.status, r.solver.error);
    unconverged_interval_.add(r.solver.status, r.solver.error);
    dump_if_asked();
    const BoxGeometry b = box();
    state_.interval_loads.add(wall_loads(sim_->contacts(), p_.time_step, walls_), p_.sigma0 * b.height());
    const Strains e = strains(b, box0);
    eps_q = e.eps_q;
    if (sim_->step_index() % p_.series_every == 0 || eps_q >= p_.eps_q_max)
      sample_series(r, b, e, origin);
    write_due_snapshots(eps_q);
    if (sim_->step_index() % p_.checkpoint_every == 0) write_checkpoint();
  }
  state_.stage = BiaxialStage::done;
  write_checkpoint();
}

}  // namespace

BiaxialResult run_biaxial(const BiaxialParameters& p, const std::string& folder, bool resume,
                          const std::function<void(const BiaxialProgress&)>& progress,
                          const BiaxialExtras& extras) {
  return BiaxialRun(p, folder, resume, progress, extras).run();
}

}  // namespace nscd
