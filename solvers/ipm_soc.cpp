// ipm on 3D problems: a primal-dual interior point on the second-order cones, De Saxce's
// term linearised (semismooth), in the contact form. Called by the ipm backend
// (solvers/ipm.cpp) for d = 3; the 2D path there works on the polyhedral cones instead.
//
// Per contact a, with D_a = diag(1, 1/mu_a, 1/mu_a) (so D_a^-1 = diag(1, mu_a, mu_a)), x_a = D_a r_a lies in the Lorentz cone
// L = { x : |x_T| <= x_0 } iff r_a is in the friction cone K_a, and w_a = D_a^-1 (u_a + s_a e_N)
// lies in L iff u_a + s_a e_N is in K_a*, with x . w = r . (u + s e_N) (formulation.md §3,
// De Saxce's s_a = mu_a |u_T,a|). The Coulomb problem is therefore
//
//   x in L ,  w in L ,  x o w = 0 ,   w = D^-1 (W D^-1 x + q + s(x) e_N) ,
//
// x o w = (x . w, x_0 w_T + w_0 x_T) the Jordan product of L (Alizadeh & Goldfarb 2003,
// Math. Program. 95; for contact: Acary, Armand, Nguyen & Shpakovych 2023, "Second-order
// cone programming for frictional contact mechanics using interior point algorithm").
// Mehrotra's predictor-corrector on x o w = sigma gap e (e = (1, 0, 0), gap = x . w / nc)
// with the AHO direction (the Jordan product linearised as it is, no scaling):
//
//   L_w dx + L_x dw = sigma gap e - x o w  [- dx_aff o dw_aff in the corrector] ,
//   dw = A dx + F1 ,   F1 = D^-1 (u + s e_N) - w ,   A = D^-1 (I + E) W D^-1 ,
//
// L_x the arrow matrix [[x_0, x_T^T], [x_T, x_0 I]], E the linearised De Saxce term
// ds_a = mu_a t_a . du_T,a in contact a's normal row (t_a = u_T,a / |u_T,a|, 0 at u_T = 0):
// one sparse LU (UMFPACK) of (L_w + L_x A) per iteration, on W's pattern of 3 x 3 blocks
// (analysed once). Where the direction would turn a contact's u_T by more than a right angle
// (t . (u_T + du_T) < 0: across the kink of |u_T|, where the linearisation undershoots),
// that contact's E row is dropped and the direction computed once more (the 3D form of the
// 2D path's sign flips, IpmOptions::lag_sign_flips). The step is step_fraction of the
// largest that keeps x and w in L (a quadratic per cone). Only D^-1 = diag(1, mu, mu) is ever
// applied, so a frictionless contact needs no case of its own: r_T = mu x_T = 0 and
// w_T = mu u_T = 0, and its complementarity reduces to x_0 w_0 = 0.
//
// The variables are scaled as in 2D (largest |q| = 1, mean W_NN = 1); convergence is the
// error of formulation.md §4 on the unscaled r with u = W r + q, and the best iterate is
// returned. The warm start is used only with ipm.use_warm_start (moved into the interior).
// Measured on the corpus: docs/results/corpus.md.

#include "formulation/error.hpp"
#include "formulation/problem.hpp"
#include "solvers/ipm_progress.hpp"
#include "solvers/monitor.hpp"
#include "solvers/options.hpp"
#include "solvers/report.hpp"

#include <Eigen/UmfPackSupport>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

namespace nscd {

namespace {

using Triplet = Eigen::Triplet<double, int>;
using Block = Eigen::Matrix3d;

// Largest t in [0, 1] with v + t dv in L for every cone (v in the interior): per cone the
// smallest positive root of (v0 + t d0)^2 - |v_T + t d_T|^2 = 0, and of v0 + t d0 = 0.
double step_to_cone_boundary(const Vector& v, const Vector& dv) {
  double alpha = 1.0;
  const int nc = static_cast<int>(v.size() / 3);
  for (int a = 0; a < nc; ++a) {
    const double v0 = v[3 * a], v1 = v[3 * a + 1], v2 = v[3 * a + 2];
    const double d0 = dv[3 * a], d1 = dv[3 * a + 1], d2 = dv[3 * a + 2];
    const double qa = d0 * d0 - d1 * d1 - d2 * d2;  // (a t^2 + 2 b t + c)
    const double qb = v0 * d0 - v1 * d1 - v2 * d2;
    const double qc = v0 * v0 - v1 * v1 - v2 * v2;
    if (d0 < 0.0) alpha = std::min(alpha, -v0 / d0);
    if (std::abs(qa) < 1e-300) {
      if (qb < 0.0) alpha = std::min(alpha, -qc / (2.0 * qb));
      continue;
    }
    const double disc = qb * qb - qa * qc;
    if (disc < 0.0) continue;
    const double root = std::sqrt(disc);
    for (const double t : {(-qb - root) / qa, (-qb + root) / qa})
      if (t > 0.0) alpha = std::min(alpha, t);
  }
  return alpha;
}

// x o w per cone.
void jordan_product(const Vector& x, const Vector& w, Vector& out) {
  const int nc = static_cast<int>(x.size() / 3);
  for (int a = 0; a < nc; ++a) {
    const int i = 3 * a;
    out[i] = x[i] * w[i] + x[i + 1] * w[i + 1] + x[i + 2] * w[i + 2];
    out[i + 1] = x[i] * w[i + 1] + w[i] * x[i + 1];
    out[i + 2] = x[i] * w[i + 2] + w[i] * x[i + 2];
  }
}

Block arrow(const Vector& v, int a) {
  const double v0 = v[3 * a], v1 = v[3 * a + 1], v2 = v[3 * a + 2];
  Block L;
  L << v0, v1, v2, v1, v0, 0.0, v2, 0.0, v0;
  return L;
}

// The Newton system of one iteration on the fixed pattern of W's 3 x 3 blocks.
class SocNewton {
 public:
  SocNewton(const SparseMatrix& Ws, const Vector& mu, double damping) : Ws_(Ws), mu_(mu), damping_(damping) {
    nc_ = static_cast<int>(mu.size());
    // The block pattern of W (block (a, b) when any entry of it is stored), diagonal blocks included.
    std::vector<std::vector<int>> cols(nc_);
    for (int a = 0; a < nc_; ++a) cols[a].push_back(a);
    for (int j = 0; j < Ws.outerSize(); ++j)
      for (SparseMatrix::InnerIterator it(Ws, j); it; ++it) cols[it.row() / 3].push_back(j / 3);
    for (int a = 0; a < nc_; ++a) {
      std::sort(cols[a].begin(), cols[a].end());
      cols[a].erase(std::unique(cols[a].begin(), cols[a].end()), cols[a].end());
      for (const int b : cols[a]) pattern_.push_back({a, b});
    }
    W_blocks_.assign(pattern_.size(), Block::Zero());
    std::vector<std::size_t> first(nc_ + 1, 0);
    for (std::size_t k = 0; k < pattern_.size(); ++k) first[pattern_[k].first + 1] = k + 1;
    for (int a = 0; a < nc_; ++a) first[a + 1] = std::max(first[a + 1], first[a]);
    for (int j = 0; j < Ws.outerSize(); ++j)
      for (SparseMatrix::InnerIterator it(Ws, j); it; ++it) {
        const int a = it.row() / 3, b = j / 3;
        const auto begin = pattern_.begin() + static_cast<std::ptrdiff_t>(first[a]);
        const auto end = pattern_.begin() + static_cast<std::ptrdiff_t>(first[a + 1]);
        const auto k = std::lower_bound(begin, end, std::pair<int, int>{a, b}) - pattern_.begin();
        W_blocks_[k](it.row() % 3, j % 3) += it.value();
      }
    triplets_.reserve(9 * pattern_.size());
    t_.setZero(2 * nc_);
    lagged_.assign(nc_, 0);
  }

  // t_a = u_T / |u_T| at the iterate (u: scaled); no contact lagged yet.
  void set_point(const Vector& u) {
    for (int a = 0; a < nc_; ++a) {
      const double t1 = u[3 * a + 1], t2 = u[3 * a + 2], n = std::hypot(t1, t2);
      t_[2 * a] = n > 0.0 ? t1 / n : 0.0;
      t_[2 * a + 1] = n > 0.0 ? t2 / n : 0.0;
    }
    std::fill(lagged_.begin(), lagged_.end(), 0);
  }
  // Drops E's row of the contacts whose u_T the direction du (scaled velocities) turns past a
  // right angle; returns how many.
  int lag_turns(const Vector& u, const Vector& du) {
    int count = 0;
    for (int a = 0; a < nc_; ++a) {
      if (lagged_[a]) continue;
      const double u1 = u[3 * a + 1], u2 = u[3 * a + 2];
      if ((u1 + du[3 * a + 1]) * u1 + (u2 + du[3 * a + 2]) * u2 < 0.0) {
        lagged_[a] = 1;
        ++count;
      }
    }
    return count;
  }

  // The velocity change W D^-1 v of a direction v of x (scaled).
  const Vector& velocity_change(const Vector& v) {
    scaled_.resize(v.size());
    for (int a = 0; a < nc_; ++a) {
      scaled_[3 * a] = v[3 * a];
      scaled_[3 * a + 1] = mu_[a] * v[3 * a + 1];
      scaled_[3 * a + 2] = mu_[a] * v[3 * a + 2];
    }
    du_ = Ws_ * scaled_;
    return du_;
  }
  // A v = D^-1 (I + E) W D^-1 v.
  void apply_A(const Vector& v, Vector& out) {
    velocity_change(v);
    for (int a = 0; a < nc_; ++a) {
      const double e1 = lagged_[a] ? 0.0 : mu_[a] * t_[2 * a], e2 = lagged_[a] ? 0.0 : mu_[a] * t_[2 * a + 1];
      out[3 * a] = du_[3 * a] + e1 * du_[3 * a + 1] + e2 * du_[3 * a + 2];
      out[3 * a + 1] = mu_[a] * du_[3 * a + 1];
      out[3 * a + 2] = mu_[a] * du_[3 * a + 2];
    }
  }
  // Factorises L_w + L_x A (+ damping I) at (x, w).
  bool factorize(const Vector& x, const Vector& w) {
    triplets_.clear();
    for (std::size_t k = 0; k < pattern_.size(); ++k) {
      const int a = pattern_[k].first, b = pattern_[k].second;
      // Block (a, b) of L_x A: L_x,a D_a^-1 (I + E_a) W_ab D_b^-1, D^-1 = diag(1, mu, mu).
      Block left = Block::Identity();
      if (!lagged_[a]) {
        left(0, 1) = mu_[a] * t_[2 * a];
        left(0, 2) = mu_[a] * t_[2 * a + 1];
      }
      left.row(1) *= mu_[a];
      left.row(2) *= mu_[a];
      Block K = arrow(x, a) * left * W_blocks_[k];
      K.col(1) *= mu_[b];
      K.col(2) *= mu_[b];
      if (a == b) K += arrow(w, a) + damping_ * Block::Identity();
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) triplets_.emplace_back(3 * a + i, 3 * b + j, K(i, j));
    }
    K_.resize(3 * nc_, 3 * nc_);
    K_.setFromTriplets(triplets_.begin(), triplets_.end());
    if (!analysed_) {
      lu_.analyzePattern(K_);
      if (lu_.info() != Eigen::Success) return false;
      analysed_ = true;
    }
    lu_.factorize(K_);
    return lu_.info() == Eigen::Success;
  }
  // (L_w + L_x A) dx = rhs - L_x F1 , dw = A dx + F1.
  bool direction(const Vector& x, const Vector& F1, const Vector& rhs, Vector& dx, Vector& dw) {
    b_ = rhs;
    for (int a = 0; a < nc_; ++a) b_.segment<3>(3 * a) -= arrow(x, a) * F1.segment<3>(3 * a);
    dx = lu_.solve(b_);
    if (lu_.info() != Eigen::Success || !dx.allFinite()) return false;
    dw.resize(dx.size());
    apply_A(dx, dw);
    dw += F1;
    return true;
  }

 private:
  const SparseMatrix& Ws_;
  const Vector& mu_;
  double damping_;
  int nc_ = 0;
  std::vector<std::pair<int, int>> pattern_;  // block (row a, column b), sorted
  std::vector<Block> W_blocks_;               // W's block on each pattern entry
  std::vector<Triplet> triplets_;
  SparseMatrix K_;
  Eigen::UmfPackLU<SparseMatrix> lu_;
  bool analysed_ = false;
  Vector t_;                          // u_T / |u_T| per contact (2 nc)
  std::vector<unsigned char> lagged_;  // E's row dropped (1) for this iteration
  Vector scaled_, du_, b_;
};

}  // namespace

// The 3D path of the ipm backend (solvers/ipm.cpp): returns the best iterate's impulses.
Vector ipm_soc_impulses(const LocalProblem& problem, const SparseMatrix& W, const SolverOptions& options,
                        const Vector& warm_start, SolveMonitor& monitor, SolverReport& report) {
  const auto& settings = options.ipm;
  const int nc = problem.contacts(), m = 3 * nc;
  Vector best_r = Vector::Zero(m);
  // Scaling: largest |q| = 1, mean W_NN = 1 (u = V u', r = R r').
  double wnn = 0.0;
  for (int a = 0; a < nc; ++a) wnn += W.coeff(3 * a, 3 * a);
  wnn = wnn > 0.0 ? wnn / nc : 1.0;
  const double qmax = problem.q.lpNorm<Eigen::Infinity>();
  const double V = qmax > 0.0 ? qmax : 1.0, R = V / wnn;
  const SparseMatrix Ws = W * (R / V);
  const Vector qs = problem.q / V;
  const Vector& mu = problem.mu;

  // r = 0 solves the problems whose q opens every contact, which the interior start only
  // approaches: take it when it meets the tolerance (q = 0 included).
  {
    const Vector zero = Vector::Zero(m);
    const double zero_error = local_error(problem, zero, problem.q).error;
    if (zero_error <= options.tolerance) {
      monitor.record(0, zero_error, zero);
      report.iterations = 0;
      return zero;
    }
  }
  SocNewton newton(Ws, mu, settings.damping);
  Vector x = Vector::Zero(m), w = Vector::Zero(m);
  for (int a = 0; a < nc; ++a) x[3 * a] = w[3 * a] = settings.initial_slack;
  if (settings.use_warm_start && warm_start.size() == m) {
    // From the warm start (ipm.use_warm_start): x = D r and w = D^-1 (u + s e_N), each moved
    // into the interior of L by warm_start_shift (scaled units) past its cone's boundary.
    const Vector rs = warm_start / R;
    const Vector us = Ws * rs + qs;
    for (int a = 0; a < nc; ++a) {
      const double s = mu[a] * std::hypot(us[3 * a + 1], us[3 * a + 2]);
      const double inverse_mu = mu[a] > 0.0 ? 1.0 / mu[a] : 0.0;  // x_T is free where mu = 0 (r_T = 0)
      const Eigen::Vector3d xa(rs[3 * a], inverse_mu * rs[3 * a + 1], inverse_mu * rs[3 * a + 2]);
      const Eigen::Vector3d wa(us[3 * a] + s, mu[a] * us[3 * a + 1], mu[a] * us[3 * a + 2]);
      x.segment<3>(3 * a) = xa;
      w.segment<3>(3 * a) = wa;
      x[3 * a] = std::max(xa[0], xa.tail<2>().norm()) + settings.warm_start_shift;
      w[3 * a] = std::max(wa[0], wa.tail<2>().norm()) + settings.warm_start_shift;
    }
  }
  Vector r(m), u(m), F1(m), rhs(m), dx(m), dw(m), dx_aff(m), dw_aff(m), xw(m), corr(m);
  Vector r_unscaled(m), u_unscaled(m);
  IpmProgress progress;
  int iteration = 0;
  bool stopped = false;
  while (true) {
    // r = D^-1 x, u = W r + q (scaled).
    for (int a = 0; a < nc; ++a) {
      r[3 * a] = x[3 * a];
      r[3 * a + 1] = mu[a] * x[3 * a + 1];
      r[3 * a + 2] = mu[a] * x[3 * a + 2];
    }
    u.noalias() = Ws * r;
    u += qs;
    r_unscaled = R * r;
    u_unscaled = V * u;
    const double error = local_error(problem, r_unscaled, u_unscaled).error;
    if (progress.improves(error)) best_r = r_unscaled;
    if (monitor.record(iteration, error, r_unscaled) || progress.stalled(settings.stall_iterations, report)) {
      stopped = true;
      break;
    }
    if (iteration >= options.max_iterations) break;
    // F1 = D^-1 (u + s e_N) - w.
    for (int a = 0; a < nc; ++a) {
      const double s = mu[a] * std::hypot(u[3 * a + 1], u[3 * a + 2]);
      F1[3 * a] = u[3 * a] + s - w[3 * a];
      F1[3 * a + 1] = mu[a] * u[3 * a + 1] - w[3 * a + 1];
      F1[3 * a + 2] = mu[a] * u[3 * a + 2] - w[3 * a + 2];
    }
    const double gap = x.dot(w) / nc;
    newton.set_point(u);
    double sigma = 0.0;
    const auto newton_direction = [&]() {
      if (!newton.factorize(x, w)) {
        return ipm_linear_solve_failed(report, "the Newton matrix could not be factorised", iteration);
      }
      // Predictor: the affine-scaling direction (sigma = 0).
      jordan_product(x, w, xw);
      rhs = -xw;
      if (!newton.direction(x, F1, rhs, dx_aff, dw_aff)) {
        return ipm_linear_solve_failed(report, "the Newton solve failed", iteration);
      }
      const double alpha_aff = std::min(step_to_cone_boundary(x, dx_aff), step_to_cone_boundary(w, dw_aff));
      const double gap_aff = (x + alpha_aff * dx_aff).dot(w + alpha_aff * dw_aff) / nc;
      sigma = std::clamp(std::pow(gap_aff / gap, 3.0), 0.0, 1.0);
      // Corrector: second-order term and centring.
      jordan_product(dx_aff, dw_aff, corr);
      rhs = -xw - corr;
      for (int a = 0; a < nc; ++a) rhs[3 * a] += sigma * gap;
      if (!newton.direction(x, F1, rhs, dx, dw)) {
        return ipm_linear_solve_failed(report, "the Newton solve failed", iteration);
      }
      return true;
    };
    bool solved = newton_direction();
    if (solved && settings.lag_sign_flips) {
      if (newton.lag_turns(u, newton.velocity_change(dx)) > 0) solved = newton_direction();
    }
    if (!solved) {
      stopped = true;
      break;
    }
    const double alpha =
        std::min(1.0, settings.step_fraction * std::min(step_to_cone_boundary(x, dx), step_to_cone_boundary(w, dw)));
    if (options.verbosity >= 3)
      std::fprintf(stderr, "[ipm] it %d err %.3e gap %.3e sigma %.2e alpha %.3e |F1| %.3e\n", iteration, error, gap,
                   sigma, alpha, F1.lpNorm<Eigen::Infinity>());
    x += alpha * dx;
    w += alpha * dw;
    ++iteration;
  }
  report.iterations = iteration;
  if (!stopped) monitor.hit_max_iterations();
  return best_r;
}

}  // namespace nscd
