#pragma once
// The biaxial compression test of Azema & Radjai (2010), section II.C, and
// docs/biaxial.md: deposition, isotropic compaction (friction and
// gravity off, right and top walls pushed by sigma0), then vertical compression at
// constant top-wall velocity with the right wall keeping sigma0 (friction 0.5 between
// particles, 0 with the walls). Each run lives in one folder:
//
//   parameters.toml      every parameter used (preset + config file + --set overrides)
//   series.csv           one row per sample: the time series of the paper's section III
//   snapshots/           HDF5 snapshots (contact/snapshot.hpp) at eps_q intervals, each
//                        with an XDMF file for ParaView beside it (NAME.xdmf, arrays in
//                        snapshots/xdmf/NAME.h5; experiments/granular/xdmf.hpp)
//   checkpoint.h5        the latest checkpoint (a snapshot with the driver's state in its
//                        metadata): `--resume` continues from it, bit for bit
//   summary.toml         residual-state averages, written at the end
//
// Strain convention (experiments/granular/analysis.hpp): eps_1 = -ln(h/h0), eps_2 = -ln(l/l0),
// eps_q = eps_1 - eps_2 >= 0 under compression, eps_p = eps_1 + eps_2 (> 0 contraction).

#include "experiments/granular/config.hpp"
#include "experiments/granular/input_error.hpp"

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace nscd {

struct BiaxialParameters {
  std::string preset = "quick";
  // Sample (paper II.C).
  int particles = 400;                 // count
  double eta = 0.0;                    // elongation of the RCR, in [0, 1)
  std::uint64_t seed = 1;              // deposition order, sizes, orientations
  double r_min = 1e-3;                 // smallest circumscribed radius R (m)
  double r_max_ratio = 3.0;            // R_max / R_min
  double density = 2600.0;             // kg/m^2 (2D)
  // Loading.
  double sigma0 = 1e3;                 // confining stress (N/m in 2D)
  double mu_particles = 0.5;           // particle-particle friction during shear
  double mu_walls = 0.0;               // particle-wall friction during shear
  double inertia_number = 1e-3;        // target I = epsdot sqrt(m / p) fixing v_y
  double eps_q_max = 0.15;             // end of the test; 0: compaction only (snapshots/compacted.h5)
  // The top wall's speed rises linearly to v_y over the first shear steps (0: at once).
  // Imposed at once on the packing at rest, v_y is a shock through a rigid packing:
  // the first steps' problems are the hardest of the run.
  int shear_ramp_steps = 0;            // steps, >= 0
  // Numerics.
  double time_step = 2e-4;             // s
  double theta = 0.5;
  std::string solver = "nsgs";
  // Hybrid policy (StepOptions::fallback_solver): the backend that takes a step `solver`
  // ends above the tolerance; "none": no fallback.
  std::string fallback_solver = "none";
  int fallback_after = 0;              // a fallback try every this many iterations of `solver` (StepOptions::fallback_after; 0: only at max_iterations)
  int fallback_max_iterations = 200;   // the fallback's cap at the end (StepOptions::fallback_max_iterations)
  int fallback_try_iterations = 20;    // the cap of each try during `solver`'s solve (StepOptions::fallback_try_iterations)
  double tolerance = 1e-4;             // err of formulation.md §4 per step
  // Sweeps per step at most. With the projection, the steps that end at a 2000-sweep cap
  // end just above the tolerance (1.0-1.6e-4): 20000 lets them finish, and the run then
  // takes fewer sweeps per step on average (converged steps start the next one better:
  // 355 -> 291 at eta 0.7, 2000 particles; docs/results/quasi-static.md).
  int max_iterations = 20000;
  // nsgs: Anderson memory (0 = off). Mixing for the quick and small presets, not for paper:
  // with 6 seeds x 8 eta of the quick preset the measured quantities (sin phi*, solid
  // fraction, z, sliding fraction) agree with plain sweeps within 2.1 standard errors,
  // with no common sign, and the sweep runs 1.6x faster. At 13000 particles mixing is
  // 19 % slower than plain sweeps at the start of the shear and within the noise
  // (1.97e-5 against 2.09e-5 s per particle-step) in its residual state (docs/results/engine.md),
  // so the paper preset keeps plain sweeps.
  int anderson_memory = 2;
  // Threads of each step (StepOptions::threads; 0: OMP_NUM_THREADS when it is set, else
  // 1) and nsgs' sweep order (forward, ..., coloured, domains: the parallel sweeps). The
  // steps do not depend on threads; a resumed run takes this value from parameters.toml.
  int threads = 0;
  std::string sweep = "forward";
  double alert_fraction = 0.2;         // alert distance / r_min
  // Verlet skin / r_min (DetectionOptions::verlet_skin; 0: the grid every step). The
  // contacts are the same with any skin; it only changes how often the grid runs.
  double verlet_skin_fraction = 0.5;
  double overlap_correction = 0.05;    // fraction of an overlap removed per step (StepOptions)
  // How (StepOptions::overlap_removal): velocity (a separation speed asked of overlapping
  // contacts) or projection (the positions moved after the step, velocities untouched).
  // Projection halves the left wall's load swing in the residual state at 300 to 2000
  // particles and cuts the unconverged steps 2-8x (docs/results/quasi-static.md).
  std::string overlap_removal = "projection";
  double wall_mass_ratio = 1.0;        // wall mass / (mean particle mass * sqrt(N))
  // A dashpot on the pushed right wall during the shear (0: none): damping
  // c = (mass of the particles) / (wall_damping_steps h) on the wall's x (Bodies::damping,
  // implicit in the step), towards the wall's own velocity averaged over
  // wall_damping_reference_steps (an exponential mean), so that it damps the wall's
  // fluctuations without moving its mean load off sigma0 h. A shear setting: a packing
  // made without it can be sheared with it. Measured: it raises the fixed wall's swing
  // (docs/tried.md, "A dashpot on the pushed wall"), so every preset has 0.
  double wall_damping_steps = 0.0;              // steps, >= 0
  double wall_damping_reference_steps = 500.0;  // steps, >= 1
  // Compaction: stop when, at a check, E_kin < kinetic_ratio * sigma0 * V, the solid
  // fraction changed by less than fraction_change (relative) since the last check, and
  // the contact forces on the pushed walls balance sigma0 * length within force_balance.
  double compaction_inertia_number = 1e-2;  // approach speed of the walls, as I = epsdot sqrt(m / sigma0)
  double compaction_kinetic_ratio = 1e-4;
  double compaction_fraction_change = 1e-4;
  double compaction_force_balance = 0.02;
  int compaction_check_every = 200;    // steps
  int compaction_max_steps = 30000;
  // Output.
  int series_every = 25;               // steps between time-series samples
  double snapshot_every = 0.01;        // eps_q between snapshots
  int checkpoint_every = 2000;         // steps between checkpoints
  // 1: an XDMF description beside each snapshot (snapshots/NAME.xdmf and its arrays in
  // snapshots/xdmf/NAME.h5, experiments/granular/xdmf.hpp) for ParaView; 0: none.
  int xdmf = 1;
  // The packing: "" prepares one (deposition, compaction); else an earlier run's folder
  // (or its snapshots/compacted.h5), whose compacted packing this run shears with its own
  // shear and numerical settings (inertia_number, mu_*, time_step, theta, solver,
  // tolerance, ...): one packing, several shear tests. The sample's parameters (kPackingKeys)
  // must be the ones the packing was made with; the compaction_* parameters are then unused.
  std::string packing;

  // Preset defaults, then the config's values (which are all read, recorded and
  // checked: an unknown key is an error). Throws InputError.
  static BiaxialParameters from_config(Config& config);
  // Empty when valid, else one line naming the parameter.
  std::string validate() const;
};

// The presets, each defined once (biaxial.cpp) as a complete set of parameters: quick
// (BiaxialParameters' in-class values), small and paper. `nscd biaxial --help` prints
// them; a run's parameters.toml holds its preset's values with its overrides.
struct BiaxialPreset {
  std::string name;
  std::string summary;              // one line for --help
  BiaxialParameters parameters;
};
const std::vector<BiaxialPreset>& biaxial_presets();
// nullptr when there is no preset of that name.
const BiaxialPreset* find_biaxial_preset(const std::string& name);
// "quick, small, paper".
std::string biaxial_preset_names();
// Every parameter of a preset as the keys of a config (what parameters.toml holds for a
// run of that preset without overrides).
Config biaxial_preset_config(const std::string& name);

// A resumed run's parameters.toml, completed with the parameters that the build which
// wrote it did not store, at the values that build used (overlap_removal = velocity for
// runs written before the option existed), so that a resumed run goes on as it began.
void complete_resumed_config(Config& config);

// The parameters that make a packing (the sample): a run that shears another run's
// packing (BiaxialParameters::packing) must have these values.
extern const char* const kPackingKeys[8];
// The compacted packing `parameters.packing` names (RUN/snapshots/compacted.h5, or the
// .h5 file itself), after checking that it exists and that its run's parameters.toml has
// this run's kPackingKeys. Throws InputError naming the packing.
std::string resolve_packing(const BiaxialParameters& parameters);

struct Bodies;
struct StepOptions;
// The scene of the test: deposited particles (RCR of the given eta, random
// orientations) and four walls (left, bottom, right, top, in that order) whose inner
// faces are x = 0, x = width, y = 0, y = height of the pile.
Bodies build_biaxial_scene(const BiaxialParameters& parameters);
// Step options of the compaction stage: no gravity, no friction, the solver settings.
StepOptions biaxial_step_options(const BiaxialParameters& parameters);

// How the driver moves the walls during the shear (shared with nscd bench-step --from).
// The right wall is pushed by sigma0 times the current height; the top wall moves down at
// top_velocity, ramped over parameters.shear_ramp_steps from start_step.
class Simulation;
struct ShearDrive {
  int right = -1, top = -1;      // body indices of the pushed right and the moving top wall
  double top_velocity = 0.0;     // m/s, downward
  long long start_step = 0;      // step index at the end of the compaction
  double reference_velocity = 0.0;  // the right wall's dashpot's reference (m/s; wall_damping_steps > 0)
};
// From a biaxial snapshot's metadata (snapshots/compacted.h5, checkpoints in the shear).
// Throws InputError naming `path` when it is not one.
ShearDrive shear_drive(const Simulation& simulation, const std::map<std::string, std::string>& metadata,
                       const std::string& path);
// Sets the walls' force, damping and velocity for the next step.
void drive_shear_walls(const BiaxialParameters& parameters, const ShearDrive& drive, Simulation& simulation);
// After a step: the dashpot's reference velocity follows the right wall's velocity,
// v_ref += (v_wall - v_ref) / wall_damping_reference_steps (nothing without damping).
void advance_shear_drive(const BiaxialParameters& parameters, ShearDrive& drive, const Simulation& simulation);

// The driver's stages, in order: the isotropic compaction, the shear (the biaxial
// compression proper), the end. A checkpoint records the stage it was written in
// (metadata key "stage": "compaction", "biaxial" or "done"), and a resumed run goes on
// from that stage.
enum class BiaxialStage { compaction, shear, done };

struct BiaxialProgress {
  BiaxialStage stage = BiaxialStage::compaction;  // compaction or shear
  long long step = 0;
  double eps_q = 0, q_over_p = 0, solid_fraction = 0, inertia_number = 0;
  double steps_per_second = 0, eta_seconds = 0;  // estimate for the whole stage (biaxial)
};

struct BiaxialResult {
  long long steps = 0;
  double seconds = 0;
  bool compaction_converged = false;
};

// What a run does besides the test itself, without changing its results.
struct BiaxialExtras {
  // Global step indices (counted from the first compaction step) whose local problem is
  // written as an FCLIB file DIR/dumps/step_N.hdf5 (Simulation::dump_step).
  std::vector<long long> dump_steps;
  // When set, a resumed run reads its checkpoint through it (the CLI passes
  // cli::guard_hdf5_read: libhdf5's own crashes on a damaged file become one line).
  std::function<void(const std::string& path, const std::function<void()>& read)> guard_read;
};

// Runs (or, with resume, continues) the test in `folder`: the stages from the one the
// run is in (BiaxialStage). Bad parameters or an unusable folder throw InputError;
// `progress` is called every few seconds.
BiaxialResult run_biaxial(const BiaxialParameters& parameters, const std::string& folder, bool resume,
                          const std::function<void(const BiaxialProgress&)>& progress,
                          const BiaxialExtras& extras = {});

}  // namespace nscd
