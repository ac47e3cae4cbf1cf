// fb-newton: semismooth Newton on the Fischer-Burmeister (FB) function.
// One iteration = one Newton step (or, when no Newton step passes the line search,
// one round of nsgs fallback sweeps).
//
// 2D: the LCP of formulation.md §3 (formulation/lcp.hpp), 0 <= z _|_ y = A z + c >= 0
// with z_a = (r_N, b+, b-, lambda). Per component (Fischer 1992, Optimization 24)
//   Phi_i(z) = sqrt(z_i^2 + y_i^2) - z_i - y_i ,
// and a generalised Jacobian row (De Luca, Facchinei & Kanzow 1996, Math. Prog. 75)
//   J_i = (z_i / n_i - 1) e_i^T + (y_i / n_i - 1) A_i ,   n_i = ||(z_i, y_i)|| > 0,
// at n_i = 0 the same with (z_i, y_i) replaced by (v_i, (A v)_i), v the indicator of
// those components (their element of the B-subdifferential).
//
// 3D: per contact, D = diag(1, 1/mu, 1/mu) maps the friction cone K onto the
// self-dual Lorentz cone L = { x : ||x_T|| <= x_0 } and D^-1 maps K* onto L, with
// x . y = r . (u + s) (formulation.md §3, De Saxce's s = (mu ||u_T||, 0, 0)):
//   x = D r = (r_N, r_T / mu),   y = D^-1 (u + s) = (u_N + mu ||u_T||, mu u_T),
//   r in K, u + s in K*, r . (u + s) = 0   <=>   x in L, y in L, x . y = 0,
// solved with the SOC FB function in the Jordan algebra of L (Fukushima, Luo & Tseng
// 2001, SIAM J. Optim. 12), x o y = (x . y, x_0 y_T + y_0 x_T),
//   Phi(x, y) = x + y - (x o x + y o y)^(1/2).
// The square root is the Loewner function of the spectral values l_1,2 = w_0 -+ ||w_T||
// of w = x^2 + y^2; its derivative (Chen, Chen & Tseng 2004, Math. Prog. 101) is
//   D_sqrt(w) = [[b, c h^T], [c h, a I + (b - a) h h^T]],   h = w_T / ||w_T||,
//   a = 1 / (s_1 + s_2),  b = (1/s_1 + 1/s_2) / 4,  c = (1/s_2 - 1/s_1) / 4,  s_i = sqrt(l_i),
// so dPhi = (I - 2 D_sqrt L_x) dx + (I - 2 D_sqrt L_y) dy with the arrow matrix
// L_x = [[x_0, x_T^T], [x_T, x_0 I]]. Where w is on the boundary of L (degenerate
// contacts) the Jacobian is taken at the smoothed w + eps^2 e, eps^2 = 1e-12 w_0, while
// the residual stays exact (Jacobian smoothing, Kanzow & Pieper 1999, SIAM J. Optim. 9).
// The nonsmooth De Saxce term enters with d||u_T||/du_T = u_T / ||u_T|| (0 at u_T = 0),
// an element of its generalised gradient. A frictionless contact uses
// Phi = (fb(r_N, u_N), r_T) with the scalar FB function.
//
// Both are unscaled, so that 1/2 ||Phi||^2 weighs impulses and velocities as the error
// measure does (formulation.md §4). Hyperstatic packings make W, hence J, singular
// (and rounding makes W slightly indefinite); the 2D LCP is singular in lambda at
// separated contacts and in b+ + b- at sticking ones. The Newton matrix is therefore
// regularised by a proximal term: J_rho = dPhi/dr with W + rho omega I in place of W
// (2D: A + rho omega I, omega_a = W_aa,NN per contact), i.e. one Newton step on the
// proximal-point subproblem centred at the iterate (Li, Fukushima, Qi & Yamashita 2004,
// Comput. Optim. Appl. 28). rho is controlled like a Levenberg-Marquardt parameter:
// divided by 10 and capped by err after a full step (rho -> 0 with the error: fast
// local convergence), multiplied by 4 (up to max_regularization) after a step shorter
// than 1/8. Globalisation: Armijo backtracking, Psi(z + t d) <= (1 - 2 sigma t) Psi(z)
// with Psi = 1/2 ||Phi||^2; rho x 10 when it fails; a few nsgs sweeps when every retry
// fails. The first Newton step starts after a few nsgs sweeps (hybrid start). The
// Jacobian's pattern is fixed (2D: A's pattern plus the diagonal; 3D: W's 3 x 3 block
// pattern plus the diagonal blocks): its sparse LU (KLU or UMFPACK) is analysed once
// and refactorised at every step.

#include "formulation/block_matrix.hpp"
#include "formulation/cone.hpp"
#include "formulation/error.hpp"
#include "formulation/lcp.hpp"
#include "solvers/monitor.hpp"
#include "solvers/solver.hpp"

#include <Eigen/KLUSupport>
#include <Eigen/UmfPackSupport>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>
#include <sstream>

namespace nscd {

// The sweeps of the warm-up and of the fallback: nsgs (solvers/nsgs.cpp), a declared
// dependency of this backend.
const SolverEntry& nsgs_entry();

namespace {

using Triplet = Eigen::Triplet<double, int>;
using LinearSolverKind = SolverOptions::FbNewton::LinearSolver;

// Relative smoothing of the SOC square root's Jacobian (see the file comment).
constexpr double kJacobianSmoothing = 1e-12;
// Smallest proximal coefficient of a retry (relative to W_NN), for rho near 0.
constexpr double kMinRetryRegularization = 1e-6;
// Control of rho after a step: x kRegularizationDecrease (and <= err) after a full
// step, x kRegularizationIncrease after a step shorter than kShortStep.
constexpr double kRegularizationDecrease = 0.1;
constexpr double kRegularizationIncrease = 4.0;
constexpr double kShortStep = 0.125;

class FbNewtonSolver final : public Solver {
 public:
  std::string name() const override { return "fb-newton"; }

 protected:
  Vector iterate(const LocalProblem& problem, const SolverOptions& options, const Vector& warm_start,
                 SolveMonitor& monitor, SolverReport& report) override;
};

// Position of entry (row, col) in a compressed column-major matrix that stores it.
int entry_position(const SparseMatrix& M, int row, int col) {
  const int* rows = M.innerIndexPtr();
  return static_cast<int>(std::lower_bound(rows + M.outerIndexPtr()[col], rows + M.outerIndexPtr()[col + 1], row) -
                          rows);
}

// omega_a = W_aa,NN per contact; the mean of the positive ones where it is not
// positive, 1 when none is.
Vector contact_scales(const LocalProblem& problem) {
  const int nc = problem.contacts(), d = problem.dimension;
  Vector omega(nc);
  double sum = 0.0;
  int positive = 0;
  for (int a = 0; a < nc; ++a) {
    omega[a] = problem.W.coeff(d * a, d * a);
    if (omega[a] > 0.0) {
      sum += omega[a];
      ++positive;
    }
  }
  const double fallback = positive > 0 ? sum / positive : 1.0;
  for (int a = 0; a < nc; ++a)
    if (!(omega[a] > 0.0)) omega[a] = fallback;
  return omega;
}

// The sparse LU of the Newton matrix: pattern analysed once, values factorised per step.
class NewtonLinearSystem {
 public:
  explicit NewtonLinearSystem(LinearSolverKind kind) : kind_(kind) {}

  bool analyze(const SparseMatrix& J) {
    if (kind_ == LinearSolverKind::klu) {
      klu_.analyzePattern(J);
      return klu_.info() == Eigen::Success;
    }
    umfpack_.analyzePattern(J);
    return umfpack_.info() == Eigen::Success;
  }
  bool factorize(const SparseMatrix& J) {
    if (kind_ == LinearSolverKind::klu) {
      klu_.factorize(J);
      return klu_.info() == Eigen::Success;
    }
    umfpack_.factorize(J);
    return umfpack_.info() == Eigen::Success;
  }
  // x = J^-1 b with the last factorisation; false on a non-finite result.
  bool solve(const Vector& b, Vector& x) {
    if (kind_ == LinearSolverKind::klu)
      x = klu_.solve(b);
    else
      x = umfpack_.solve(b);
    return x.allFinite();
  }

 private:
  LinearSolverKind kind_;
  Eigen::KLU<SparseMatrix> klu_;
  Eigen::UmfPackLU<SparseMatrix> umfpack_;
};

// sqrt(a^2 + b^2) - a - b without cancellation where a + b > 0.
inline double scalar_fischer_burmeister(double a, double b) {
  const double norm = std::sqrt(a * a + b * b), sum = a + b;
  return sum > 0.0 ? -2.0 * a * b / (norm + sum) : norm - sum;
}

// ---------------------------------------------------------------------------------
// 2D: the FB function of the LCP; unknowns z (4 per contact).
class LcpFischerBurmeister {
 public:
  LcpFischerBurmeister(const LocalProblem& problem, const Vector& omega) : problem_(problem) {
    Lcp lcp = lcp_from_local(problem);
    const int n = static_cast<int>(lcp.c.size());
    std::vector<Triplet> triplets;
    triplets.reserve(static_cast<std::size_t>(lcp.A.nonZeros()) + n);
    for (int j = 0; j < lcp.A.outerSize(); ++j)
      for (SparseMatrix::InnerIterator it(lcp.A, j); it; ++it) triplets.emplace_back(it.row(), j, it.value());
    for (int i = 0; i < n; ++i) triplets.emplace_back(i, i, 0.0);  // the diagonal, stored
    A_.resize(n, n);
    A_.setFromTriplets(triplets.begin(), triplets.end());
    A_.makeCompressed();
    c_ = std::move(lcp.c);
    jacobian_ = A_;
    diagonal_.resize(n);
    for (int i = 0; i < n; ++i) diagonal_[i] = entry_position(A_, i, i);
    proximal_.resize(n);
    for (int i = 0; i < n; ++i) proximal_[i] = omega[i / 4];
    y_.resize(n);
    da_.resize(n);
    db_.resize(n);
    degenerate_.resize(n);
    a_degenerate_.resize(n);
  }

  int unknowns() const { return static_cast<int>(c_.size()); }
  const SparseMatrix& jacobian() const { return jacobian_; }

  // phi = Phi(z); returns 1/2 ||phi||^2.
  double residual(const Vector& z, Vector& phi) {
    y_.noalias() = A_ * z;
    y_ += c_;
    for (int i = 0; i < unknowns(); ++i) phi[i] = scalar_fischer_burmeister(z[i], y_[i]);
    return 0.5 * phi.squaredNorm();
  }

  // J = diag(db) (A + rho omega I) + diag(da) at z (file comment).
  void assemble_jacobian(const Vector& z, double rho) {
    const int n = unknowns();
    y_.noalias() = A_ * z;
    y_ += c_;
    bool any_degenerate = false;
    for (int i = 0; i < n; ++i) {
      const double norm = std::sqrt(z[i] * z[i] + y_[i] * y_[i]);
      degenerate_[i] = norm > 0.0 ? 0.0 : 1.0;
      if (norm > 0.0) {
        da_[i] = z[i] / norm - 1.0;
        db_[i] = y_[i] / norm - 1.0;
      } else {
        any_degenerate = true;
      }
    }
    if (any_degenerate) {
      a_degenerate_.noalias() = A_ * degenerate_;
      for (int i = 0; i < n; ++i) {
        if (degenerate_[i] == 0.0) continue;
        const double norm = std::sqrt(1.0 + a_degenerate_[i] * a_degenerate_[i]);
        da_[i] = 1.0 / norm - 1.0;
        db_[i] = a_degenerate_[i] / norm - 1.0;
      }
    }
    const int* rows = A_.innerIndexPtr();
    const double* a = A_.valuePtr();
    double* j = jacobian_.valuePtr();
    for (int k = 0; k < A_.nonZeros(); ++k) j[k] = db_[rows[k]] * a[k];
    for (int i = 0; i < n; ++i) j[diagonal_[i]] += da_[i] + rho * proximal_[i] * db_[i];
  }

  // r = E z (lambda does not enter).
  void impulses(const Vector& z, Vector& r) const {
    for (int a = 0; a < problem_.contacts(); ++a) {
      r[2 * a] = z[4 * a];
      r[2 * a + 1] = z[4 * a + 1] - z[4 * a + 2];
    }
  }

  // The z of impulses r with u = W r + q.
  void unknowns_from(const Vector& r, const Vector& u, Vector& z) const { z = lcp_from_impulses(problem_, r, u); }

 private:
  const LocalProblem& problem_;
  SparseMatrix A_;  // the LCP matrix with its diagonal stored: the Jacobian's pattern
  Vector c_;
  SparseMatrix jacobian_;
  std::vector<int> diagonal_;  // position of (i, i) in A_ and jacobian_
  Vector proximal_;            // omega_a on the four rows of contact a
  Vector y_;                   // A z + c
  Vector da_, db_;             // the Jacobian's diagonal factors of e_i and A_i
  Vector degenerate_;          // indicator v of the components with (z_i, y_i) = 0
  Vector a_degenerate_;        // A v
};

// ---------------------------------------------------------------------------------
// 3D: the SOC FB function per contact; unknowns r (3 per contact).

// C = A B for 3 x 3 row-major matrices.
inline void multiply3(const double* A, const double* B, double* C) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) C[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
}

// phi = x + y - (x^2 + y^2)^(1/2) in the Jordan algebra of L; with mx, my (3 x 3
// row-major) = I - 2 D_sqrt L_x and I - 2 D_sqrt L_y when mx is given.
void soc_fischer_burmeister(const double* x, const double* y, double* phi, double* mx, double* my) {
  const double w0 = x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + y[0] * y[0] + y[1] * y[1] + y[2] * y[2];
  const double wt[2] = {2.0 * (x[0] * x[1] + y[0] * y[1]), 2.0 * (x[0] * x[2] + y[0] * y[2])};
  const double wt_norm = std::hypot(wt[0], wt[1]);
  const double h[2] = {wt_norm > 0.0 ? wt[0] / wt_norm : 1.0, wt_norm > 0.0 ? wt[1] / wt_norm : 0.0};
  const double l1 = std::max(w0 - wt_norm, 0.0), l2 = w0 + wt_norm;
  const double s1 = std::sqrt(l1), s2 = std::sqrt(l2);
  const double root0 = 0.5 * (s1 + s2), root_t = 0.5 * (s2 - s1);
  phi[0] = x[0] + y[0] - root0;
  phi[1] = x[1] + y[1] - root_t * h[0];
  phi[2] = x[2] + y[2] - root_t * h[1];
  if (!mx) return;
  const double eps2 = kJacobianSmoothing * w0 + std::numeric_limits<double>::min();
  const double t1 = std::sqrt(l1 + eps2), t2 = std::sqrt(l2 + eps2);
  const double a = 1.0 / (t1 + t2), b = 0.25 * (1.0 / t1 + 1.0 / t2), c = 0.25 * (1.0 / t2 - 1.0 / t1);
  const double D[9] = {b,        c * h[0],                  c * h[1],
                       c * h[0], a + (b - a) * h[0] * h[0], (b - a) * h[0] * h[1],
                       c * h[1], (b - a) * h[0] * h[1],     a + (b - a) * h[1] * h[1]};
  auto jacobian = [&](const double* v, double* out) {
    const double arrow[9] = {v[0], v[1], v[2], v[1], v[0], 0.0, v[2], 0.0, v[0]};
    multiply3(D, arrow, out);
    for (int k = 0; k < 9; ++k) out[k] = (k % 4 == 0 ? 1.0 : 0.0) - 2.0 * out[k];
  };
  jacobian(x, mx);
  jacobian(y, my);
}

class SocFischerBurmeister {
 public:
  SocFischerBurmeister(const LocalProblem& problem, const Vector& omega, int threads)
      : problem_(problem), omega_(omega), W_(BlockSparseMatrix::from_sparse(problem.W, 3)), threads_(threads) {
    const int nc = problem.contacts(), m = problem.size();
    std::vector<Triplet> triplets;
    triplets.reserve(9 * static_cast<std::size_t>(W_.blocks() + nc));
    for (int a = 0; a < nc; ++a) {
      for (int k = W_.row_start[a]; k < W_.row_start[a + 1]; ++k)
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j) triplets.emplace_back(3 * a + i, 3 * W_.column[k] + j, 0.0);
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) triplets.emplace_back(3 * a + i, 3 * a + j, 0.0);
    }
    jacobian_.resize(m, m);
    jacobian_.setFromTriplets(triplets.begin(), triplets.end());
    jacobian_.makeCompressed();
    block_entries_.resize(9 * static_cast<std::size_t>(W_.blocks()));
    diagonal_entries_.resize(9 * static_cast<std::size_t>(nc));
    for (int a = 0; a < nc; ++a)
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
          for (int k = W_.row_start[a]; k < W_.row_start[a + 1]; ++k)
            block_entries_[9 * k + 3 * i + j] = entry_position(jacobian_, 3 * a + i, 3 * W_.column[k] + j);
          diagonal_entries_[9 * a + 3 * i + j] = entry_position(jacobian_, 3 * a + i, 3 * a + j);
        }
    u_.resize(m);
  }

  int unknowns() const { return problem_.size(); }
  const SparseMatrix& jacobian() const { return jacobian_; }

  double residual(const Vector& r, Vector& phi) {
    velocities(r);
    for (int a = 0; a < problem_.contacts(); ++a)
      contact(a, r.data() + 3 * a, u_.data() + 3 * a, phi.data() + 3 * a, nullptr, nullptr);
    return 0.5 * phi.squaredNorm();
  }

  // J_ac = Jy_a W_ac + delta_ac (Jx_a + rho omega_a Jy_a), Jx = dPhi/dr, Jy = dPhi/du.
  void assemble_jacobian(const Vector& r, double rho) {
    velocities(r);
    double* values = jacobian_.valuePtr();
    std::fill(values, values + jacobian_.nonZeros(), 0.0);
    double phi[3], jx[9], jy[9], block[9];
    for (int a = 0; a < problem_.contacts(); ++a) {
      contact(a, r.data() + 3 * a, u_.data() + 3 * a, phi, jx, jy);
      for (int k = W_.row_start[a]; k < W_.row_start[a + 1]; ++k) {
        multiply3(jy, W_.values.data() + 9 * static_cast<std::size_t>(k), block);
        for (int e = 0; e < 9; ++e) values[block_entries_[9 * k + e]] += block[e];
      }
      const double proximal = rho * omega_[a];
      for (int e = 0; e < 9; ++e) values[diagonal_entries_[9 * a + e]] += jx[e] + proximal * jy[e];
    }
  }

  void impulses(const Vector& z, Vector& r) const { r = z; }
  void unknowns_from(const Vector& r, const Vector& /*u*/, Vector& z) const { z = r; }

 private:
  void velocities(const Vector& r) {
    W_.multiply(r.data(), u_.data(), threads_);
    u_ += problem_.q;
  }

  // Phi_a at (r_a, u_a), and Jx_a, Jy_a (row-major) when jx is given.
  void contact(int a, const double* r, const double* u, double* phi, double* jx, double* jy) const {
    const double mu = problem_.mu[a];
    if (mu == 0.0) {  // (fb(r_N, u_N), r_T)
      const double x = r[0], y = u[0];
      phi[0] = -scalar_fischer_burmeister(x, y);
      phi[1] = r[1];
      phi[2] = r[2];
      if (!jx) return;
      const double norm = std::sqrt((1.0 + kJacobianSmoothing) * (x * x + y * y) + std::numeric_limits<double>::min());
      std::fill(jx, jx + 9, 0.0);
      std::fill(jy, jy + 9, 0.0);
      jx[0] = 1.0 - x / norm;
      jx[4] = jx[8] = 1.0;
      jy[0] = 1.0 - y / norm;
      return;
    }
    const double ut = std::hypot(u[1], u[2]);
    const double x[3] = {r[0], r[1] / mu, r[2] / mu};
    const double y[3] = {u[0] + mu * ut, mu * u[1], mu * u[2]};
    double mx[9], my[9];
    soc_fischer_burmeister(x, y, phi, jx ? mx : nullptr, my);
    if (!jx) return;
    // jx = mx diag(1, 1/mu, 1/mu);  jy = my dy/du,  dy/du = [[1, mu g^T], [0, mu I]].
    const double g[2] = {ut > 0.0 ? u[1] / ut : 0.0, ut > 0.0 ? u[2] / ut : 0.0};
    for (int i = 0; i < 3; ++i) {
      const double* row = my + 3 * i;
      jx[3 * i] = mx[3 * i];
      jx[3 * i + 1] = mx[3 * i + 1] / mu;
      jx[3 * i + 2] = mx[3 * i + 2] / mu;
      jy[3 * i] = row[0];
      jy[3 * i + 1] = mu * (row[0] * g[0] + row[1]);
      jy[3 * i + 2] = mu * (row[0] * g[1] + row[2]);
    }
  }

  const LocalProblem& problem_;
  const Vector& omega_;
  BlockSparseMatrix W_;
  SparseMatrix jacobian_;              // W's 3 x 3 block pattern plus the diagonal blocks
  std::vector<int> block_entries_;     // 9 per block of W_: positions in jacobian_
  std::vector<int> diagonal_entries_;  // 9 per contact: positions of the diagonal block
  Vector u_;                           // W r + q
  int threads_;                        // of W r (block rows)
};

// ---------------------------------------------------------------------------------
// The Newton iteration, shared by the 2D and 3D models.
template <class Model>
Vector newton_solve(Model& model, const LocalProblem& problem, const SolverOptions& options,
                    const Vector& warm_start, SolveMonitor& monitor, SolverReport& report) {
  const SolverOptions::FbNewton& settings = options.fb_newton;
  const int m = problem.size(), n = model.unknowns();

  Vector r = warm_start.size() == m ? warm_start : Vector::Zero(m);
  // u = W r + q by block rows over the threads (the same bits for any count).
  const BlockSparseMatrix W_rows = BlockSparseMatrix::from_sparse(problem.W, problem.dimension);
  const int threads = resolved_threads(options.threads);
  Vector u(m);
  W_rows.multiply(r.data(), u.data(), threads);
  u += problem.q;
  Vector z(n), best_z(n), trial(n), phi(n), trial_phi(n), direction(n), rhs(n);
  model.unknowns_from(r, u, z);
  best_z = z;
  double best_error = std::numeric_limits<double>::infinity(), error = best_error;

  // err at z (r, u from z), keeping the best iterate; true when the solve must stop.
  auto evaluate = [&](int iteration) {
    model.impulses(z, r);
    W_rows.multiply(r.data(), u.data(), threads);
    u += problem.q;
    error = local_error(problem, r, u, threads).error;
    if (error < best_error || !std::isfinite(best_error)) {
      best_error = error;
      best_z = z;
    }
    return monitor.record(iteration, error, r);
  };

  // nsgs sweeps from the current r (warm-up and fallback; r is their warm start); z follows.
  std::unique_ptr<Solver> nsgs = nsgs_entry().make();
  SolverOptions sweep_options = options;
  sweep_options.record_history = false;
  sweep_options.verbosity = 0;
  auto sweeps = [&](int count) {
    if (!nsgs) return;
    sweep_options.max_iterations = count;
    sweep_options.check_every = count;
    sweep_options.nsgs.predict_check = false;  // exactly `count` sweeps
    sweep_options.nsgs.anderson_memory = 0;    // plain Gauss-Seidel sweeps between Newton steps
    sweep_options.time_limit = std::max(options.time_limit - monitor.seconds(), 1e-3);
    Solution swept;
    nsgs->solve(problem, sweep_options, r, swept);
    if (swept.r.size() != m || !swept.r.allFinite()) return;
    r = swept.r;
    u = swept.u;
    model.unknowns_from(r, u, z);
  };

  bool stopped = evaluate(0);
  if (!stopped && settings.warmup_sweeps > 0) {
    sweeps(settings.warmup_sweeps);
    stopped = evaluate(0);  // a second record at iteration 0: after the warm-up
  }

  NewtonLinearSystem linear(settings.linear_solver);
  if (!stopped && !linear.analyze(model.jacobian())) {
    report.status = SolverStatus::linear_solve_failed;
    report.message = "symbolic analysis of the Newton matrix failed";
    stopped = true;
  }
  int iteration = 0, fallbacks = 0;
  double rho = settings.regularization;
  double psi = model.residual(z, phi);
  while (!stopped && iteration < options.max_iterations) {
    bool factorized = false, accepted = false;
    double step = 0.0;
    for (int attempt = 0; attempt <= settings.regularization_increases && !accepted; ++attempt) {
      if (attempt > 0) rho = std::max(10.0 * rho, kMinRetryRegularization);
      model.assemble_jacobian(z, rho);
      if (!linear.factorize(model.jacobian())) continue;
      factorized = true;
      rhs = -phi;
      if (!linear.solve(rhs, direction)) continue;
      step = 1.0;
      for (int k = 0; k < settings.max_line_search; ++k, step *= 0.5) {
        trial = z + step * direction;
        const double trial_psi = model.residual(trial, trial_phi);
        if (trial_psi <= (1.0 - 2.0 * settings.armijo * step) * psi) {
          accepted = true;
          z.swap(trial);
          phi.swap(trial_phi);
          psi = trial_psi;
          break;
        }
      }
    }
    if (!factorized) {
      report.status = SolverStatus::linear_solve_failed;
      report.message = "the Newton matrix could not be factorised at iteration " + std::to_string(iteration) +
                       " (proximal coefficient up to " + std::to_string(rho) + ")";
      break;
    }
    if (!accepted) {
      sweeps(settings.fallback_sweeps);
      psi = model.residual(z, phi);
      ++fallbacks;
    }
    ++iteration;
    stopped = evaluate(iteration);
    if (accepted && step == 1.0)
      rho = std::min(kRegularizationDecrease * rho, error);
    else if (accepted && step < kShortStep)
      rho = std::min(kRegularizationIncrease * rho, settings.max_regularization);
  }
  report.iterations = iteration;
  if (!stopped) monitor.hit_max_iterations();
  if (fallbacks > 0) report.message += " (" + std::to_string(fallbacks) + " nsgs fallback rounds)";

  // Return the best iterate (as impulses) with its exact u and error.
  Vector best_r(m);
  model.impulses(best_z, best_r);
  return best_r;
}

Vector FbNewtonSolver::iterate(const LocalProblem& problem, const SolverOptions& options, const Vector& warm_start,
                               SolveMonitor& monitor, SolverReport& report) {
  const Vector omega = contact_scales(problem);
  if (problem.dimension == 2) {
    LcpFischerBurmeister model(problem, omega);
    return newton_solve(model, problem, options, warm_start, monitor, report);
  }
  SocFischerBurmeister model(problem, omega, resolved_threads(options.threads));
  return newton_solve(model, problem, options, warm_start, monitor, report);
}

}  // namespace

std::string FbNewtonOptions::validate() const {
  const FbNewtonOptions& fb_newton = *this;  // the messages name the options as SolverOptions holds them
  std::ostringstream msg;
  if (fb_newton.warmup_sweeps < 0)
    msg << "fb_newton.warmup_sweeps must be >= 0 (got " << fb_newton.warmup_sweeps << ")";
  else if (!(fb_newton.regularization >= 0.0) || !std::isfinite(fb_newton.regularization))
    msg << "fb_newton.regularization must be a finite number >= 0 (got " << fb_newton.regularization << ")";
  else if (!(fb_newton.max_regularization >= fb_newton.regularization) || !std::isfinite(fb_newton.max_regularization))
    msg << "fb_newton.max_regularization must be a finite number >= fb_newton.regularization (got "
        << fb_newton.max_regularization << ")";
  else if (fb_newton.regularization_increases < 0)
    msg << "fb_newton.regularization_increases must be >= 0 (got " << fb_newton.regularization_increases << ")";
  else if (fb_newton.max_line_search < 1)
    msg << "fb_newton.max_line_search must be >= 1 (got " << fb_newton.max_line_search << ")";
  else if (!(fb_newton.armijo > 0.0 && fb_newton.armijo < 1.0))
    msg << "fb_newton.armijo must be in (0, 1) (got " << fb_newton.armijo << ")";
  else if (fb_newton.fallback_sweeps < 1)
    msg << "fb_newton.fallback_sweeps must be >= 1 (got " << fb_newton.fallback_sweeps << ")";
  return msg.str();
}

const SolverEntry& fb_newton_entry() {
  static const SolverEntry entry{
      .name = "fb-newton",
      .description = "semismooth Newton on the Fischer-Burmeister function (2D: LCP form, 3D: second-order cone), proximal regularisation, Armijo line search, nsgs warm-up",
      .make = [] { return std::make_unique<FbNewtonSolver>(); },
      .validate_options = [](const SolverOptions& options) { return options.fb_newton.validate(); },
  };
  return entry;
}

}  // namespace nscd
