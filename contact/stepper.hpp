#pragma once
// Moreau-Jean time stepping of a 2D scene (formulation.md §1, §2): one step is
//
//   detection -> H, M^-1, free velocity, q -> W (DelassusAssembler) -> solve (a
//   registered backend, warm-started by contact key) -> v+, x+ -> impulses stored
//
// Problem (Bodies, Contacts), options (StepOptions), report (StepReport) and the
// engine's scratch (Simulation's private members) are kept apart. Per step:
//
//   v_free = v- + h M^-1 F                    F = m g + external DOF forces
//   u      = W r + q ,  W = H^T M^-1 H ,      q = H^T v_free + w
//   w_N    = g+ / (h theta) (+ known DOF velocities),  w_T = (known DOF velocities)
//            with g+ = max(g, 0) by default (StepOptions::gap_term)
//   v+     = v_free + M^-1 H r ,              x+ = x- + h ((1 - theta) v- + theta v+)
//
// The unknowns are the free DOFs; a DOF with an imposed velocity moves at that
// velocity over the step and enters q through w (§2).
//
// Shortcuts, chosen by the scene at every step (each gives the general path's answer;
// StepOptions::shortcuts = false forces the general path):
//   - mu = 0 on every contact: normal-only problem (d = 1) when the backend takes
//     it, otherwise d = 2 with mu = 0;
//   - in addition every body with a free rotation is a disk: rotations are not
//     unknowns (no moment acts on them: they move in free flight);
//   - gravity off: no body-force assembly.

#include "contact/bodies.hpp"
#include "contact/contacts.hpp"
#include "contact/detection.hpp"
#include "formulation/delassus.hpp"
#include "formulation/problem.hpp"
#include "solvers/options.hpp"
#include "solvers/report.hpp"
#include "solvers/solver.hpp"

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#pragma GCC visibility push(default)  // the public API (built with -fvisibility=hidden)
namespace nscd {

// Coulomb coefficients per pair of material groups (Bodies::material), symmetric.
// Default: group 0 (particles) with group 0: 0.5; group 1 (walls) with anything: 0.
struct FrictionTable {
  int groups = 2;
  std::vector<double> mu = {0.5, 0.0, 0.0, 0.0};  // groups x groups, row-major, dimensionless

  double operator()(int a, int b) const { return mu[static_cast<std::size_t>(a) * groups + b]; }
  // Sets mu(a, b) = mu(b, a) = value, enlarging the table (new entries 0) when needed.
  void set(int a, int b, double value);
  // Empty if valid (square, symmetric, finite, >= 0), else one line saying what is wrong.
  std::string validate() const;
};

// Solver options for time stepping: the shared defaults, with tolerance 1e-6 (err of
// formulation.md §4, relative: impulses to about 1e-6 of the load; warm-started from
// the previous step, a quiet step takes 0 to a few sweeps), no per-iteration
// history (no memory growth per step), and plain Gauss-Seidel sweeps
// (nsgs.anderson_memory = 0): their iterates are continuous in the data, so runs that
// differ by round-off stay together (the shortcut comparison of bench-step), and they
// are the faster choice on large packings. The biaxial driver turns mixing on for its
// quick and small presets (BiaxialParameters::anderson_memory). The error check costs a
// W r product: check_every = 25 sweeps, besides where nsgs predicts convergence
// (SolverOptions::Nsgs::predict_check). nsgs.skip_after = 3: LMGC90-style skipping of
// contacts whose impulse stayed 0 (the error is still evaluated on every contact).
SolverOptions time_stepping_solver_options();

// How the gap g enters w_N (formulation.md §1: u_N + g / (h theta) >= 0).
//   positive: w_N = max(g, 0) / (h theta). Bodies approach until they touch; an overlap
//             (from an impact with theta < 1, or from the solver tolerance) is kept, not
//             pushed out. LMGC90's IQS_CLB law. The default.
//   signed:   w_N = g / (h theta) for every g: overlaps are pushed out at the speed
//             -g / (h theta). With theta < 1 a resting contact then feeds v+ = -((1 - theta)
//             / theta) v- back (at theta = 0.5 an undamped chatter that accumulates the
//             solver's errors, and an impact rebounds elastically two steps later); use it
//             with theta = 1 (or close to it).
enum class GapTerm : std::uint8_t { positive, signed_gap };

// How the positive gap term removes overlaps (StepOptions::overlap_correction is the
// fraction of an overlap removed per step in both):
//   velocity:   a separation speed overlap_correction |g| / (h theta) in w_N (a Baumgarte
//               term). It enters the frictional problem and the velocities: the push-out
//               is kinetic energy that the scheme with theta = 0.5 does not damp.
//   projection: w_N keeps max(g, 0) / (h theta) only; after the step, the positions (not
//               the velocities) are moved by dx = M^-1 H_N lambda, lambda >= 0 the
//               impulses of the frictionless problem
//                 g+ + H_N^T dx >= (1 - overlap_correction) min(g+, 0)  _|_  lambda >= 0
//               on the step's contacts, g+ = g + h u_N(theta) their predicted gaps
//               (post-stabilisation, Cline and Pai 2003). No velocity is changed: the
//               frictional problem sees no push-out. Solved by the step's backend when it
//               takes normal-only problems, by nsgs otherwise.
enum class OverlapRemoval : std::uint8_t { velocity, projection };

struct StepOptions {
  double time_step = 2e-4;                        // h (s), > 0
  double theta = 0.5;                             // theta of the scheme, in [0.5, 1]
  std::array<double, 2> gravity = {0.0, -9.81};   // m/s^2
  bool gravity_on = true;
  GapTerm gap_term = GapTerm::positive;
  // With the positive gap term: the fraction of an overlap removed per step, in [0, 1]
  // (0: overlaps are kept from growing only; the separation speed it adds is
  // overlap_correction |g| / (h theta)).
  double overlap_correction = 0.0;
  OverlapRemoval overlap_removal = OverlapRemoval::velocity;
  DetectionOptions detection;                     // alert distance (m): set it, the default 0 is only
                                                  // safe for resting scenes (use ~ v_max h or a fraction of R)
  // Each step detects with max(detection.alert_distance, alert_velocity_factor h v_max),
  // v_max the largest |v| + |omega| (half_length + radius) over the bodies: two bodies
  // approach by at most 2 h v_max over a step when velocities change little, so a
  // factor >= 2 keeps contacts from being missed (tunnelling). 0 disables it.
  double alert_velocity_factor = 4.0;
  std::string solver = "nsgs";                    // a registered backend (solver_registry())
  SolverOptions solver_options = time_stepping_solver_options();
  // Hybrid policy: a second registered backend that solves again, with the same options
  // warm-started from the first one's iterate, every step that `solver` ends above the
  // tolerance (its iteration cap, a stall, its time limit); the step keeps whichever
  // iterate has the lower error (StepReport::fallback says it ran). Empty: none.
  std::string fallback_solver;
  int fallback_max_iterations = 200;              // the fallback's cap where `solver` ended above the
                                                  // tolerance (for ipm: Newton steps), >= 1
  // With a fallback: every fallback_after iterations of `solver` (0: only at its cap), the
  // fallback is tried from `solver`'s current iterate while `solver` goes on undisturbed
  // (SolverOptions::on_evaluation, at the first error evaluation at or past each multiple);
  // the first try that converges ends the step, and one that does not costs its
  // iterations only. `solver` is never restarted: a restarted nsgs loses its Anderson
  // memory and goes back to its best iterate, which on the steps it cycles costs more than
  // the fallback saves (docs/engine.md, hybrid policy). Where `solver` ends above the
  // tolerance, the fallback has its try at the end as without fallback_after.
  int fallback_after = 0;                         // iterations of `solver`, >= 0
  int fallback_try_iterations = 20;               // the cap of each of those tries, >= 1
  FrictionTable friction;
  bool shortcuts = true;                          // take the scene's shortcuts (see the file comment)
  // W = H^T M^-1 H is assembled every step for a backend that reads it. A backend that
  // sweeps on the factors H, M^-1 H (nsgs with nsgs.use_factors) does not: W is then
  // assembled only when asked for (local_problem(), dump_step()), unless this is true.
  // The steps are the same either way (those iterates never read W).
  bool assemble_delassus = false;
  // Threads of a step (OpenMP): detection, assembly and the solve (it replaces
  // solver_options.threads). 0 = OMP_NUM_THREADS when it is set, else 1
  // (resolved_threads()). The steps do not depend on it (bit for bit), so it is not part of
  // a checkpoint: a resumed run takes the threads it is given.
  int threads = 0;                                // >= 0

  // Empty if valid, else one line naming the option and what is wrong.
  std::string validate() const;
};

struct StepReport {
  long long step = 0;        // index of this step (1 for the first)
  double time = 0.0;         // time at its end (s)
  int contacts = 0;          // point contacts (an ss line contact counts two)
  int dimension = 2;         // 1: normal-only problem, 2: with friction
  int unknowns = 0;          // free DOFs that were unknowns of the problem
  SolverReport solver;       // status, iterations, error, seconds of the backend (of the fallback
                             // when it ran and did better)
  bool fallback = false;     // StepOptions::fallback_solver ran on this step
  double first_error = 0.0;  // err of the first backend when the fallback ran (at its first try)
  int first_iterations = 0;      // iterations of the first backend, in all
  int fallback_iterations = 0;   // iterations of the fallback, in all (0 when it did not run)
  double detection_seconds = 0.0;
  double assembly_seconds = 0.0;   // H, free velocities, q, W
  double solve_seconds = 0.0;      // the backend and the warm start
  double update_seconds = 0.0;     // v+, x+, impulses stored (and the overlap projection)
  // OverlapRemoval::projection: the predicted overlaps it saw (contacts with g+ < 0) and
  // the status of its frictionless solve (converged when there was nothing to do).
  int projected_overlaps = 0;
  SolverStatus projection_status = SolverStatus::converged;

  double seconds() const { return detection_seconds + assembly_seconds + solve_seconds + update_seconds; }
  // Iterations of the step's backends together (solver.iterations without a fallback).
  int iterations() const { return fallback ? first_iterations + fallback_iterations : solver.iterations; }
};

// What is kept of every step done so far (one entry per step), as flat arrays.
struct StepHistory {
  std::vector<int> iterations;
  std::vector<double> error;
  std::vector<double> seconds;        // whole step (s)
  std::vector<double> solve_seconds;  // backend (s)
  std::vector<int> contacts;
  std::vector<SolverStatus> status;

  int size() const { return static_cast<int>(iterations.size()); }
  void append(const StepReport& report);
};

// Contact forces f = r / h (formulation.md §1) on each body: resultant (N) and moment
// (N m) about the body's current centre of mass (arms from the contact points as
// detected), summed over the contacts.
struct BodyForces {
  std::vector<double> fx, fy, moment;
};
void contact_forces(const Bodies& bodies, const Contacts& contacts, double time_step, BodyForces& out);

// Empty if the scene is valid for stepping with these options (array lengths, finite
// state, positive sizes, positive mass / inertia on free DOFs, materials in the
// friction table), else one line saying what is wrong.
std::string check_scene(const Bodies& bodies, const StepOptions& options);

class Simulation {
 public:
  // Throws std::invalid_argument (one line) on invalid options or scene.
  explicit Simulation(Bodies bodies, StepOptions options = {});
  // Resumes a run: the contacts of its last step (their impulses and keys warm-start
  // the next step), its clock and its history. Throws like the constructor above,
  // and on contacts inconsistent with the bodies.
  Simulation(Bodies bodies, StepOptions options, Contacts contacts, double time, long long step,
             StepHistory history);

  Simulation(Simulation&&) noexcept;
  Simulation& operator=(Simulation&&) noexcept;
  ~Simulation();

  // One step: detection, then as step_with_contacts(). The new contacts start from
  // the previous step's impulses of the same key.
  StepReport step();
  // One step with contacts() as they are (hand-built, or kept from the last step):
  // their impulses are the warm start. Detection is skipped. Throws
  // std::invalid_argument on contacts inconsistent with the bodies.
  StepReport step_with_contacts();

  // The driver may change bodies between steps (controls, DOF values, state); keep
  // the scene valid (check_scene).
  Bodies& bodies() { return bodies_; }
  const Bodies& bodies() const { return bodies_; }
  Contacts& contacts() { return contacts_; }
  const Contacts& contacts() const { return contacts_; }
  const StepOptions& options() const { return options_; }
  // Throws std::invalid_argument on invalid options (or a scene they make invalid).
  void set_options(const StepOptions& options);

  double time() const { return time_; }
  long long step_index() const { return step_; }
  const StepHistory& history() const { return history_; }

  // The last step's local problem (d = 1 or 2; empty before the first step) and its
  // solution (r, u).
  // W is assembled here if the step did not need it (StepOptions::assemble_delassus).
  const LocalProblem& local_problem() const;
  const Solution& local_solution() const { return solution_; }
  // Writes the last step's local problem with its solution as an FCLIB file (atomic), and
  // the step's warm start as /guesses/1.
  // A normal-only problem is written as d = 2 with mu = 0: tangential rows decoupled
  // (W_TT = W_NN of the contact, W_NT = 0, q_T = 0, r_T = 0), an equivalent problem;
  // set shortcuts = false for the physical tangential rows. Throws FclibError.
  void dump_step(const std::string& path) const;
  // The same step in the global form (formulation.md 2): M (diagonal, the free DOFs), H,
  // f = M v_free, w, mu, and the warm start as /guesses/1 {r, u, v = M^-1 (H r + f)}. Its
  // reduced problem is the one dump_step() writes, in a file 3.5 times smaller at 500
  // particles (H has two bodies' DOFs per column, W a block per neighbouring contact).
  // No /solution: the step's iterate (at the step's tolerance, or at the sweep cap) is no
  // reference for a corpus problem.
  // Only for a step solved with friction (d = 2); throws FclibError otherwise or on failure.
  void dump_global_step(const std::string& path) const;

  // contact_forces() of the last step.
  void contact_forces(BodyForces& out) const;

 private:
  void choose_solver();
  void assemble_for_fallback();
  void run_fallback(StepReport& report, int d, int nc);
  void solve_step(StepReport& report, int d, int nc);
  StepReport advance();
  void select_unknowns(bool drop_rotations);
  void compute_free_velocity();
  void build_contact_operator(int dimension);
  void build_mass_matrix();
  void update_state(const Vector& r, int dimension);
  void project_overlaps(int dimension, StepReport& report);
  void remember_impulses();
  void recall_impulses();

  Bodies bodies_;
  Contacts contacts_;
  StepOptions options_;
  double time_ = 0.0;
  long long step_ = 0;
  StepHistory history_;

  const SolverEntry* entry_ = nullptr;
  std::unique_ptr<Solver> solver_;
  const SolverEntry* fallback_entry_ = nullptr;  // StepOptions::fallback_solver, or nullptr
  std::unique_ptr<Solver> fallback_;
  Solution fallback_solution_;
  ContactDetector detector_;
  // mutable: local_problem() const assembles the last step's W on demand (a cache of
  // H_, f_, w_ and the factorisation of M, all unchanged until the next step).
  mutable DelassusAssembler assembler_;
  mutable bool delassus_pending_ = false;  // problem_.W is not assembled yet

  // Scratch, reused from step to step (indexed 3 b + k for body b's DOF k).
  std::vector<int> unknown_of_;        // index among the unknowns, or -1
  std::vector<double> v_free_;         // free velocity of every DOF (imposed DOFs: their velocity)
  std::vector<double> v_start_;        // v- of every DOF
  std::vector<double> inverse_mass_;   // per unknown
  std::vector<double> contact_mu_;     // per contact
  std::vector<double> generalised_impulse_;  // H r, per unknown
  // OverlapRemoval::projection (project_overlaps()):
  std::vector<double> v_theta_;        // (1 - theta) v- + theta v+, per unknown
  Vector projection_w_;                // its q: max(g+, 0) + c min(g+, 0), per contact
  Vector zero_force_;                  // 0, per unknown (the problem has no f)
  SparseMatrix H_normal_;              // the normal columns of H_ (unknowns x nc)
  LocalProblem projection_problem_;    // d = 1, mu = 0
  Solution projection_solution_;
  std::unique_ptr<Solver> projection_solver_;  // nsgs, when the step's backend has no d = 1
  int unknowns_ = 0;
  bool mass_current_ = false;          // M_ and its factorisation match inverse_mass_
  SparseMatrix M_, H_;
  Vector f_, w_;
  mutable LocalProblem problem_;
  Solution solution_;
  SolverOptions solve_options_;        // options_.solver_options with the step's threads
  SolverOptions fallback_options_;     // solve_options_ with fallback_max_iterations
  SolverOptions try_options_;          // solve_options_ with fallback_try_iterations
  SolverOptions first_options_;        // solve_options_, with on_evaluation set for the step's probes
  // The fallback's tries during the first backend's solve (StepOptions::fallback_after):
  struct Probe {
    StepReport* report = nullptr;  // the step's report (fallback, first_error, fallback_iterations)
    int next = 0;                  // the iteration of the next try
    bool solved = false;           // a try converged: the step takes fallback_solution_
    SolverReport solved_report;    // that try's report
  } probe_;
  bool try_fallback(int iteration, double error, const Vector& r);
  Vector warm_start_;                  // the step's warm start: the previous step's impulses (d nc)

  // Impulses of the previous step by contact key, sorted by key (the warm start).
  struct KeyedImpulse {
    std::uint64_t key;
    double rn, rt;
  };
  std::vector<KeyedImpulse> previous_;
};

}  // namespace nscd
#pragma GCC visibility pop
