// nsgs: projected / nonlinear Gauss-Seidel over contacts (Jean & Moreau 1992;
// Jourdan, Alart & Jean 1998). One iteration = one sweep over the contacts (a
// symmetric iteration = a forward and a backward sweep). For contact a:
//
//   b_a = q_a + sum_{c != a} W_ac r_c        (local free velocity, others frozen)
//   r_a <- (1 - omega) r_a + omega * local_solve(W_aa, b_a, mu_a)
//
// with the exact local solves of contact_local_solve.hpp, or (nsgs.step_rule other
// than exact) with projected steps of length rho_a fixed per contact from W_aa
// (contact_step_lengths, contact_projected_steps). W is read as d x d
// blocks row by row (formulation/block_matrix.hpp): one pass over W per sweep.
// The error of formulation.md §4 is evaluated every `check_every` sweeps with a
// separate u = W r + q, and (nsgs.predict_check) after a sweep whose cheap estimate
// kappa * ||(W_aa dr_a)_a|| / scale predicts the tolerance is reached: after an exact
// local update the error of contact a comes from its neighbours' later changes, of the
// size of the velocity changes W_aa dr_a; kappa calibrates the estimate against the
// last evaluation (made after the first sweep, whenever the estimate has fallen a
// decade since, and after 25 % more sweeps). The best iterate is kept and returned.

#include "formulation/block_matrix.hpp"
#include "formulation/error.hpp"
#include "solvers/backends.hpp"
#include "solvers/contact_local_solve.hpp"
#include "solvers/monitor.hpp"

#include <algorithm>
#include <numeric>
#include <random>

namespace nscd {

namespace {

class NsgsSolver final : public Solver {
 public:
  std::string name() const override { return "nsgs"; }
  SolverReport solve(const LocalProblem& problem, const SolverOptions& options,
                     Solution& solution) override;
};

// Scratch and state of one solve, as flat arrays.
template <int D>
struct NsgsWork {
  const BlockSparseMatrix& W;
  const double* q;   // d*nc
  const double* mu;  // nc
  double omega;
  int local_iterations;
  NsgsStepRule step_rule;
  int projection_steps;
  const double* rho;             // d*nc: per-contact diagonal steps (step rules other than exact)
  int skip_after;                // see SolverOptions::Nsgs
  int revisit_every;
  std::vector<int>& zero_updates;  // nc: consecutive updates that left r_a = 0
  double change_sq = 0.0;          // this sweep's sum of ||W_aa (r_a new - r_a old)||^2

  // One visit of contact a in sweep `sweep`: skipped while its impulse has stayed zero
  // (LMGC90's skipping), else updated.
  void visit(int a, double* r, int sweep) {
    if (skip_after > 0 && zero_updates[a] >= skip_after && sweep % revisit_every != 0) return;
    update(a, r);
    bool zero = true;
    for (int i = 0; i < D; ++i) zero = zero && r[a * D + i] == 0.0;
    zero_updates[a] = zero ? zero_updates[a] + 1 : 0;
  }

  // One contact update (the formula in the file comment).
  void update(int a, double* r) {
    constexpr int DD = D * D;
    double b[D];
    for (int i = 0; i < D; ++i) b[i] = q[a * D + i];
    const int diag = W.diagonal[a];
    for (int k = W.row_start[a]; k < W.row_start[a + 1]; ++k) {
      if (k == diag) continue;
      const double* blk = W.values.data() + static_cast<std::size_t>(k) * DD;
      const double* rc = r + W.column[k] * D;
      for (int i = 0; i < D; ++i)
        for (int j = 0; j < D; ++j) b[i] += blk[i * D + j] * rc[j];
    }
    double* ra = r + a * D;
    double rnew[D];
    for (int i = 0; i < D; ++i) rnew[i] = ra[i];
    if (diag < 0) {
      // No diagonal block: W_aa = 0, u_a = b_a does not depend on r_a.
      // r_a = 0 is a solution when b_N >= 0; otherwise nothing can be done locally.
      for (int i = 0; i < D; ++i) rnew[i] = 0.0;
    } else {
      const double* A = W.values.data() + static_cast<std::size_t>(diag) * DD;
      if (step_rule != NsgsStepRule::exact)
        contact_projected_steps<D>(A, b, mu[a], rho + a * D, projection_steps, rnew);
      else if constexpr (D == 1)
        rnew[0] = (b[0] >= 0.0 || !(A[0] > 0.0)) ? 0.0 : -b[0] / A[0];  // projected GS on the LCP
      else if constexpr (D == 2)
        contact_local_solve_2d(A, b, mu[a], rnew);
      else
        contact_local_solve_3d(A, b, mu[a], rnew, local_iterations);
    }
    double rold[D];
    for (int i = 0; i < D; ++i) rold[i] = ra[i];
    if (omega == 1.0) {
      for (int i = 0; i < D; ++i) ra[i] = rnew[i];
    } else {
      for (int i = 0; i < D; ++i) ra[i] = (1.0 - omega) * ra[i] + omega * rnew[i];
      friction_cone_projection<D>(ra, mu[a]);  // keep r_a in K after relaxation
    }
    if (diag >= 0) {
      const double* A = W.values.data() + static_cast<std::size_t>(diag) * DD;
      for (int i = 0; i < D; ++i) {
        double du = 0.0;
        for (int j = 0; j < D; ++j) du += A[i * D + j] * (ra[j] - rold[j]);
        change_sq += du * du;
      }
    }
  }
};

template <int D>
SolverReport solve_fixed(const LocalProblem& problem, const SolverOptions& options,
                         Solution& solution, SolverReport report) {
  SolveMonitor monitor(options, report);
  const int nc = problem.contacts();
  const int m = problem.size();
  const BlockSparseMatrix W = BlockSparseMatrix::from_sparse(problem.W, D);
  std::vector<int> zero_updates(nc, 0);
  std::vector<double> rho;
  if (options.nsgs.step_rule != NsgsStepRule::exact) {
    rho.assign(static_cast<std::size_t>(m), 0.0);
    for (int a = 0; a < nc; ++a)
      if (W.diagonal[a] >= 0)
        contact_step_lengths<D>(W.values.data() + static_cast<std::size_t>(W.diagonal[a]) * D * D,
                                options.nsgs.step_rule, rho.data() + a * D);
  }
  NsgsWork<D> work{W, problem.q.data(), problem.mu.data(), options.nsgs.relaxation,
                   options.nsgs.local_max_iterations, options.nsgs.step_rule, options.nsgs.projection_steps,
                   rho.data(), options.nsgs.skip_after, options.nsgs.revisit_every, zero_updates};

  Vector r = options.warm_start.size() == m ? options.warm_start : Vector::Zero(m);
  for (int a = 0; a < nc; ++a) friction_cone_projection<D>(r.data() + a * D, problem.mu[a]);
  Vector u(m), best_r = r;
  double best_error = std::numeric_limits<double>::infinity();
  std::vector<int> order(nc);
  std::iota(order.begin(), order.end(), 0);
  std::mt19937_64 rng(options.nsgs.seed);

  // The predicted checks (nsgs.predict_check): scale = max(||q||, ||r||, ||u||) and
  // kappa = err / estimate at the last evaluation.
  const double q_norm = problem.q.norm();
  double scale = q_norm, kappa = 1.0, last_estimate = 0.0, evaluated_estimate = 0.0;
  int evaluated_iteration = 0;
  // Error at r, keeping the best iterate; returns err.
  auto evaluate = [&](int iteration) {
    W.multiply(r.data(), u.data());
    u += problem.q;
    const double e = local_error(problem, r, u).error;
    scale = std::max({q_norm, r.norm(), u.norm()});
    if (last_estimate > 0.0 && std::isfinite(e)) kappa = std::max(e / last_estimate, 1e-3);
    evaluated_estimate = last_estimate;
    evaluated_iteration = iteration;
    if (e < best_error || !std::isfinite(best_error)) {
      best_error = e;
      best_r = r;
    }
    return monitor.record(iteration, e);
  };

  bool stopped = evaluate(0);
  int iteration = 0;
  while (!stopped && iteration < options.max_iterations) {
    work.change_sq = 0.0;
    switch (options.nsgs.sweep) {
      case SweepOrder::forward:
        for (int a = 0; a < nc; ++a) work.visit(a, r.data(), iteration);
        break;
      case SweepOrder::backward:
        for (int a = nc - 1; a >= 0; --a) work.visit(a, r.data(), iteration);
        break;
      case SweepOrder::symmetric:
        for (int a = 0; a < nc; ++a) work.visit(a, r.data(), iteration);
        for (int a = nc - 1; a >= 0; --a) work.visit(a, r.data(), iteration);
        break;
      case SweepOrder::shuffled:
        std::shuffle(order.begin(), order.end(), rng);
        for (int a : order) work.visit(a, r.data(), iteration);
        break;
    }
    ++iteration;
    last_estimate = scale > 0.0 ? std::sqrt(work.change_sq) / scale : 0.0;
    // Evaluate when the prediction reaches the tolerance, and to recalibrate kappa after
    // the first sweep and whenever the estimate has fallen a decade since the last one.
    // A stall of the error that the estimate does not follow is caught by evaluating
    // again after 25 % more sweeps (and at least 5).
    const bool predicted = options.nsgs.predict_check &&
                           (kappa * last_estimate <= options.tolerance || evaluated_estimate == 0.0 ||
                            last_estimate <= 0.1 * evaluated_estimate ||
                            (4 * iteration >= 5 * evaluated_iteration && iteration - evaluated_iteration >= 5));
    if (iteration % options.check_every == 0 || iteration == options.max_iterations || predicted)
      stopped = evaluate(iteration);
    else if (monitor.seconds() >= options.time_limit)
      stopped = evaluate(iteration);
  }
  report.iterations = iteration;
  if (!stopped) monitor.hit_max_iterations();

  finish_local_solve(problem, options, best_r, solution, report);
  monitor.finish();
  return report;
}

SolverReport NsgsSolver::solve(const LocalProblem& problem, const SolverOptions& options,
                               Solution& solution) {
  SolverReport report;
  report.solver = name();
  if (!check_inputs(problem, options, report)) return report;
  if (problem.dimension == 1) return solve_fixed<1>(problem, options, solution, std::move(report));
  if (problem.dimension == 2) return solve_fixed<2>(problem, options, solution, std::move(report));
  return solve_fixed<3>(problem, options, solution, std::move(report));
}

}  // namespace

std::unique_ptr<Solver> make_nsgs_solver() { return std::make_unique<NsgsSolver>(); }

}  // namespace nscd
