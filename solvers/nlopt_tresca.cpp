// nlopt: a generic-optimiser reference for 2D problems, the Tresca fixed point
// (Panagiotopoulos 1975; Haslinger, Hlavacek & Necas 1996: successive approximations
// for Coulomb friction), each Tresca problem solved by NLopt's bound-constrained
// L-BFGS (Luksan's limited-memory variable metric code, NLOPT_LD_LBFGS).
//
// Outer iteration k freezes the friction bound g_a = mu_a r_N,a^k and, for a
// non-symmetric W = S + N (S = (W + W^T)/2), the skew coupling N r^k, and solves the
// box-constrained QP from r^k:
//
//   min 1/2 r.S r + (q + N r^k).r + rho/2 |D (r - r^k)|^2
//   s.t. r_N,a >= 0 ,  -g_a <= r_T,a <= g_a                 D = diag(sqrt(S_ii))
//
// Its KKT conditions are Coulomb's law with the threshold g_a in place of mu_a r_N,a,
// u = W r + q plus the proximal term rho D^2 (r - r^k), so a fixed point r = r^k
// solves the Coulomb problem with the true W: the skew part enters as a splitting
// (Cottle, Pang & Stone 1992, §5.2), it is not dropped. The proximal term (Rockafellar
// 1976) makes each QP strongly convex when W is only PSD or rank-deficient, so that
// r^k -> r^{k+1} is a well-defined map; rho = 0 gives the plain fixed point, which
// stalls near 1e-5 on the rank-deficient fc2d_02020 shared problem. Convergence is
// not guaranteed in general (the fixed point contracts for small mu). One outer
// step = one iteration of the report.
//
// NLopt works in x = sigma D r (Jacobi scaling: H has a unit diagonal). Luksan's code
// has absolute thresholds of 1e-8 (its projected-gradient stop, snapping onto bounds);
// sigma makes them mean subproblem_tolerance * tolerance relative to max |D^-1 q| (the
// problem is positively homogeneous in q).

#include "formulation/cone.hpp"
#include "formulation/error.hpp"
#include "solvers/monitor.hpp"
#include "solvers/solver.hpp"

#include <nlopt.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace nscd {

namespace {

// NLopt's objective: the QP of one outer iteration in x, 1/2 x.H x + p.x with
// H = D^-1 S D^-1 + rho I and p = sigma D^-1 (q + N r^k) - rho x^k, evaluated from the
// start x0 as d.(g0 + 1/2 H d) + level, d = x - x0, g0 = H x0 + p: its round-off is
// then of the size of the decrease, not of |x|^2 (which would stall L-BFGS near a
// relative gradient of sqrt(machine epsilon)). Luksan's line search takes its first
// step from |f| (min(sqrt|f|, |f|/10) is its guess of the decrease), hence the level:
// -10 |P(x0 - g0) - x0|^2 (P: the projection onto the box) gives a unit first step.
struct TrescaObjective {
  SparseMatrix H;
  Vector start;           // x0
  Vector start_gradient;  // g0
  double level = 0.0;
  Vector step, curvature;  // scratch: d and H d

  // Sets the start point and the level for the bounds [lower, upper].
  void restart(const std::vector<double>& x0, const Vector& linear, const std::vector<double>& lower,
               const std::vector<double>& upper) {
    start = Eigen::Map<const Vector>(x0.data(), static_cast<int>(x0.size()));
    start_gradient = H * start + linear;
    double step_squared = 0.0;  // |P(x0 - g0) - x0|^2, P: projection onto the box
    for (int i = 0; i < start.size(); ++i) {
      const double d = std::clamp(x0[i] - start_gradient[i], lower[i], upper[i]) - x0[i];
      step_squared += d * d;
    }
    level = -10.0 * step_squared;
  }

  static double evaluate(unsigned n, const double* x, double* grad, void* data) {
    auto& self = *static_cast<TrescaObjective*>(data);
    self.step = Eigen::Map<const Vector>(x, n) - self.start;
    self.curvature.noalias() = self.H * self.step;
    if (grad) Eigen::Map<Vector>(grad, n) = self.start_gradient + self.curvature;
    return self.step.dot(self.start_gradient + 0.5 * self.curvature) + self.level;
  }
};

class NloptTrescaSolver final : public Solver {
 public:
  std::string name() const override { return "nlopt"; }

 protected:
  Vector iterate(const LocalProblem& problem, const SolverOptions& options, const Vector& warm_start,
                 SolveMonitor& monitor, SolverReport& report) override;
};

Vector NloptTrescaSolver::iterate(const LocalProblem& problem, const SolverOptions& options, const Vector& warm_start,
                                  SolveMonitor& monitor, SolverReport& report) {
  const int nc = problem.contacts();
  const int m = problem.size();

  Vector r = warm_start.size() == m ? warm_start : Vector::Zero(m);
  for (int a = 0; a < nc; ++a) friction_cone_projection<2>(r.data() + 2 * a, problem.mu[a]);
  Vector best_r = r;
  double best_error = std::numeric_limits<double>::infinity();
  auto evaluate = [&](int iteration) {
    const double e = local_error(problem, r).error;
    if (e < best_error || !std::isfinite(best_error)) {
      best_error = e;
      best_r = r;
    }
    return monitor.record(iteration, e, r);
  };

  bool stopped = evaluate(0);
  int iteration = 0;
  if (!stopped) {
    const SparseMatrix Wt = problem.W.transpose();
    const SparseMatrix S = 0.5 * (problem.W + Wt);
    SparseMatrix N = 0.5 * (problem.W - Wt);
    N.prune([](int, int, double value) { return value != 0.0; });
    // D; a non-positive diagonal entry (a component W does not move) takes the largest.
    const Vector diagonal = S.diagonal();
    const double largest = diagonal.maxCoeff();
    Vector jacobi(m);
    for (int i = 0; i < m; ++i)
      jacobi[i] = std::sqrt(diagonal[i] > 0.0 ? diagonal[i] : (largest > 0.0 ? largest : 1.0));
    // sigma; q = 0 here only with a warm start that is not a solution.
    const double q_max = problem.q.cwiseQuotient(jacobi).cwiseAbs().maxCoeff();
    constexpr double luksan_threshold = 1e-8;
    const double sigma = luksan_threshold / (options.nlopt.subproblem_tolerance * options.tolerance *
                                             (q_max > 0.0 ? q_max : 1.0));
    const Vector to_x = sigma * jacobi;  // x = to_x .* r
    const double rho = options.nlopt.proximal;

    TrescaObjective objective;
    objective.H = jacobi.cwiseInverse().asDiagonal() * S * jacobi.cwiseInverse().asDiagonal();
    if (rho > 0.0) {
      SparseMatrix identity(m, m);
      identity.setIdentity();
      objective.H += rho * identity;
    }

    nlopt::opt optimiser(nlopt::LD_LBFGS, static_cast<unsigned>(m));
    optimiser.set_min_objective(TrescaObjective::evaluate, &objective);
    optimiser.set_xtol_rel(options.nlopt.xtol_rel);
    optimiser.set_ftol_rel(options.nlopt.ftol_rel);
    optimiser.set_maxeval(options.nlopt.max_evaluations);
    optimiser.set_vector_storage(static_cast<unsigned>(options.nlopt.vector_storage));
    std::vector<double> lower(m, 0.0), upper(m, HUGE_VAL), x(m), x_start(m);

    while (!stopped && iteration < options.max_iterations) {
      // Freeze g = mu r_N, N r and the proximal centre at r^k; start from x^k.
      for (int i = 0; i < m; ++i) x_start[i] = to_x[i] * r[i];
      for (int a = 0; a < nc; ++a) {
        const double bound = to_x[2 * a + 1] * problem.mu[a] * r[2 * a];
        lower[2 * a + 1] = -bound;
        upper[2 * a + 1] = bound;
        x_start[2 * a + 1] = std::clamp(x_start[2 * a + 1], -bound, bound);
      }
      const Vector linear = sigma * (problem.q + N * r).cwiseQuotient(jacobi) -
                            rho * Eigen::Map<const Vector>(x_start.data(), m);
      objective.restart(x_start, linear, lower, upper);
      x = x_start;
      ++iteration;
      std::string failure;
      try {
        optimiser.set_lower_bounds(lower);
        optimiser.set_upper_bounds(upper);
        if (std::isfinite(options.time_limit))
          optimiser.set_maxtime(std::max(options.time_limit - monitor.seconds(), 1e-3));
        double value = 0.0;
        optimiser.optimize(x, value);
      } catch (const nlopt::roundoff_limited&) {
        // Round-off ended the search near the minimiser: x is the best point found.
      } catch (const std::exception& error) {
        failure = error.what();
      }
      // On a failure NLopt still returns its best point: keep going while it moves.
      if (!failure.empty() && x == x_start) {
        report.status = SolverStatus::diverged;
        report.message = "NLopt L-BFGS failed without progress in outer iteration " +
                         std::to_string(iteration) + " (" + failure + ")";
        stopped = true;
        break;
      }
      r = Eigen::Map<const Vector>(x.data(), m).cwiseQuotient(to_x);
      if (iteration % options.check_every == 0 || iteration == options.max_iterations ||
          monitor.seconds() >= options.time_limit)
        stopped = evaluate(iteration);
    }
  }
  report.iterations = iteration;
  if (!stopped) monitor.hit_max_iterations();
  return best_r;
}

}  // namespace

}  // namespace nscd

// The registry's weak reference to this backend (solvers/solver.cpp): defined only in the
// nscd::nlopt library, which is what makes the registry list nlopt.
extern "C" __attribute__((visibility("default"))) const nscd::SolverEntry* nscd_nlopt_solver_entry() {
  using namespace nscd;
  static const SolverEntry entry{
      .name = "nlopt",
      .description = "Tresca fixed point on the friction bound, each box-constrained QP by NLopt's L-BFGS (2D reference)",
      .make = [] { return std::make_unique<NloptTrescaSolver>(); },
      .supports_3d = false,
      .validate_options = [](const SolverOptions& options) { return options.nlopt.validate(); },
  };
  return &entry;
}
