#pragma once
// One Options per solve, shared by every backend (Ceres' Solver::Options style).
// Every field has an in-class default and a unit; validate() explains what is wrong.
// Backend-specific knobs live in their own sub-struct and are ignored by the others.

#include "formulation/problem.hpp"

#include <cstdint>
#include <limits>
#include <string>

#pragma GCC visibility push(default)  // the public API (built with -fvisibility=hidden)
namespace nscd {

// The order of nsgs' contact updates within a sweep (SolverOptions::Nsgs::sweep).
//   forward, backward, symmetric (forward then backward), shuffled: one contact after
//   the other, on one thread;
//   coloured: the contacts coloured so that no two of one colour share a free DOF (or,
//   sweeping on W, a block W_ac); the colours one after the other (Gauss-Seidel
//   between colours), the contacts of a colour updated independently, in parallel
//   over SolverOptions::threads. Contacts at a DOF shared by more than 32 contacts
//   (a free wall) are updated one after the other after the colours. The result does
//   not depend on the number of threads (solvers/nsgs.cpp, Colouring);
//   domains: block Gauss-Seidel: the contacts cut into Nsgs::domains ranges of
//   consecutive contacts; the contacts that share no DOF with another range swept
//   forward, range by range in parallel; then those at the ranges' borders coloured as
//   above. Closer to the forward sweep's convergence than coloured; the result does
//   not depend on the number of threads either (it does on domains).
enum class SweepOrder { forward, backward, symmetric, shuffled, coloured, domains };
const char* sweep_order_name(SweepOrder order);
// Parses "forward" | "backward" | "symmetric" | "shuffled" | "coloured" | "domains"; false otherwise.
bool parse_sweep_order(const std::string& text, SweepOrder& order);
// The threads a `threads` option stands for: itself when > 0, else OMP_NUM_THREADS when it
// is set, else 1 (formulation/parallel.hpp says why).
int resolved_threads(int threads);

// How nsgs updates one contact (SolverOptions::Nsgs::step_rule).
enum class NsgsStepRule { exact, spectral, trace, normal };
const char* step_rule_name(NsgsStepRule rule);
// Parses "exact" | "spectral" | "trace" | "normal"; false when the text is none of them.
bool parse_step_rule(const std::string& text, NsgsStepRule& rule);

struct SolverOptions {
  // Stop when err (formulation.md §4, the same measure for every backend) <= tolerance.
  double tolerance = 1e-8;                 // dimensionless, > 0
  int max_iterations = 10000;              // iterations of the backend's outer loop, >= 1
  double time_limit = std::numeric_limits<double>::infinity();  // seconds of wall time, > 0
  // Warm start: impulses r0 (d*nc). Empty = start from r = 0.
  Vector warm_start;
  bool record_history = true;              // keep (iteration, seconds, err) per iteration
  int verbosity = 0;                       // 0 silent, 1 summary, 2 every iteration (stderr)
  // Check the error (and record history) every k iterations (>= 1); a backend may
  // evaluate it more often. Costs one W r product per check for Gauss-Seidel.
  int check_every = 1;
  // Global problems (Solver::solve_global): how an M stored as one triangle is read
  // (formulation/problem.hpp); the report's message says how M was read.
  TriangularMassReading triangular_mass = TriangularMassReading::symmetric_half;
  // Threads of the backend's parallel loops (OpenMP): the error evaluation, nsgs' coloured
  // sweep, the matrix-vector products of pg and fb-newton. 0 = OMP_NUM_THREADS when it is
  // set, else 1 (resolved_threads()). The result does not depend on it: every
  // parallel sum is made of fixed blocks added in block order.
  int threads = 0;                         // >= 0

  struct Nsgs {
    double relaxation = 1.0;               // over-relaxation omega in (0, 2)
    SweepOrder sweep = SweepOrder::forward;
    std::uint64_t seed = 1;                // for SweepOrder::shuffled
    int domains = 16;                      // for SweepOrder::domains: ranges of contacts, >= 1 (the most threads it keeps busy)
    int local_max_iterations = 60;         // 3D: slip-direction Newton steps per contact update
    // Skipping (as LMGC90 does): a contact whose impulse stayed zero for skip_after
    // consecutive updates is updated only every revisit_every sweeps. 0 = never skip.
    // The error is always evaluated on every contact, so convergence is not affected.
    int skip_after = 0;                    // updates, >= 0
    int revisit_every = 10;                // sweeps, >= 1
    // The per-contact update. exact: the closed-form (2D) / slip-angle Newton (3D) local
    // solve of contact_local_solve.hpp, no step length. The other rules replace it by
    // projected steps on the De Saxce fixed point (formulation.md §3):
    //   r_a <- P_K(r_a - rho_a * (W_aa r_a + b_a + s_a)),  s_a = (mu |u_T|, 0),
    // with a per-contact scalar step rho_a set once from W_aa before the sweeps:
    //   spectral: rho = 1 / lambda_max(sym W_aa)   (Siconos' SPECTRAL_NORM; nonexpansive)
    //   trace:    rho = d / trace(W_aa)            (Chrono's projected SOR)
    //   normal:   rho = 1 / (W_aa)_NN              (the normal compliance, LMGC90-like)
    // The step is a scalar per contact on purpose: with different steps on the normal and
    // tangential rows the fixed points of the projection are no longer Coulomb solutions.
    NsgsStepRule step_rule = NsgsStepRule::exact;
    int projection_steps = 1;              // projected steps per contact update (step rules only), >= 1
    // Predicted checks: besides every check_every sweeps, the error is evaluated after a
    // sweep whose prediction kappa * ||(W_aa dr_a)_a|| / scale reaches the tolerance
    // (dr_a: the sweep's change of r_a; scale and kappa = err / estimate from the last
    // evaluation, made after the first sweep, whenever the estimate has fallen a decade,
    // and after 25 % more sweeps than the last: overshoot <= 25 % or check_every sweeps).
    // The prediction only decides when to evaluate; convergence is always
    // the error of formulation.md §4. Lets check_every be large without overshooting.
    bool predict_check = true;
    // Sweep on the factors W = H^T G of problem.factors when the problem has them
    // (rigid bodies: the time stepper, FCLIB global files with a block-diagonal M),
    // keeping v = G r current, instead of on W's rows. The same iterates to round-off;
    // cheaper when a contact's row of W is longer than its columns of H and G
    // (dense packings). Without factors nsgs sweeps on W.
    bool use_factors = true;
    // With factors, pack each contact's columns of H (and of G = M^-1 H, unless M is
    // diagonal: then 1/M's diagonal) into one record of at most 6 (2D) / 12 (3D) DOFs,
    // the layout of the sweep's hot loop (nsgs.cpp, Packed). A contact with more DOFs
    // (deformable bodies in FCLIB global files) falls back to the CSC factors, as does
    // false (kept for comparison: the same iterates to round-off).
    bool pack_factors = true;
    // Anderson acceleration of the sweeps (nsgs.cpp): each sweep's result is mixed with
    // the last anderson_memory ones, then projected on the cones. 0 = off (plain
    // Gauss-Seidel). The memory is cleared when the sweep change grows more than
    // anderson_restart_growth times from one sweep to the next (1: whenever it grows).
    // On by default for standalone solves; the time stepper's default is off
    // (time_stepping_solver_options, contact/stepper.hpp).
    // The mixed iterate is refused (and the memory cleared) when it would more than double
    // ||r|| (self-stress along W's null space loosens err's denominator); every evaluated
    // iterate is a sweep's output.
    int anderson_memory = 2;               // sweeps, in [0, 16]
    double anderson_restart_growth = 1.0;  // dimensionless, >= 1
  } nsgs;

  // fb-newton: semismooth Newton on the Fischer-Burmeister function (solvers/fb_newton.cpp).
  struct FbNewton {
    enum class LinearSolver { klu, umfpack };
    LinearSolver linear_solver = LinearSolver::klu;  // sparse LU of the Newton matrix (pattern analysed once)
    int warmup_sweeps = 20;                // nsgs sweeps before the first Newton step (hybrid start), >= 0
    // Proximal coefficient rho of the Newton matrix (W + rho W_NN I per contact): its first
    // value, then / 10 (and <= err) after a full step, x 4 after a short one, up to the cap.
    double regularization = 1e-5;          // dimensionless, >= 0
    double max_regularization = 1e-2;      // dimensionless, >= regularization
    int regularization_increases = 4;      // retries with rho x 10 when a direction fails, >= 0
    int max_line_search = 30;              // Armijo backtracking halvings per direction, >= 1
    double armijo = 1e-4;                  // sufficient decrease of 1/2 ||Phi||^2, in (0, 1)
    int fallback_sweeps = 10;              // nsgs sweeps when every retry fails, >= 1
  } fb_newton;

  struct Lemke {
    // Relative round-off threshold of the pivoting: entries of the entering column at or
    // below it (times the column's largest magnitude) are not pivots, and lexicographic
    // ratios closer than it (relative to the key column's magnitude) are ties.
    double zero_tolerance = 1e-12;         // dimensionless, in (0, 1e-3]
  } lemke;

  struct Nlopt {
    // Tresca fixed point (solvers/nlopt_tresca.cpp). Per subproblem (one outer iteration):
    // NLopt's relative tolerances on the change of x and of the objective (0: Luksan's
    // defaults, 1e-16 and 1e-14), its cap on objective evaluations, and L-BFGS's number
    // of stored correction pairs.
    double xtol_rel = 1e-15;               // dimensionless, >= 0
    double ftol_rel = 1e-15;               // dimensionless, >= 0
    int max_evaluations = 100000;          // >= 1
    int vector_storage = 10;               // >= 1
    // The subproblem's projected-gradient stop, as a fraction of `tolerance` (relative to
    // max |D^-1 q|, D = diag(sqrt(W_ii))).
    double subproblem_tolerance = 0.1;     // dimensionless, > 0
    // Proximal weight rho of the term rho/2 |D (r - r^k)|^2 (0: the plain fixed point).
    double proximal = 1e-2;                // dimensionless, >= 0
  } nlopt;

  // pg: accelerated projected gradient (APGD) on the cones, for the Coulomb problem.
  struct Pg {
    bool accelerate = true;                // Nesterov momentum (false: plain projected gradient)
    bool restart = true;                   // adaptive restart when g.(x+ - x) > 0 or the objective increases
    bool contact_scaling = true;           // per-contact Jacobi scaling from the diagonal blocks W_aa
    int power_iterations = 20;             // power iterations for the initial Lipschitz estimate L, >= 1
    double lipschitz_decrease = 0.9;       // L <- factor * L before each step (backtracking doubles it), in (0, 1]
    bool outer_loop = true;                // freeze s between updates (false: update s at every step)
    double outer_ratio = 1.0;              // update s when the frozen-s residual <= ratio * ||s(u) - s||, > 0
  } pg;

  // ipm: primal-dual interior point on the 2D LCP of the polyhedral cones (solvers/ipm.cpp).
  // Variables are scaled (max |q| = 1, mean W_NN = 1), so these are dimensionless.
  struct Ipm {
    double step_fraction = 0.995;          // fraction of the step to the boundary, in (0, 1)
    double initial_slack = 1.0;            // z0 = max(g0, 0) + this, > 0
    // De Saxce's term mu |u_T| linearised in the Newton step (false: lagged, taken from
    // the iterate and held fixed in the step; stalls, kept for comparison).
    bool linearise_friction = true;
    // Smoothing of |u_T| in that term: sqrt(u_T^2 + eps^2), eps = smoothing sqrt(gap)
    // (gap: the mean complementarity product z . lambda / p). 0: none (measured best:
    // smoothing 0.1 or 1 stalls near 1e-5 on fc2d_granularflowonwall_02020).
    double smoothing = 0.0;                // dimensionless, >= 0
    // Lag De Saxce's term (sign 0) at the contacts whose u_T the Newton direction carries
    // through 0, and solve once more (the linearisation undershoots at the kink).
    bool lag_sign_flips = true;
    double damping = 1e-10;                // delta I added to the Newton matrix (in lambda), >= 0
    int stall_iterations = 30;             // stop when the best err has not improved for this many, >= 1
    bool use_warm_start = false;           // start from options.warm_start's ray weights
    double warm_start_shift = 1e-2;        // lambda0 = max(weights, 0) + this (warm start), > 0
  } ipm;

  // Empty if the options are valid, else one line naming the option and what is wrong.
  std::string validate() const;
  // Also checks the options against the problem (warm start length).
  std::string validate(int problem_size) const;
};

}  // namespace nscd
#pragma GCC visibility pop
