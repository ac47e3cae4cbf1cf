// The biaxial test driver (see biaxial.hpp for the protocol and the folder layout).

#include "experiments/granular/biaxial.hpp"

#include "contact/snapshot.hpp"
#include "contact/stepper.hpp"
#include "experiments/granular/analysis.hpp"
#include "experiments/granular/biaxial_summary.hpp"
#include "experiments/cli/cli.hpp"
#include "experiments/granular/deposition.hpp"
#include "experiments/granular/quasi_static.hpp"
#include "experiments/granular/xdmf.hpp"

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

BiaxialParameters BiaxialParameters::from_config(Config& c) {
  BiaxialParameters p;
  p.preset = c.text("preset", "quick");
  if (p.preset == "quick") {
    p.particles = 400;
    p.eps_q_max = 0.15;
  } else if (p.preset == "small") {
    p.particles = 2000;
    p.eps_q_max = 0.4;
  } else if (p.preset == "paper") {
    p.particles = 13000;
    p.eps_q_max = 0.4;
    p.anderson_memory = 0;  // plain sweeps are faster at this size (BiaxialParameters)
  } else {
    throw cli::UsageError("preset: '" + p.preset + "' is not one of quick, small, paper");
  }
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
  p.tolerance = c.real("tolerance", p.tolerance);
  p.max_iterations = c.integer("max_iterations", p.max_iterations);
  p.anderson_memory = c.integer("anderson_memory", p.anderson_memory);
  p.alert_fraction = c.real("alert_fraction", p.alert_fraction);
  p.overlap_correction = c.real("overlap_correction", p.overlap_correction);
  p.wall_mass_ratio = c.real("wall_mass_ratio", p.wall_mass_ratio);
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
  if (auto unused = c.unused_keys(); !unused.empty()) throw cli::UsageError("unknown parameter '" + unused[0] + "'");
  if (std::string why = p.validate(); !why.empty()) throw cli::UsageError(why);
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
  positive("wall_mass_ratio", wall_mass_ratio);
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
  else if (!find_solver(solver)) m << "solver: unknown backend '" << solver << "' (known: " << solver_names() << ")";
  else if (fallback_solver != "none" && !find_solver(fallback_solver))
    m << "fallback_solver: unknown backend '" << fallback_solver << "' (known: none, " << solver_names() << ")";
  else if (max_iterations < 1) m << "max_iterations must be >= 1";
  else if (shear_ramp_steps < 0) m << "shear_ramp_steps must be >= 0 (got " << shear_ramp_steps << ")";
  else if (anderson_memory < 0) m << "anderson_memory must be >= 0 (got " << anderson_memory << ")";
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
  if (it == m.end()) throw cli::UsageError(path + ": checkpoint metadata lacks '" + key + "'");
  return std::strtod(it->second.c_str(), nullptr);
}

// Indices of the four walls, in the order the scene builds them.
struct Walls {
  int left = -1, bottom = -1, right = -1, top = -1;
};

Walls find_walls(const Bodies& b) {
  Walls w;
  std::vector<int> walls;
  for (int k = 0; k < b.size(); ++k)
    if (b.shape[k] == ShapeKind::wall) walls.push_back(k);
  if (walls.size() != 4) throw cli::UsageError("the scene must have exactly 4 walls");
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

double mean_particle_mass(const Bodies& b) {
  double m = 0.0;
  int n = 0;
  for (int k = 0; k < b.size(); ++k)
    if (b.shape[k] != ShapeKind::wall) {
      m += b.mass[k];
      ++n;
    }
  return n ? m / n : 0.0;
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
  o.overlap_correction = p.overlap_correction;
  o.solver = p.solver;
  o.fallback_solver = p.fallback_solver == "none" ? std::string() : p.fallback_solver;
  o.solver_options.tolerance = p.tolerance;
  o.solver_options.max_iterations = p.max_iterations;
  o.solver_options.nsgs.anderson_memory = p.anderson_memory;
  // check_every and nsgs.skip_after: the engine's (time_stepping_solver_options).
  o.friction.set(0, 0, 0.0);
  o.friction.set(0, 1, 0.0);
  o.friction.set(1, 1, 0.0);
  return o;
}

namespace {

// Driver state kept in the checkpoint's metadata (exact decimal forms).
struct DriverState {
  std::string stage = "compaction";  // compaction | biaxial | done
  double h0 = 0, l0 = 0;             // box at the end of compaction
  double top_velocity = 0;           // v_y (m/s), downward
  double last_fraction = 0;          // solid fraction at the last compaction check
  long long compaction_steps = 0;
  bool compaction_converged = false;
  int next_snapshot = 0;             // index of the next eps_q snapshot
  long long shear_start_step = 0;    // step index at the end of the compaction
};

Metadata to_metadata(const DriverState& s) {
  return {{"stage", s.stage},
          {"h0", exact(s.h0)},
          {"l0", exact(s.l0)},
          {"top_velocity", exact(s.top_velocity)},
          {"last_fraction", exact(s.last_fraction)},
          {"compaction_steps", std::to_string(s.compaction_steps)},
          {"compaction_converged", s.compaction_converged ? "1" : "0"},
          {"next_snapshot", std::to_string(s.next_snapshot)},
          {"shear_start_step", std::to_string(s.shear_start_step)}};
}

DriverState from_metadata(const Metadata& m, const std::string& path) {
  DriverState s;
  auto it = m.find("stage");
  if (it == m.end()) throw cli::UsageError(path + ": not a biaxial checkpoint (no stage)");
  s.stage = it->second;
  s.h0 = metadata_real(m, "h0", path);
  s.l0 = metadata_real(m, "l0", path);
  s.top_velocity = metadata_real(m, "top_velocity", path);
  s.last_fraction = metadata_real(m, "last_fraction", path);
  s.compaction_steps = static_cast<long long>(metadata_real(m, "compaction_steps", path));
  s.compaction_converged = metadata_real(m, "compaction_converged", path) != 0.0;
  s.next_snapshot = static_cast<int>(metadata_real(m, "next_snapshot", path));
  // Checkpoints written before the ramp existed: their shear started without one.
  s.shear_start_step = m.count("shear_start_step") ? static_cast<long long>(metadata_real(m, "shear_start_step", path)) : 0;
  return s;
}

const char* kSeriesHeader =
    "step,time,eps_1,eps_2,eps_q,eps_p,q_over_p,p,q,solid_fraction,z,floating_fraction,inertia_number,contacts,"
    "sliding_fraction,k_cc,k_cs,k_ss,iterations,error,max_penetration,"
    // The quasi-static check (experiments/granular/quasi_static.hpp): each wall's load over its
    // nominal load, the Love-Weber stress over sigma0 and over the wall stresses, E_kin /
    // (p V); the solver steps whose status is not converged since the previous row and
    // since the start of the shear, and the largest error among those since the previous row.
    "left_load_ratio,bottom_load_ratio,right_load_ratio,top_load_ratio,sigma_xx_over_sigma0,sigma_xx_over_wall,"
    "sigma_yy_over_wall,kinetic_over_pV,unconverged_steps,unconverged_total,unconverged_error_max";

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
  if (state.stage != "biaxial" && state.stage != "done")
    throw cli::UsageError(path + ": the packing is not compacted yet (stage " + state.stage + ")");
  const Walls walls = find_walls(simulation.bodies());
  return {walls.right, walls.top, state.top_velocity, state.shear_start_step};
}

// Right wall: sigma0 times the current height (if its x is free); top wall: its imposed
// velocity, ramped as (k + 1) / shear_ramp_steps over the first shear steps k.
void drive_shear_walls(const BiaxialParameters& p, const ShearDrive& drive, Simulation& simulation) {
  Bodies& bodies = simulation.bodies();
  if (bodies.control[drive.right][0] == DofControl::free)
    bodies.dof_value[drive.right][0] = -p.sigma0 * box_inner_faces(bodies).height();
  const long long k = simulation.step_index() - drive.start_step;
  const double ramp =
      p.shear_ramp_steps > 0 && k < p.shear_ramp_steps ? double(k + 1) / double(p.shear_ramp_steps) : 1.0;
  bodies.dof_value[drive.top][1] = -drive.top_velocity * ramp;
  bodies.vy[drive.top] = -drive.top_velocity * ramp;
}

BiaxialResult run_biaxial(const BiaxialParameters& p, const std::string& folder, bool resume,
                          const std::function<void(const BiaxialProgress&)>& progress,
                          const BiaxialExtras& extras) {
  using Clock = std::chrono::steady_clock;
  const auto wall_start = Clock::now();
  const fs::path dir(folder);
  const fs::path checkpoint = dir / "checkpoint.h5";
  fs::create_directories(dir / "snapshots");

  DriverState state;
  Series series;
  std::unique_ptr<Simulation> sim;
  // The step's local problem as FCLIB, for the steps asked for (BiaxialExtras).
  auto dump_if_asked = [&] {
    const long long n = sim->step_index();
    if (std::find(extras.dump_steps.begin(), extras.dump_steps.end(), n) == extras.dump_steps.end()) return;
    fs::create_directories(dir / "dumps");
    sim->dump_step((dir / "dumps" / ("step_" + std::to_string(n) + ".hdf5")).string());
  };
  if (resume) {
    std::optional<Snapshot> read;
    cli::guard_hdf5_read(checkpoint.string(), [&] { read.emplace(read_snapshot(checkpoint.string())); });
    Snapshot& snap = *read;
    state = from_metadata(snap.metadata, checkpoint.string());
    sim = std::make_unique<Simulation>(std::move(snap.simulation));
    series.read((dir / "series.csv").string());
    series.truncate_after(sim->step_index());
  } else {
    sim = std::make_unique<Simulation>(build_biaxial_scene(p), biaxial_step_options(p));
  }
  const Walls walls = find_walls(sim->bodies());
  const double area_particles = particle_area(sim->bodies());
  const double m_mean = mean_particle_mass(sim->bodies());
  AnalysisOptions analysis_options;
  analysis_options.friction = p.mu_particles;

  auto write_checkpoint = [&]() {
    cli::write_text_atomically((dir / "series.csv").string(), series.csv());
    write_snapshot(checkpoint.string(), *sim, to_metadata(state));
  };
  // A snapshot of snapshots/, with its XDMF description beside it (experiments/granular/xdmf.hpp).
  auto write_snapshot_files = [&](const std::string& path) {
    write_snapshot(path, *sim, to_metadata(state));
    if (p.xdmf) write_xdmf(path, *sim);
  };
  auto box = [&]() { return box_inner_faces(sim->bodies()); };
  // Pushed walls: the force sigma0 times the current length of the face they load.
  // Compaction: the right and top walls pushed by sigma0 times the length of the face they load.
  auto push_walls = [&] {
    const BoxGeometry b = box();
    Bodies& bodies = sim->bodies();
    if (bodies.control[walls.right][0] == DofControl::free) bodies.dof_value[walls.right][0] = -p.sigma0 * b.height();
    if (bodies.control[walls.top][1] == DofControl::free) bodies.dof_value[walls.top][1] = -p.sigma0 * b.width();
  };
  auto report_progress = [&](BiaxialProgress pr) {
    if (progress) progress(pr);
  };
  auto last_report = Clock::now();
  const long long start_step = sim->step_index();

  // ---------------------------------------------------------------- compaction
  if (state.stage == "compaction") {
    // Approach: the right and top walls move inwards at a constant speed (inertia number
    // compaction_inertia_number) until the particles push back on each with sigma0 times
    // its length; from then on the wall is pushed by that force. A stress applied to the
    // loose deposit at once would slam the walls into it (the RCR inscribed in the
    // deposited disks leave it very loose at large eta).
    if (state.compaction_steps == 0) {
      Bodies& bodies = sim->bodies();
      const BoxGeometry b = box();
      const double rate = p.compaction_inertia_number / std::sqrt(m_mean / p.sigma0);
      bodies.control[walls.right][0] = DofControl::velocity;
      bodies.dof_value[walls.right][0] = -rate * b.width();
      bodies.control[walls.top][1] = DofControl::velocity;
      bodies.dof_value[walls.top][1] = -rate * b.height();
    }
    BodyForces forces;
    while (true) {
      push_walls();
      sim->step();
      dump_if_asked();
      ++state.compaction_steps;
      {
        Bodies& bodies = sim->bodies();
        const BoxGeometry b = box();
        sim->contact_forces(forces);
        if (bodies.control[walls.right][0] == DofControl::velocity && forces.fx[walls.right] >= p.sigma0 * b.height())
          bodies.control[walls.right][0] = DofControl::free;
        if (bodies.control[walls.top][1] == DofControl::velocity && forces.fy[walls.top] >= p.sigma0 * b.width())
          bodies.control[walls.top][1] = DofControl::free;
      }
      if (state.compaction_steps % p.compaction_check_every == 0 || state.compaction_steps >= p.compaction_max_steps) {
        const BoxGeometry b = box();
        const double nu = area_particles / b.area();
        sim->contact_forces(forces);
        const double top_force = forces.fy[walls.top], right_force = forces.fx[walls.right];
        // Particles push the top wall up and the right wall to the right.
        const double top_balance = std::abs(top_force - p.sigma0 * b.width()) / (p.sigma0 * b.width());
        const double right_balance = std::abs(right_force - p.sigma0 * b.height()) / (p.sigma0 * b.height());
        const double ek = kinetic_energy(sim->bodies());
        const double fraction_change = std::abs(nu - state.last_fraction) / nu;
        const bool steady = state.last_fraction > 0.0 && fraction_change <= p.compaction_fraction_change;
        state.last_fraction = nu;
        const bool pushed = sim->bodies().control[walls.right][0] == DofControl::free &&
                            sim->bodies().control[walls.top][1] == DofControl::free;
        const bool done = pushed && ek < p.compaction_kinetic_ratio * p.sigma0 * b.area() && steady &&
                          top_balance < p.compaction_force_balance && right_balance < p.compaction_force_balance;
        if (std::getenv("NSCD_DEBUG_COMPACTION"))
          std::fprintf(stderr, "\n[compaction check] step %lld pushed %d ek/(s0 V) %.2e dnu %.2e top %.2e right %.2e\n",
                       sim->step_index(), pushed, ek / (p.sigma0 * b.area()), fraction_change,
                       top_balance, right_balance);
        BiaxialProgress pr;
        pr.stage = "compaction";
        pr.step = sim->step_index();
        pr.solid_fraction = nu;
        report_progress(pr);
        if (done || state.compaction_steps >= p.compaction_max_steps) {
          state.compaction_converged = done;
          break;
        }
      }
      if (sim->step_index() % p.checkpoint_every == 0) write_checkpoint();
    }
    // Start of the biaxial test: the reference box, v_y from the target inertia number.
    const BoxGeometry b = box();
    state.h0 = b.height();
    state.l0 = b.width();
    const double strain_rate = p.inertia_number / std::sqrt(m_mean / p.sigma0);  // I = epsdot sqrt(m / p)
    state.top_velocity = strain_rate * state.h0;
    state.stage = "biaxial";
    state.next_snapshot = 0;
    state.shear_start_step = sim->step_index();
    StepOptions o = sim->options();
    o.friction.set(0, 0, p.mu_particles);
    o.friction.set(0, 1, p.mu_walls);
    sim->set_options(o);
    sim->bodies().control[walls.top][1] = DofControl::velocity;
    drive_shear_walls(p, {walls.right, walls.top, state.top_velocity, state.shear_start_step}, *sim);
    write_snapshot_files((dir / "snapshots" / "compacted.h5").string());
    write_checkpoint();
  }

  // ----------------------------------------------------------------- biaxial
  if (state.stage == "biaxial") {
    const BoxGeometry box0{0.0, state.l0, 0.0, state.h0};
    const auto biaxial_start = Clock::now();
    const long long biaxial_first_step = sim->step_index();
    double eps_q = strains(box(), box0).eps_q;
    const ShearDrive drive{walls.right, walls.top, state.top_velocity, state.shear_start_step};
    // Unconverged steps of the shear and since the last series row, from the step history
    // (entry k is step k + 1), so that a resumed run counts what the straight one does.
    UnconvergedSteps unconverged_total, unconverged_interval;
    {
      const StepHistory& history = sim->history();
      const long long last_row = std::max(series.last_step(state.shear_start_step), state.shear_start_step);
      for (long long k = state.shear_start_step; k < history.size(); ++k) {
        unconverged_total.add(history.status[k], history.error[k]);
        if (k >= last_row) unconverged_interval.add(history.status[k], history.error[k]);
      }
    }
    while (eps_q < p.eps_q_max) {
      drive_shear_walls(p, drive, *sim);
      const StepReport r = sim->step();
      unconverged_total.add(r.solver.status, r.solver.error);
      unconverged_interval.add(r.solver.status, r.solver.error);
      dump_if_asked();
      const BoxGeometry b = box();
      const Strains e = strains(b, box0);
      eps_q = e.eps_q;
      const bool sample = sim->step_index() % p.series_every == 0 || eps_q >= p.eps_q_max;
      if (sample) {
        const PackingAnalysis a = analyze_packing(sim->bodies(), sim->contacts(), p.time_step, b, analysis_options);
        double penetration = 0.0;
        for (double g : sim->contacts().gap) penetration = std::max(penetration, -g);
        const double strain_rate = state.top_velocity / b.height();
        const double inertia = a.stress.p > 0.0 ? strain_rate * std::sqrt(m_mean / a.stress.p) : 0.0;
        std::ostringstream row;
        row.precision(10);
        row << sim->step_index() << ',' << sim->time() << ',' << e.eps_1 << ',' << e.eps_2 << ',' << e.eps_q << ','
            << e.eps_p << ',' << a.q_over_p << ',' << a.stress.p << ',' << a.stress.q << ',' << a.solid_fraction << ','
            << a.connectivity.z << ',' << a.connectivity.floating_fraction << ',' << inertia << ','
            << a.grouped_contacts << ',' << a.sliding_fraction << ',' << a.types[0].k << ',' << a.types[1].k << ','
            << a.types[2].k << ',' << r.solver.iterations << ',' << r.solver.error << ',' << penetration / p.r_min;
        const QuasiStaticSample check = quasi_static_sample(sim->bodies(), sim->contacts(), p.time_step, a.stress, p.sigma0);
        for (double ratio : check.wall_ratio) row << ',' << ratio;
        row << ',' << check.sigma_xx_over_sigma0 << ',' << check.sigma_xx_over_wall << ',' << check.sigma_yy_over_wall
            << ',' << check.kinetic_over_pV << ',' << unconverged_interval.count << ',' << unconverged_total.count << ','
            << unconverged_interval.worst_error;
        unconverged_interval = {};
        series.add(row.str(), sim->step_index());
        const auto now = Clock::now();
        if (std::chrono::duration<double>(now - last_report).count() > 2.0 || eps_q >= p.eps_q_max) {
          last_report = now;
          BiaxialProgress pr;
          pr.stage = "biaxial";
          pr.step = sim->step_index();
          pr.eps_q = eps_q;
          pr.q_over_p = a.q_over_p;
          pr.solid_fraction = a.solid_fraction;
          pr.inertia_number = inertia;
          const double elapsed = std::chrono::duration<double>(now - biaxial_start).count();
          const double steps = double(sim->step_index() - biaxial_first_step);
          pr.steps_per_second = elapsed > 0 ? steps / elapsed : 0.0;
          pr.eta_seconds = eps_q > 0 && elapsed > 0 ? elapsed * (p.eps_q_max - eps_q) / std::max(eps_q - 0.0, 1e-12) : 0.0;
          report_progress(pr);
        }
      }
      while (eps_q >= (state.next_snapshot + 1) * p.snapshot_every - 1e-12 || eps_q >= p.eps_q_max) {
        char name[64];
        std::snprintf(name, sizeof name, "eps_q_%.4f.h5", std::min(eps_q, (state.next_snapshot + 1) * p.snapshot_every));
        ++state.next_snapshot;
        write_snapshot_files((dir / "snapshots" / name).string());
        if (eps_q >= p.eps_q_max) break;
      }
      if (sim->step_index() % p.checkpoint_every == 0) write_checkpoint();
    }
    state.stage = "done";
    write_checkpoint();
  }
  BiaxialResult result;
  result.steps = sim->step_index() - start_step;
  result.seconds = std::chrono::duration<double>(Clock::now() - wall_start).count();
  result.compaction_converged = state.compaction_converged;
  return result;
}

// ------------------------------------------------------------------------ CLI

namespace {

const std::vector<cli::OptionSpec>& biaxial_options() {
  static const std::vector<cli::OptionSpec> specs = {
      {"preset", true, "quick (400 particles, eps_q 0.15) | small (2000, 0.4) | paper (13000, 0.4; plain nsgs sweeps, no Anderson mixing)", "P"},
      {"eta", true, "elongation of the particles, in [0, 1) (default 0)", "E"},
      {"seed", true, "seed of the deposition and orientations (default 1)", "S"},
      {"solver", true, "contact solver backend (default nsgs)", "NAME"},
      {"tol", true, "solver tolerance per step (default 1e-4)", "T"},
      {"config", true, "a parameter file (key = value lines); see parameters.toml of any run", "FILE"},
      {"set", true, "override parameters: key=value[,key=value...]", "K=V,..."},
      {"out", true, "the run's folder (created)", "DIR"},
      {"resume", false, "continue the run in --out from its checkpoint (parameters from DIR/parameters.toml)"},
      {"quiet", false, "no progress line"},
      {"summarize", false, "recompute DIR/summary.toml, the pdf CSVs and the plots of a finished run in --out"},
      {"dump-step", true, "write these steps' local problems as FCLIB files DIR/dumps/step_N.hdf5 (global step numbers)", "N,..."},
      {"no-plots", false, "skip the matplotlib plots (scripts/plot_biaxial.py)"},
      {"help", false, "show this help"},
  };
  return specs;
}

std::string format_duration(double s) {
  char buf[32];
  if (s >= 3600) std::snprintf(buf, sizeof buf, "%dh%02dm", int(s / 3600), int(std::fmod(s, 3600) / 60));
  else if (s >= 60) std::snprintf(buf, sizeof buf, "%dm%02ds", int(s / 60), int(std::fmod(s, 60)));
  else std::snprintf(buf, sizeof buf, "%.0fs", s);
  return buf;
}

}  // namespace

int biaxial_command(int argc, char** argv) {
  cli::Arguments args(argc, argv, 2, biaxial_options());
  if (args.has("help")) {
    std::cout << "usage: nscd biaxial --preset P --eta E [--seed S] [--solver NAME --tol T] --out DIR [--resume | --summarize]\n\n"
                 "Prepares a packing (geometric deposition, isotropic compaction) and runs the biaxial\n"
                 "compression test of Azema & Radjai (2010). Writes DIR/parameters.toml, DIR/series.csv,\n"
                 "DIR/snapshots/*.h5 and DIR/checkpoint.h5; a killed run continues with --resume.\n\noptions:\n"
              << cli::help_text(biaxial_options());
    return 0;
  }
  if (!args.positional().empty()) throw cli::UsageError("unexpected argument '" + args.positional()[0] + "'");
  if (!args.has("out")) throw cli::UsageError("option --out is required");
  const std::string out = args.text("out", "");
  const bool resume = args.has("resume");
  if (args.has("summarize")) {
    for (const char* o : {"preset", "eta", "seed", "solver", "tol", "config", "set", "resume", "dump-step"})
      if (args.has(o)) throw cli::UsageError(std::string("option --") + o + ": --summarize takes everything from " + out + "/parameters.toml");
    const fs::path params = fs::path(out) / "parameters.toml";
    if (!fs::exists(params)) throw cli::UsageError("option --summarize: " + params.string() + " does not exist");
    Config config;
    config.read_file(params.string());
    const BiaxialParameters parameters = BiaxialParameters::from_config(config);
    const std::string check = write_biaxial_summary(parameters, out);
    const std::string plot = "/usr/bin/python3 '" + std::string(NSCD_SOURCE_DIR) + "/scripts/plot_biaxial.py' '" + out +
                             "' > /dev/null";
    if (!args.has("no-plots") && std::system(plot.c_str()) != 0)
      std::fprintf(stderr, "nscd biaxial: plotting failed (%s); the summary is complete\n", plot.c_str());
    std::printf("nscd biaxial: summary of %s rewritten (summary.toml, pdf_fn.csv, pdf_ft.csv%s); %s\n", out.c_str(),
                args.has("no-plots") ? "" : ", plots/", check.c_str());
    return 0;
  }
  BiaxialExtras extras;
  if (args.has("dump-step"))
    for (const std::string& text : args.list("dump-step", "")) {
      char* end = nullptr;
      const long long n = std::strtoll(text.c_str(), &end, 10);
      if (text.empty() || *end != '\0' || n < 1)
        throw cli::UsageError("option --dump-step: '" + text + "' is not a step number >= 1");
      extras.dump_steps.push_back(n);
    }
  Config config;
  if (resume) {
    for (const char* o : {"preset", "eta", "seed", "solver", "tol", "config", "set"})
      if (args.has(o)) throw cli::UsageError(std::string("option --") + o + ": a resumed run takes its parameters from " + out + "/parameters.toml");
    const fs::path params = fs::path(out) / "parameters.toml";
    if (!fs::exists(params)) throw cli::UsageError("option --resume: " + params.string() + " does not exist");
    if (!fs::exists(fs::path(out) / "checkpoint.h5")) throw cli::UsageError("option --resume: " + out + "/checkpoint.h5 does not exist");
    config.read_file(params.string());
  } else {
    cli::check_output_folder(out, "out");
    if (fs::exists(fs::path(out) / "checkpoint.h5"))
      throw cli::UsageError("option --out: " + out + " already holds a run (use --resume, or another folder)");
    if (args.has("config")) config.read_file(args.text("config", ""));
    if (args.has("preset")) config.set("preset", args.text("preset", ""));
    if (args.has("eta")) config.set("eta", args.text("eta", ""));
    if (args.has("seed")) config.set("seed", args.text("seed", ""));
    if (args.has("solver")) config.set("solver", args.text("solver", ""));
    if (args.has("tol")) config.set("tolerance", args.text("tol", ""));
    if (args.has("set"))
      for (const auto& kv : args.list("set", "")) config.set_from_argument(kv);
  }
  const BiaxialParameters parameters = BiaxialParameters::from_config(config);
  if (!resume) {
    fs::create_directories(out);
    cli::write_text_atomically((fs::path(out) / "parameters.toml").string(),
                               "# nscd biaxial: every parameter of this run\n" + config.to_toml());
  }
  const bool quiet = args.has("quiet");
  auto progress = [&](const BiaxialProgress& pr) {
    if (quiet) return;
    if (pr.stage == "compaction")
      std::fprintf(stderr, "\r[compaction] step %lld  nu %.4f            ", pr.step, pr.solid_fraction);
    else
      std::fprintf(stderr, "\r[biaxial] eps_q %.4f/%.3f  q/p %.3f  nu %.4f  I %.1e  %.0f steps/s  ETA %s    ",
                   pr.eps_q, parameters.eps_q_max, pr.q_over_p, pr.solid_fraction, pr.inertia_number,
                   pr.steps_per_second, format_duration(pr.eta_seconds).c_str());
    std::fflush(stderr);
  };
  const BiaxialResult r = run_biaxial(parameters, out, resume, progress, extras);
  if (!quiet) std::fprintf(stderr, "\n");
  if (parameters.eps_q_max == 0.0) {
    // Compaction only: the packing for later runs (nscd bench-step --from), no shear to summarize.
    std::printf("nscd biaxial: compaction only (eps_q_max = 0), %lld steps in %s%s; the packing is %s\n", r.steps,
                format_duration(r.seconds).c_str(),
                r.compaction_converged ? "" : " (compaction stopped at its step limit before equilibrium)",
                (fs::path(out) / "snapshots" / "compacted.h5").c_str());
    return 0;
  }
  const std::string check = write_biaxial_summary(parameters, out);
  const std::string plot = "/usr/bin/python3 '" + std::string(NSCD_SOURCE_DIR) + "/scripts/plot_biaxial.py' '" + out +
                           "' > /dev/null";
  if (!args.has("no-plots") && std::system(plot.c_str()) != 0)
    std::fprintf(stderr, "nscd biaxial: plotting failed (%s); the data are complete\n", plot.c_str());
  std::printf("nscd biaxial: %lld steps in %s%s; results in %s (summary.toml, series.csv, plots/, snapshots/); %s\n",
              r.steps, format_duration(r.seconds).c_str(),
              r.compaction_converged ? "" : " (compaction stopped at its step limit before equilibrium)", out.c_str(),
              check.c_str());
  return 0;
}

}  // namespace nscd
