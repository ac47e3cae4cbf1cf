// pg: accelerated projected gradient on the product of friction cones, for the
// Coulomb problem itself (De Saxce's correction s inside the iteration): APGD of
// Mazhar, Heyn, Negrut & Tasora, ACM TOG 34(3):32, 2015, with the adaptive restart
// of O'Donoghue & Candes, Found. Comput. Math. 15:715-732, 2015.
//
// Per-contact scaling, a change of variables that is exact for Coulomb's law
// (formulation.md §3). With D_a = diag(d_N, d_T, d_T) from the diagonal block W_aa
// (d_T the mean of its tangential diagonal) and x = D^1/2 r:
//
//   W' = D^-1/2 W D^-1/2,   q' = D^-1/2 q,   mu'_a = mu_a sqrt(d_T / d_N)
//
// is again a Coulomb problem: r in K_mu iff x in K_mu', D^-1/2 s(u) = s'(u') =
// (mu' ||u'_T||, 0, ...), u + s in K*_mu iff D^-1/2 (u + s) in K*_mu', and the
// complementarity products agree. It is solved in x: the step 1/L in x is a step
// 1/(L d) per component in r (Jacobi-scaled APGD), the cure for badly scaled W.
//
// One iteration, with u'(y) = W' y + q':
//
//   g   = u'(y) + s                               s = s'(u'(y)) every step, or frozen
//   x+  = P_K'( y - g / L )                       L <- lipschitz_decrease L first, then
//                                                 L <- 2 L while (x+ - y).W'(x+ - y) > L ||x+ - y||^2
//   th+ : th+^2 = (1 - th+) th^2,  beta = th (1 - th) / (th^2 + th+),  th_0 = 1
//   y+  = x+ + beta (x+ - x)                      (beta = 0: plain projected gradient)
//   restart (th = 1, beta = 0) when g.(x+ - x) > 0 or f(x+) > f(x),
//   f(x) = 1/2 x.W'x + (q' + s).x  with the current s.
//
// Any fixed point x = P_K'(x - (u'(x) + s'(u'(x))) / L) solves the problem (the
// natural map, formulation.md §4). Frozen s (outer_loop, Acary, Cadoux, Lemarechal
// & Malick, 2011): APGD works on the convex QP min f over K'; s <- s'(u'(x)) when
// the QP's natural-map residual ||x - P_K'(x - u'(x) - s)|| <= outer_ratio
// ||s'(u'(x)) - s||; the momentum is kept and the restart tests judge it.
//
// L starts from power iterations on the symmetric part of W' (W may be
// non-symmetric, rank-deficient or slightly indefinite; the step uses W' y + q'
// itself). W' y is never multiplied: it is W' x + beta (W' x - W' x_prev). So one
// product W' x+ per iteration, plus one per backtracking step. Iterations count
// steps; err (formulation.md §4) is evaluated in the original variables after
// every step, and the best iterate is returned.

#include "formulation/block_matrix.hpp"
#include "formulation/cone.hpp"
#include "formulation/error.hpp"
#include "solvers/monitor.hpp"
#include "solvers/solver.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>

namespace nscd {

namespace {

// The part of a solve that depends only on W, mu and the scaling options: W in block rows,
// scaled (W'), the scales D^-1/2, mu' and the power-iteration estimate of L. The solver
// keeps it and reuses it when the next solve has the same W (its pattern and values, entry
// by entry), mu, dimension and options, as a time step's second backend does: the
// stepper's tries (StepOptions::fallback_after) solve one problem from several iterates,
// and the set-up (20 power iterations, each two block products) costs far more than a
// comparison pass over W.
struct PgSetup {
  // The key, a copy of the inputs (W in compressed CSC).
  int dimension = 0;
  bool contact_scaling = false;
  int power_iterations = 0;
  std::vector<int> outer, inner;
  std::vector<double> values;
  Vector mu;
  bool valid = false;
  // The set-up.
  BlockSparseMatrix W;
  Vector scale, mu_scaled;
  double lipschitz = 1.0;

  bool matches(const LocalProblem& p, const SolverOptions::Pg& pg) const {
    const SparseMatrix& A = p.W;
    if (!valid || !A.isCompressed() || p.dimension != dimension || pg.contact_scaling != contact_scaling ||
        pg.power_iterations != power_iterations || A.outerSize() + 1 != static_cast<Eigen::Index>(outer.size()) ||
        A.nonZeros() != static_cast<Eigen::Index>(values.size()) || p.mu.size() != mu.size())
      return false;
    return std::equal(outer.begin(), outer.end(), A.outerIndexPtr()) &&
           std::equal(inner.begin(), inner.end(), A.innerIndexPtr()) &&
           std::equal(values.begin(), values.end(), A.valuePtr()) && p.mu == mu;
  }
};

class PgSolver final : public Solver {
 public:
  std::string name() const override { return "pg"; }

 protected:
  Vector iterate(const LocalProblem& problem, const SolverOptions& options, const Vector& warm_start,
                 SolveMonitor& monitor, SolverReport& report) override;

 private:
  PgSetup setup_;
};

// Backtracking doublings of L per step (a factor 2^60: only a non-finite W' x+ gets there).
constexpr int max_backtracking = 60;

// y = B^T x (y of length d nc, not aliasing x).
void multiply_transpose(const BlockSparseMatrix& B, const double* x, double* y) {
  const int d = B.dimension, dd = d * d;
  std::fill(y, y + static_cast<std::ptrdiff_t>(d) * B.block_rows, 0.0);
  for (int a = 0; a < B.block_rows; ++a) {
    const double* xa = x + a * d;
    for (int k = B.row_start[a]; k < B.row_start[a + 1]; ++k) {
      const double* blk = B.values.data() + static_cast<std::size_t>(k) * dd;
      double* yb = y + B.column[k] * d;
      for (int i = 0; i < d; ++i)
        for (int j = 0; j < d; ++j) yb[j] += blk[i * d + j] * xa[i];
    }
  }
}

// Largest |eigenvalue| of (B + B^T) / 2 by power iteration from a fixed positive
// pseudo-random start (0 when B is zero). v, Bv, BTv: scratch of length d nc.
double symmetric_part_norm(const BlockSparseMatrix& B, int iterations, Vector& v, Vector& Bv,
                           Vector& BTv) {
  std::uint64_t state = 0x9E3779B97F4A7C15ull;
  for (int i = 0; i < v.size(); ++i) {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    v[i] = 0.5 + static_cast<double>(state >> 11) * 0x1.0p-53;
  }
  double estimate = 0.0;
  for (int k = 0; k < iterations; ++k) {
    const double norm = v.norm();
    if (!(norm > 0.0) || !std::isfinite(norm)) break;
    v /= norm;
    B.multiply(v.data(), Bv.data());
    multiply_transpose(B, v.data(), BTv.data());
    v = 0.5 * (Bv + BTv);
    estimate = v.norm();
  }
  return estimate;
}

// Jacobi scaling of W in place (formula in the file comment): fills scale = D^-1/2
// per component and mu_scaled = mu'. Diagonal entries below 1e-12 times the largest
// (or an absent block) are raised to that floor.
template <int D>
void scale_by_contact(BlockSparseMatrix& W, const Vector& mu, Vector& scale, Vector& mu_scaled) {
  constexpr int DD = D * D;
  const int nc = W.block_rows;
  double largest = 0.0;
  for (int a = 0; a < nc; ++a)
    if (W.diagonal[a] >= 0)
      for (int i = 0; i < D; ++i)
        largest = std::max(largest, W.values[static_cast<std::size_t>(W.diagonal[a]) * DD + i * D + i]);
  const double floor = largest > 0.0 ? 1e-12 * largest : 1.0;
  for (int a = 0; a < nc; ++a) {
    double normal = floor, tangential = floor;
    if (W.diagonal[a] >= 0) {
      const double* blk = W.values.data() + static_cast<std::size_t>(W.diagonal[a]) * DD;
      double sum = 0.0;
      for (int i = 1; i < D; ++i) sum += blk[i * D + i];
      normal = std::max(blk[0], floor);
      tangential = std::max(sum / (D - 1), floor);
    }
    scale[a * D] = 1.0 / std::sqrt(normal);
    for (int i = 1; i < D; ++i) scale[a * D + i] = 1.0 / std::sqrt(tangential);
    mu_scaled[a] = mu[a] * std::sqrt(tangential / normal);
  }
  for (int a = 0; a < nc; ++a)
    for (int k = W.row_start[a]; k < W.row_start[a + 1]; ++k) {
      double* blk = W.values.data() + static_cast<std::size_t>(k) * DD;
      const double* row_scale = scale.data() + a * D;
      const double* column_scale = scale.data() + W.column[k] * D;
      for (int i = 0; i < D; ++i)
        for (int j = 0; j < D; ++j) blk[i * D + j] *= row_scale[i] * column_scale[j];
    }
}

// The set-up of PgSetup for `problem`, in place (its key included).
template <int D>
void build_setup(const LocalProblem& problem, const SolverOptions::Pg& pg, PgSetup& setup) {
  const int m = problem.size();
  setup.valid = false;
  setup.W = BlockSparseMatrix::from_sparse(problem.W, D);
  setup.scale = Vector::Ones(m);
  setup.mu_scaled = problem.mu;
  if (pg.contact_scaling) scale_by_contact<D>(setup.W, problem.mu, setup.scale, setup.mu_scaled);
  Vector v(m), Bv(m), BTv(m);
  setup.lipschitz = symmetric_part_norm(setup.W, pg.power_iterations, v, Bv, BTv);
  if (!(setup.lipschitz > 0.0) || !std::isfinite(setup.lipschitz)) setup.lipschitz = 1.0;
  const SparseMatrix& A = problem.W;
  if (!A.isCompressed()) return;  // not kept: the key reads the compressed arrays
  setup.dimension = D;
  setup.contact_scaling = pg.contact_scaling;
  setup.power_iterations = pg.power_iterations;
  setup.outer.assign(A.outerIndexPtr(), A.outerIndexPtr() + A.outerSize() + 1);
  setup.inner.assign(A.innerIndexPtr(), A.innerIndexPtr() + A.nonZeros());
  setup.values.assign(A.valuePtr(), A.valuePtr() + A.nonZeros());
  setup.mu = problem.mu;
  setup.valid = true;
}

template <int D>
Vector solve_fixed(const LocalProblem& problem, const SolverOptions& options, const Vector& warm_start,
                   SolveMonitor& monitor, SolverReport& report, PgSetup& setup) {
  const SolverOptions::Pg& pg = options.pg;
  const int nc = problem.contacts();
  const int m = problem.size();

  // The (scaled) problem: W', q', mu'; x = r / scale (set up here, or the last solve's).
  if (!setup.matches(problem, pg)) build_setup<D>(problem, pg, setup);
  const BlockSparseMatrix& W = setup.W;
  // W x by block rows over the threads (the same bits for any count).
  const int threads = resolved_threads(options.threads);
  const Vector& scale = setup.scale;
  const Vector& mu_scaled = setup.mu_scaled;
  const Vector q_scaled = scale.cwiseProduct(problem.q);

  // State and scratch, allocated once. x, x_prev: iterates in K'; y: extrapolated
  // point; Wx = W' x etc.; u_scaled = u'(x); correction[a] = s'_N of contact a.
  Vector x(m), x_prev(m), Wx(m), Wx_prev(m), y(m), Wy(m), gradient(m), x_new(m), Wx_new(m);
  Vector u_scaled(m), r(m), u(m), best_r(m), correction(nc);

  double lipschitz = setup.lipschitz;

  // s'(u') per contact.
  auto desaxce = [&](const Vector& velocity) {
    for (int a = 0; a < nc; ++a) {
      const double* ua = velocity.data() + a * D;
      correction[a] = mu_scaled[a] * ((D == 2) ? std::abs(ua[1]) : std::hypot(ua[1], ua[2]));
    }
  };

  // err (formulation.md §4) at x, in the original variables, from u_scaled = u'(x);
  // keeps the best iterate.
  double best_error = std::numeric_limits<double>::infinity();
  auto evaluate = [&]() {
    r = scale.cwiseProduct(x);
    u = u_scaled.cwiseQuotient(scale);
    const double e = local_error(problem, r, u, options.threads).error;
    if (e < best_error || !std::isfinite(best_error)) {
      best_error = e;
      best_r = r;
    }
    return e;
  };

  // Start: the warm start (projected onto K) or 0.
  if (warm_start.size() == m) r = warm_start;
  else r.setZero();
  for (int a = 0; a < nc; ++a) friction_cone_projection<D>(r.data() + a * D, problem.mu[a]);
  x = r.cwiseQuotient(scale);
  for (int a = 0; a < nc; ++a) friction_cone_projection<D>(x.data() + a * D, mu_scaled[a]);
  W.multiply(x.data(), Wx.data(), threads);
  x_prev = x;
  Wx_prev = Wx;
  u_scaled = Wx + q_scaled;
  desaxce(u_scaled);
  const double e0 = evaluate();
  bool stopped = monitor.record(0, e0, r);

  double theta = 1.0, beta = 0.0;
  int iteration = 0;
  // x . W' x at the current x, carried from one iteration's x_new to the next's x (the
  // same dot product of the same vectors, so the same bits as computing it again).
  double x_energy = (pg.accelerate && pg.restart) ? x.dot(Wx) : 0.0;
  while (!stopped && iteration < options.max_iterations) {
    y = x + beta * (x - x_prev);
    Wy = Wx + beta * (Wx - Wx_prev);
    gradient = Wy + q_scaled;
    if (!pg.outer_loop) desaxce(gradient);
    for (int a = 0; a < nc; ++a) gradient[a * D] += correction[a];

    // Projected step with backtracking on L.
    lipschitz *= pg.lipschitz_decrease;
    for (int doubling = 0;; ++doubling) {
      x_new = y - gradient / lipschitz;
      for (int a = 0; a < nc; ++a) friction_cone_projection<D>(x_new.data() + a * D, mu_scaled[a]);
      W.multiply(x_new.data(), Wx_new.data(), threads);
      const double curvature = (x_new - y).dot(Wx_new - Wy);
      if (doubling == max_backtracking || !(curvature > lipschitz * (x_new - y).squaredNorm()))
        break;  // the negated test also stops on NaN
      lipschitz *= 2.0;
    }

    // Momentum for the next step, or an adaptive restart.
    bool restart = !pg.accelerate;
    if (pg.accelerate && pg.restart) {
      const double x_new_energy = x_new.dot(Wx_new);
      double objective_change = 0.5 * (x_new_energy - x_energy) + q_scaled.dot(x_new - x);
      x_energy = x_new_energy;
      for (int a = 0; a < nc; ++a) objective_change += correction[a] * (x_new[a * D] - x[a * D]);
      restart = gradient.dot(x_new - x) > 0.0 || objective_change > 0.0;
    }
    if (restart) {
      theta = 1.0;
      beta = 0.0;
    } else {
      const double theta2 = theta * theta;
      const double theta_next = 0.5 * (std::sqrt(theta2 * theta2 + 4.0 * theta2) - theta2);
      beta = theta * (1.0 - theta) / (theta2 + theta_next);
      theta = theta_next;
    }
    x_prev.swap(x);
    x.swap(x_new);
    Wx_prev.swap(Wx);
    Wx.swap(Wx_new);
    ++iteration;

    u_scaled = Wx + q_scaled;
    const double e = evaluate();
    if (pg.outer_loop) {
      // Natural-map residual of the frozen-s QP at x, against the change of s.
      double qp_residual = 0.0, correction_change = 0.0;
      for (int a = 0; a < nc; ++a) {
        const double* ua = u_scaled.data() + a * D;
        const double* xa = x.data() + a * D;
        double z[D];
        for (int i = 0; i < D; ++i) z[i] = xa[i] - ua[i];
        z[0] -= correction[a];
        friction_cone_projection<D>(z, mu_scaled[a]);
        for (int i = 0; i < D; ++i) qp_residual += (xa[i] - z[i]) * (xa[i] - z[i]);
        const double ut = (D == 2) ? std::abs(ua[1]) : std::hypot(ua[1], ua[2]);
        const double change = mu_scaled[a] * ut - correction[a];
        correction_change += change * change;
      }
      if (qp_residual <= pg.outer_ratio * pg.outer_ratio * correction_change) desaxce(u_scaled);
    }
    if (iteration % options.check_every == 0 || iteration == options.max_iterations ||
        !(e > options.tolerance) || monitor.seconds() >= options.time_limit)
      stopped = monitor.record(iteration, e, r);
  }
  report.iterations = iteration;
  if (!stopped) monitor.hit_max_iterations();
  return best_r;
}

Vector PgSolver::iterate(const LocalProblem& problem, const SolverOptions& options, const Vector& warm_start,
                         SolveMonitor& monitor, SolverReport& report) {
  if (problem.dimension == 2) return solve_fixed<2>(problem, options, warm_start, monitor, report, setup_);
  return solve_fixed<3>(problem, options, warm_start, monitor, report, setup_);
}

}  // namespace

std::string PgOptions::validate() const {
  const PgOptions& pg = *this;  // the messages name the options as SolverOptions holds them
  std::ostringstream msg;
  if (pg.power_iterations < 1)
    msg << "pg.power_iterations must be >= 1 (got " << pg.power_iterations << ")";
  else if (!(pg.lipschitz_decrease > 0.0 && pg.lipschitz_decrease <= 1.0))
    msg << "pg.lipschitz_decrease must be in (0, 1] (got " << pg.lipschitz_decrease << ")";
  else if (!(pg.outer_ratio > 0.0) || !std::isfinite(pg.outer_ratio))
    msg << "pg.outer_ratio must be a finite number > 0 (got " << pg.outer_ratio << ")";
  return msg.str();
}

const SolverEntry& pg_entry() {
  static const SolverEntry entry{
      .name = "pg",
      .description = "accelerated projected gradient (APGD, adaptive restart, per-contact scaling) with De Saxce's correction",
      .make = [] { return std::make_unique<PgSolver>(); },
      .validate_options = [](const SolverOptions& options) { return options.pg.validate(); },
  };
  return entry;
}

}  // namespace nscd
