// ipm: primal-dual interior-point method for 2D (and normal-only) Coulomb friction; 3D
// problems go to the second-order-cone path of solvers/ipm_soc.cpp.
//
// In 2D the friction cone is polyhedral: K_a = { r : |r_T| <= mu r_N } is spanned by
// the two rays b_+ = (1, -mu) and b_- = (1, mu), and its dual K_a* by the two
// half-planes b_+ . y >= 0, b_- . y >= 0 (formulation.md §3). With De Saxce's
// correction s_a = mu |u_T,a| held fixed, the contact problem
//
//   r_a in K_a ,  u_a + s_a e_N in K_a* ,  r_a . (u_a + s_a e_N) = 0
//
// is therefore exactly the linear complementarity problem in the ray weights
// lambda (2 per contact; r = C^T lambda, C the rows b_+, b_- per contact):
//
//   g = C (u + S) >= 0 ,  lambda >= 0 ,  g_i lambda_i = 0 ,     u = W r + q
//
// (for S fixed: the KKT system of the convex QP  min 1/2 v^T M v - f^T v  s.t.
// C (H^T v + w + S) >= 0  in the body velocities v, whose multipliers are lambda).
// It is solved by Mehrotra's
// predictor-corrector (Mehrotra 1992, SIAM J. Optim. 2; Wright 1997, "Primal-Dual
// Interior-Point Methods", ch. 10-11) with slacks z = g:
//
//   residuals  r_p = g - z ,  r_c = z o lambda - sigma mu e ,  mu = z . lambda / p
//   and, in the body form, r_d = M v - f - Hc lambda  (Hc = H C^T, n x p).
//
// De Saxce's term S = mu |u_T| depends on u: it is linearised in the Newton step,
// dS_a = mu_a sign(u_T,a) du_T,a (an element of its generalised gradient), so the
// constraint rows of the Newton system become C' = C (I + dS/du), rows b_c + mu sigma e_T.
// This makes the iteration a semismooth Newton method on the Coulomb problem itself (not
// on a convex approximation) with interior-point safeguards. At a contact whose u_T the
// direction would carry through 0 the linearisation undershoots mu |u_T| (the kink): such
// contacts are lagged (sign 0) and the direction computed once more
// (Ipm::lag_sign_flips; fc2d_granularflowonwall_02020 with mu x 2: 8.7e-11 in 36
// iterations, against a stall at 4.6e-3 without). Lagging S instead (taking it
// from the iterate and holding it in the step) stalls: each change of S re-opens primal
// infeasibility that a near-boundary iterate cannot absorb (fc2d_granularflowonwall_02020:
// 8e-5 against 5e-11 linearised; docs/tried.md).
//
// Two forms of the Newton system, each with a fixed sparsity pattern (analysed once):
//   body form    (M + Hc diag(lambda / z) Hc'^T) dv = -r_d - Hc (r_c / z + (lambda / z) o r_p)
//                dz = Hc'^T dv + r_p ,  dlambda = -(r_c + lambda o dz) / z ,  Hc' = H C'^T
//                n x n, whatever the contact network: W is never formed, and hyperstatic
//                packings (rank W < 2 nc) cost nothing extra (Kleinert, Simeon & Obermayr
//                2014; Acary, Armand, Nguyen & Shpakovych 2023 use this global form). Used
//                for global problems (any M that the Delassus assembler factorises) and for
//                local problems that carry their factors W = H^T G with a diagonal M (the
//                time stepper).
//   contact form (C' W C^T + diag(z / lambda) + delta I) dlambda = -r_c / lambda - r_p
//                dz = C' W C^T dlambda + r_p ; p x p, for local problems given by W alone.
// delta (1e-10 of the scaled W; in the body form lambda / z becomes lambda / (z + delta
// lambda), the same system) only damps the direction.
// Both are non-symmetric (C' != C): sparse LU (UMFPACK).
//
// The variables are scaled so that the largest approaching or tangential |q| is 1 and the
// mean W_NN is 1; convergence is the error of formulation.md §4 on the unscaled r and
// exact u = W r + q (v = M^-1 (H r + f)), never the interior-point residuals.

#include "formulation/delassus.hpp"
#include "formulation/error.hpp"
#include "solvers/ipm_progress.hpp"
#include "solvers/monitor.hpp"
#include "solvers/solver.hpp"

#include <Eigen/CholmodSupport>
#include <Eigen/UmfPackSupport>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>
#include <sstream>

namespace nscd {

// The 3D path: solvers/ipm_soc.cpp.
Vector ipm_soc_impulses(const LocalProblem& problem, const SparseMatrix& W, const SolverOptions& options,
                        const Vector& warm_start, SolveMonitor& monitor, SolverReport& report);

namespace {

using Triplet = Eigen::Triplet<double, int>;

// The constraint rows b_c of each contact (formulation.md §3): d = 2: b_+ = (1, -mu),
// b_- = (1, mu); d = 1: b = (1). Constraint c = k a + j belongs to contact a.
struct ConeRays {
  int d = 2, nc = 0, k = 2;
  const Vector* mu = nullptr;

  int constraints() const { return k * nc; }
  // r = C^T lambda (d nc).
  void impulses(const Vector& lambda, Vector& r) const {
    for (int a = 0; a < nc; ++a) {
      if (d == 1) {
        r[a] = lambda[a];
        continue;
      }
      const double lp = lambda[2 * a], lm = lambda[2 * a + 1];
      r[2 * a] = lp + lm;
      r[2 * a + 1] = (*mu)[a] * (lm - lp);
    }
  }
  // g = C (y + S e_N) (p), y: d nc, S: nc.
  void apply(const Vector& y, const Vector& S, Vector& g) const {
    for (int a = 0; a < nc; ++a) {
      if (d == 1) {
        g[a] = y[a] + S[a];
        continue;
      }
      const double yn = y[2 * a] + S[a], yt = (*mu)[a] * y[2 * a + 1];
      g[2 * a] = yn - yt;
      g[2 * a + 1] = yn + yt;
    }
  }
  // A ray's weight decomposition of an impulse in K (for a warm start): lambda_-+ =
  // (r_N +- r_T / mu) / 2; frictionless contacts split r_N evenly.
  void weights(const Vector& r, Vector& lambda) const {
    for (int a = 0; a < nc; ++a) {
      if (d == 1) {
        lambda[a] = r[a];
        continue;
      }
      const double m = (*mu)[a];
      const double t = m > 0.0 ? r[2 * a + 1] / m : 0.0;
      lambda[2 * a] = 0.5 * (r[2 * a] - t);
      lambda[2 * a + 1] = 0.5 * (r[2 * a] + t);
    }
  }
  // The sparse C (p x d nc).
  SparseMatrix matrix() const {
    std::vector<Triplet> t;
    t.reserve(static_cast<std::size_t>(2 * constraints()));
    for (int a = 0; a < nc; ++a) {
      if (d == 1) {
        t.emplace_back(a, a, 1.0);
        continue;
      }
      const double m = (*mu)[a];
      t.emplace_back(2 * a, 2 * a, 1.0);
      t.emplace_back(2 * a + 1, 2 * a, 1.0);
      if (m != 0.0) {
        t.emplace_back(2 * a, 2 * a + 1, -m);
        t.emplace_back(2 * a + 1, 2 * a + 1, m);
      }
    }
    SparseMatrix C(constraints(), d * nc);
    C.setFromTriplets(t.begin(), t.end());
    return C;
  }
};

// Position of entry (row, col) in a compressed column-major matrix that stores it, or -1.
int entry_position(const SparseMatrix& A, int row, int col) {
  const int* rows = A.innerIndexPtr();
  const int* begin = rows + A.outerIndexPtr()[col];
  const int* end = rows + A.outerIndexPtr()[col + 1];
  const int* it = std::lower_bound(begin, end, row);
  return (it != end && *it == row) ? static_cast<int>(it - rows) : -1;
}

// De Saxce's term of the iterate's velocities u (d nc), smoothed: S_a = mu_a
// sqrt(u_T,a^2 + eps^2) and its derivative's factor sigma_a = u_T,a / sqrt(u_T,a^2 + eps^2)
// (eps = 0: mu |u_T| and sign(u_T), 0 at u_T = 0; d = 1: none). The smoothing keeps the
// Newton model continuous at sticking contacts, where sign(u_T) flips from one iterate
// to the next; eps follows the complementarity gap down to 0 (IpmSolver's driver).
void friction_term(const ConeRays& rays, const Vector& u, double eps, Vector& S, Vector& sign) {
  for (int a = 0; a < rays.nc; ++a) {
    if (rays.d == 1) {
      S[a] = 0.0;
      sign[a] = 0.0;
      continue;
    }
    const double ut = u[2 * a + 1], norm = std::hypot(ut, eps);
    S[a] = (*rays.mu)[a] * norm;
    sign[a] = norm > 0.0 ? ut / norm : 0.0;
  }
}

// Contacts whose tangential velocity u_T the direction du would carry through 0 within a
// step alpha: their linearised De Saxce term mu |u_T| + mu sign(u_T) du_T undershoots the
// true one (a kink), so they are lagged instead (sign 0) for a second direction. Returns
// how many.
int lag_sign_flips(const ConeRays& rays, const Vector& u, const Vector& du, double alpha, Vector& sign) {
  if (rays.d != 2) return 0;
  int flips = 0;
  for (int a = 0; a < rays.nc; ++a) {
    const double ut = u[2 * a + 1], next = ut + alpha * du[2 * a + 1];
    if (sign[a] != 0.0 && ut * next < 0.0) {
      sign[a] = 0.0;
      ++flips;
    }
  }
  return flips;
}

// Body form: unknowns v (n), lambda, z. The scaled problem M v = f + Hc lambda,
// g = C (H^T v + w + S(H^T v + w)) (see the file comment). With S linearised,
// dg = Hc'^T dv, Hc' = H C'^T, C' = C (I + dS/du): row c of contact a is
// b_c + mu_a sigma_a e_T, so the Newton matrix M + Hc diag(lambda / z) Hc'^T is
// non-symmetric (sparse LU, pattern of M + Hc Hc^T analysed once).
class BodyForm {
 public:
  // M: n x n SPD (scaled); inverse_mass_diagonal: diag(M^-1) when M is diagonal, else
  // empty and `mass` holds the factorised unscaled M (M = mass_scale * that).
  BodyForm(const ConeRays& rays, const SparseMatrix& M, double mass_scale, const Vector& inverse_mass_diagonal,
           const DelassusAssembler* mass, const SparseMatrix& H, const Vector& f, const Vector& w, bool linearise)
      : rays_(rays), M_(M), mass_scale_(mass_scale), minv_(inverse_mass_diagonal), mass_(mass), f_(f), w_(w),
        linearise_(linearise) {
    const SparseMatrix C = rays.matrix();
    Hc_ = H * C.transpose();
    Hc_.makeCompressed();
    HcT_ = Hc_.transpose();
    HcT_.makeCompressed();
    HT_ = H.transpose();
    HT_.makeCompressed();
    // Pattern of M + P P^T, P (n x nc) the sum of |H|'s columns per contact (absolute
    // values: no cancellation): it holds every outer product below (a contact's DOFs
    // with themselves).
    std::vector<Triplet> contact_dofs;
    for (int j = 0; j < H.outerSize(); ++j)
      for (SparseMatrix::InnerIterator it(H, j); it; ++it)
        contact_dofs.emplace_back(static_cast<int>(it.row()), j / rays.d, std::abs(it.value()) + 1.0);
    SparseMatrix P(H.rows(), rays.nc);
    P.setFromTriplets(contact_dofs.begin(), contact_dofs.end());
    SparseMatrix pattern = M_.cwiseAbs();
    pattern += SparseMatrix(P * P.transpose());
    N_ = pattern;
    N_.makeCompressed();
    for (int j = 0; j < M_.outerSize(); ++j)
      for (SparseMatrix::InnerIterator it(M_, j); it; ++it) {
        mass_position_.push_back(entry_position(N_, static_cast<int>(it.row()), j));
        mass_value_.push_back(it.value());
      }
    // Per constraint c (contact a): Hc_c Hc_c^T and Hc_c h_T,a^T (h_T,a: H's column d a + 1).
    const int p = rays.constraints();
    outer_start_.assign(p + 1, 0);
    slide_start_.assign(p + 1, 0);
    for (int c = 0; c < p; ++c) {
      const int a = c / rays.k;
      for (int x = Hc_.outerIndexPtr()[c]; x < Hc_.outerIndexPtr()[c + 1]; ++x) {
        const int i = Hc_.innerIndexPtr()[x];
        for (int y = Hc_.outerIndexPtr()[c]; y < Hc_.outerIndexPtr()[c + 1]; ++y) {
          outer_position_.push_back(entry_position(N_, i, Hc_.innerIndexPtr()[y]));
          outer_value_.push_back(Hc_.valuePtr()[x] * Hc_.valuePtr()[y]);
        }
        if (rays.d == 2 && (*rays.mu)[a] != 0.0)
          for (SparseMatrix::InnerIterator it(H, 2 * a + 1); it; ++it) {
            slide_position_.push_back(entry_position(N_, i, static_cast<int>(it.row())));
            slide_value_.push_back(Hc_.valuePtr()[x] * it.value() * (*rays.mu)[a]);
          }
      }
      outer_start_[c + 1] = static_cast<int>(outer_position_.size());
      slide_start_[c + 1] = static_cast<int>(slide_position_.size());
    }
    const int n = static_cast<int>(M_.rows()), m = rays.d * rays.nc;
    const auto missing = [](const std::vector<int>& positions) {
      return std::find(positions.begin(), positions.end(), -1) != positions.end();
    };
    if (missing(mass_position_) || missing(outer_position_) || missing(slide_position_)) return;
    v_.setZero(n);
    dv_.setZero(n);
    r_d_.setZero(n);
    rhs_.setZero(n);
    t_p_.setZero(p);
    dl_.setZero(p);
    u_.setZero(m);
    du_.setZero(m);
    S_.setZero(rays.nc);
    sign_.setZero(rays.nc);
    lu_.analyzePattern(N_);
    analysed_ = lu_.info() == Eigen::Success;
  }

  bool analysed() const { return analysed_; }
  void set_damping(double delta) { damping_ = delta; }

  // Starts v on M v = f + Hc lambda.
  void start(const Vector& lambda) { mass_solve(f_ + Hc_ * lambda, v_); }

  // Exact velocities of lambda: r = C^T lambda, v = M^-1 (f + Hc lambda), u = H^T v + w.
  void exact(const Vector& lambda, Vector& r, Vector& u) {
    rays_.impulses(lambda, r);
    mass_solve(f_ + Hc_ * lambda, exact_v_);
    u.noalias() = HT_ * exact_v_;
    u += w_;
  }

  // g = C (u + S e_N) at the iterate's u = H^T v + w; keeps S and its signs.
  void constraint_values(Vector& g, double eps) {
    u_.noalias() = HT_ * v_;
    u_ += w_;
    friction_term(rays_, u_, eps, S_, sign_);
    rays_.apply(u_, S_, g);
  }

  // Assembles and factorises N = M + sum_c (lambda_c / z_c) Hc_c Hc'_c^T; r_d at the iterate.
  bool factorize(const Vector& lambda, const Vector& z) {
    double* values = N_.valuePtr();
    std::fill(values, values + N_.nonZeros(), 0.0);
    for (std::size_t k = 0; k < mass_position_.size(); ++k) values[mass_position_[k]] += mass_value_[k];
    const int p = static_cast<int>(lambda.size());
    for (int c = 0; c < p; ++c) {
      const double dc = lambda[c] / (z[c] + damping_ * lambda[c]);
      for (int k = outer_start_[c]; k < outer_start_[c + 1]; ++k) values[outer_position_[k]] += dc * outer_value_[k];
      const double ds = linearise_ ? dc * sign_[c / rays_.k] : 0.0;
      if (ds != 0.0)
        for (int k = slide_start_[c]; k < slide_start_[c + 1]; ++k) values[slide_position_[k]] += ds * slide_value_[k];
    }
    lu_.factorize(N_);
    if (lu_.info() != Eigen::Success) return false;
    r_d_.noalias() = M_ * v_;
    r_d_ -= f_;
    r_d_.noalias() -= Hc_ * lambda;
    return true;
  }

  double dual_residual() const { return r_d_.lpNorm<Eigen::Infinity>(); }

  // The Newton direction for residuals r_p, r_c (see the file comment); keeps dv.
  bool direction(const Vector& r_p, const Vector& r_c, const Vector& lambda, const Vector& z, Vector& dlambda,
                 Vector& dz) {
    // D~ = lambda / (z + delta lambda): the contact form's (Z / Lambda + delta)^-1.
    dtilde_ = lambda.cwiseQuotient(z + damping_ * lambda);
    t_p_ = dtilde_.cwiseProduct(r_c.cwiseQuotient(lambda) + r_p);
    rhs_ = -r_d_;
    rhs_.noalias() -= Hc_ * t_p_;
    dv_ = lu_.solve(rhs_);
    if (lu_.info() != Eigen::Success || !dv_.allFinite()) return false;
    // dz = Hc'^T dv + r_p = C (du + dS e_N) + r_p, du = H^T dv, dS = mu sigma du_T.
    du_.noalias() = HT_ * dv_;
    if (linearise_ && rays_.d == 2)
      for (int a = 0; a < rays_.nc; ++a) dl_[a] = (*rays_.mu)[a] * sign_[a] * du_[2 * a + 1];
    else
      dl_.head(rays_.nc).setZero();
    rays_.apply(du_, dl_.head(rays_.nc), dz);
    dz += r_p;
    dlambda = -dtilde_.cwiseProduct(r_c.cwiseQuotient(lambda) + dz);
    return true;
  }

  void step(double alpha) { v_ += alpha * dv_; }
  int drop_sign_flips(double alpha) { return lag_sign_flips(rays_, u_, du_, alpha, sign_); }


 private:
  void mass_solve(const Vector& b, Vector& x) const {
    if (minv_.size() > 0)
      x = minv_.cwiseProduct(b);
    else
      x = mass_->solve_mass(b) / mass_scale_;
  }

  const ConeRays& rays_;
  const SparseMatrix& M_;
  double mass_scale_;
  Vector minv_;                        // n: diag(M^-1) (scaled); empty if M is not diagonal
  const DelassusAssembler* mass_;      // the factorised unscaled M when it is not diagonal
  const Vector& f_;                    // n
  const Vector& w_;                    // d nc
  bool linearise_;
  SparseMatrix Hc_, HcT_, HT_;         // H C^T (n x p), its transpose, H^T
  SparseMatrix N_;                     // the Newton matrix, fixed pattern
  std::vector<int> mass_position_;     // M's entries in N_'s values
  std::vector<double> mass_value_;
  std::vector<int> outer_start_;       // p + 1: constraint c's entries of Hc_c Hc_c^T in
  std::vector<int> outer_position_;    //   [outer_start_[c], outer_start_[c + 1]): position
  std::vector<double> outer_value_;    //   in N_ and value
  std::vector<int> slide_start_;       // the same for mu_a Hc_c h_T,a^T (times sigma_a)
  std::vector<int> slide_position_;
  std::vector<double> slide_value_;
  Eigen::UmfPackLU<SparseMatrix> lu_;
  bool analysed_ = false;
  double damping_ = 0.0;               // delta: proximal damping of dlambda (scaled units)
  Vector v_, dv_, exact_v_, r_d_, rhs_, t_p_, dl_, u_, du_, S_, sign_, dtilde_;
};

// Contact form: unknowns lambda, z; g = C (u + S(u)), u = W C^T lambda + q. With S
// linearised, dg = C' A dlambda, A = W C^T, C' = C (I + dS/du) (rows b_c + mu sigma e_T).
class ContactForm {
 public:
  ContactForm(const ConeRays& rays, const SparseMatrix& W, const Vector& q, double damping, bool linearise)
      : rays_(rays), W_(W), q_(q), damping_(damping), linearise_(linearise) {
    const int p = rays.constraints(), m = rays.d * rays.nc;
    C_ = structural_rays(1.0);
    A_ = W * SparseMatrix(rays.matrix().transpose());
    A_.makeCompressed();
    SparseMatrix identity(p, p);
    identity.setIdentity();
    N_ = SparseMatrix(C_ * A_) + identity;
    N_.makeCompressed();
    lu_.analyzePattern(N_);
    analysed_ = lu_.info() == Eigen::Success;
    lambda_.setZero(p);
    u_.setZero(m);
    du_.setZero(m);
    S_.setZero(rays.nc);
    sign_.setZero(rays.nc);
    dl_.setZero(rays.nc);
    rhs_.setZero(p);
  }

  bool analysed() const { return analysed_; }
  void start(const Vector& lambda) { lambda_ = lambda; }
  void track(const Vector& lambda) { lambda_ = lambda; }

  void exact(const Vector& lambda, Vector& r, Vector& u) {
    rays_.impulses(lambda, r);
    u.noalias() = W_ * r;
    u += q_;
  }

  void constraint_values(Vector& g, double eps) {
    Vector r(rays_.d * rays_.nc);
    exact(lambda_, r, u_);
    friction_term(rays_, u_, eps, S_, sign_);
    rays_.apply(u_, S_, g);
  }

  bool factorize(const Vector& lambda, const Vector& z) {
    // C' with its full 2 x 2 pattern per contact (entries that are 0 kept), then C' A.
    fill_linearised_rays();
    SparseMatrix product = C_ * A_;
    const int p = static_cast<int>(lambda.size());
    for (int c = 0; c < p; ++c) product.coeffRef(c, c) += z[c] / lambda[c] + damping_;
    if (product.nonZeros() != N_.nonZeros()) {
      N_ = product;
      N_.makeCompressed();
      lu_.analyzePattern(N_);
    } else {
      N_ = product;
      N_.makeCompressed();
    }
    lu_.factorize(N_);
    return lu_.info() == Eigen::Success;
  }

  double dual_residual() const { return 0.0; }

  bool direction(const Vector& r_p, const Vector& r_c, const Vector& lambda, const Vector&, Vector& dlambda,
                 Vector& dz) {
    rhs_ = -r_c.cwiseQuotient(lambda) - r_p;
    dlambda = lu_.solve(rhs_);
    if (lu_.info() != Eigen::Success || !dlambda.allFinite()) return false;
    Vector dr(rays_.d * rays_.nc);
    rays_.impulses(dlambda, dr);
    du_.noalias() = W_ * dr;
    if (linearise_ && rays_.d == 2)
      for (int a = 0; a < rays_.nc; ++a) dl_[a] = (*rays_.mu)[a] * sign_[a] * du_[2 * a + 1];
    else
      dl_.setZero();
    rays_.apply(du_, dl_, dz);
    dz += r_p;
    return true;
  }

  void step(double) {}
  int drop_sign_flips(double alpha) { return lag_sign_flips(rays_, u_, du_, alpha, sign_); }


 private:
  // C with every entry of its 2 x 2 blocks stored (d = 2), entries scaled as given.
  SparseMatrix structural_rays(double) const {
    std::vector<Triplet> t;
    const int p = rays_.constraints();
    for (int a = 0; a < rays_.nc; ++a) {
      if (rays_.d == 1) {
        t.emplace_back(a, a, 1.0);
        continue;
      }
      const double m = (*rays_.mu)[a];
      t.emplace_back(2 * a, 2 * a, 1.0);
      t.emplace_back(2 * a + 1, 2 * a, 1.0);
      t.emplace_back(2 * a, 2 * a + 1, -m);
      t.emplace_back(2 * a + 1, 2 * a + 1, m);
    }
    SparseMatrix C(p, rays_.d * rays_.nc);
    C.setFromTriplets(t.begin(), t.end());
    return C;
  }
  // C_'s tangential column per contact: -mu + mu sigma and mu + mu sigma.
  void fill_linearised_rays() {
    if (rays_.d == 1) return;
    for (int a = 0; a < rays_.nc; ++a) {
      const double m = (*rays_.mu)[a], ms = linearise_ ? m * sign_[a] : 0.0;
      double* column = C_.valuePtr() + C_.outerIndexPtr()[2 * a + 1];
      column[0] = -m + ms;
      column[1] = m + ms;
    }
  }

  const ConeRays& rays_;
  const SparseMatrix& W_;
  const Vector& q_;
  double damping_;
  bool linearise_;
  SparseMatrix C_, A_, N_;
  Eigen::UmfPackLU<SparseMatrix> lu_;
  bool analysed_ = false;
  Vector lambda_, u_, du_, S_, sign_, dl_, rhs_;
};

// Largest alpha in (0, 1] with x + alpha dx >= 0 (x > 0).
double step_to_boundary(const Vector& x, const Vector& dx) {
  double alpha = 1.0;
  for (int i = 0; i < x.size(); ++i)
    if (dx[i] < 0.0) alpha = std::min(alpha, -x[i] / dx[i]);
  return alpha;
}

// What the driver needs to know of the unscaled problem.
struct Scaling {
  double velocity = 1.0;  // V: u = V u'
  double impulse = 1.0;   // R: r = R r'
};

// Mehrotra's predictor-corrector on either form (see the file comment). `evaluate(r, u)`
// returns err of the unscaled iterate (r, u scaled); the best one is kept in best_r.
template <class Form, class Evaluate>
void run_interior_point(Form& form, const ConeRays& rays, const Vector& warm_lambda,
                        const SolverOptions& options, SolveMonitor& monitor, SolverReport& report,
                        Evaluate&& evaluate, Vector& best_r, double impulse_scale) {
  const auto& settings = options.ipm;
  const int p = rays.constraints(), m = rays.d * rays.nc;
  Vector lambda = warm_lambda, z(p), g(p), r_p(p), r_c(p), dlambda_aff(p), dz_aff(p), dlambda(p), dz(p);
  Vector r(m), u(m);
  IpmProgress progress;
  best_r.setZero(m);

  // Start: lambda from the warm start (or 1), z = max(g, 0) + 1 (scaled units).
  form.start(lambda);
  if constexpr (std::is_same_v<Form, ContactForm>) form.track(lambda);
  form.constraint_values(g, 0.0);
  for (int i = 0; i < p; ++i) z[i] = std::max(g[i], 0.0) + settings.initial_slack;

  int iteration = 0;
  bool stopped = false;
  while (true) {
    if constexpr (std::is_same_v<Form, ContactForm>) form.track(lambda);
    form.exact(lambda, r, u);
    const double error = evaluate(r, u);
    if (progress.improves(error)) best_r = r;
    // on_evaluation sees the iterate in the problem's units (r here is scaled).
    const bool stop = options.on_evaluation ? monitor.record(iteration, error, Vector(impulse_scale * r))
                                            : monitor.record(iteration, error, r);
    if (stop || progress.stalled(settings.stall_iterations, report)) {
      stopped = true;
      break;
    }
    if (iteration >= options.max_iterations) break;
    const double gap = z.dot(lambda) / p;
    form.constraint_values(g, settings.smoothing * std::sqrt(gap));
    r_p = g - z;
    // One Newton direction (predictor, then corrector) on the current factorisation.
    bool solved = true;
    double sigma = 0.0, last_alpha_aff = 0.0;
    const auto newton_direction = [&]() {
      if (!form.factorize(lambda, z)) {
        return ipm_linear_solve_failed(report, "the Newton matrix could not be factorised", iteration);
      }
      // Predictor (affine scaling direction).
      r_c = z.cwiseProduct(lambda);
      if (!form.direction(r_p, r_c, lambda, z, dlambda_aff, dz_aff)) {
        return ipm_linear_solve_failed(report, "the Newton solve failed", iteration);
      }
      const double alpha_aff = std::min(step_to_boundary(lambda, dlambda_aff), step_to_boundary(z, dz_aff));
      const double gap_aff = (z + alpha_aff * dz_aff).dot(lambda + alpha_aff * dlambda_aff) / p;
      sigma = std::clamp(std::pow(gap_aff / gap, 3.0), 0.0, 1.0);
      last_alpha_aff = alpha_aff;
      // Corrector: second-order term and centring.
      r_c.array() += dz_aff.array() * dlambda_aff.array() - sigma * gap;
      if (!form.direction(r_p, r_c, lambda, z, dlambda, dz)) {
        return ipm_linear_solve_failed(report, "the Newton solve failed", iteration);
      }
      return true;
    };
    solved = newton_direction();
    if (solved && settings.lag_sign_flips) {
      const double alpha_try =
          std::min(1.0, settings.step_fraction * std::min(step_to_boundary(lambda, dlambda), step_to_boundary(z, dz)));
      if (form.drop_sign_flips(alpha_try) > 0) solved = newton_direction();
    }
    if (!solved) {
      stopped = true;
      break;
    }
    const double alpha =
        std::min(1.0, settings.step_fraction * std::min(step_to_boundary(lambda, dlambda), step_to_boundary(z, dz)));
    if (options.verbosity >= 3)
      std::fprintf(stderr, "[ipm] it %d err %.3e gap %.3e sigma %.2e alpha_aff %.3e alpha %.3e |r_p| %.3e |r_d| %.3e\n",
                   iteration, error, gap, sigma, last_alpha_aff, alpha, r_p.lpNorm<Eigen::Infinity>(), form.dual_residual());
    lambda += alpha * dlambda;
    z += alpha * dz;
    form.step(alpha);
    ++iteration;
  }
  report.iterations = iteration;
  if (!stopped) monitor.hit_max_iterations();
}

class IpmSolver final : public Solver {
 public:
  std::string name() const override { return "ipm"; }
  using Solver::solve_global;  // the overload from r = 0
  SolverReport solve_global(const GlobalProblem& problem, const SolverOptions& options, const Vector& warm_start,
                            Solution& solution) override;

 protected:
  Vector iterate(const LocalProblem& problem, const SolverOptions& options, const Vector& warm_start,
                 SolveMonitor& monitor, SolverReport& report) override;
};

// diag(M^-1) read off the factors (G = M^-1 H entry by entry) when M is diagonal; empty
// otherwise. DOFs that no contact touches get 1 (they do not enter the problem).
Vector diagonal_inverse_mass(const DelassusFactors& factors) {
  const SparseMatrix& H = factors.H;
  const SparseMatrix& G = factors.G;
  const int n = static_cast<int>(H.rows());
  if (H.nonZeros() != G.nonZeros()) return {};
  Vector minv = Vector::Constant(n, std::numeric_limits<double>::quiet_NaN());
  for (int j = 0; j < H.outerSize(); ++j) {
    const int b = H.outerIndexPtr()[j], e = H.outerIndexPtr()[j + 1];
    if (G.outerIndexPtr()[j] != b || G.outerIndexPtr()[j + 1] != e) return {};
    for (int k = b; k < e; ++k) {
      const int i = H.innerIndexPtr()[k];
      if (G.innerIndexPtr()[k] != i) return {};
      const double h = H.valuePtr()[k], gv = G.valuePtr()[k];
      if (h == 0.0) {
        if (gv != 0.0) return {};
        continue;
      }
      const double ratio = gv / h;
      if (std::isnan(minv[i])) {
        if (!(ratio > 0.0)) return {};
        minv[i] = ratio;
      } else if (std::abs(ratio - minv[i]) > 1e-12 * std::abs(minv[i])) {
        return {};
      }
    }
  }
  for (int i = 0; i < n; ++i)
    if (std::isnan(minv[i])) minv[i] = 1.0;
  return minv;
}

// The scales of the file comment: V = max |q|, R = V / mean(W_NN).
Scaling problem_scaling(const Vector& q, const Vector& normal_diagonal) {
  Scaling s;
  // The velocity scale ignores separating normal velocities (q_N > 0: gap terms of open
  // contacts, often orders of magnitude above the velocities of the active ones).
  const int nc = static_cast<int>(normal_diagonal.size()), d = nc > 0 ? static_cast<int>(q.size()) / nc : 1;
  double qmax = 0.0;
  for (int a = 0; a < nc; ++a) {
    qmax = std::max(qmax, -q[d * a]);
    for (int k = 1; k < d; ++k) qmax = std::max(qmax, std::abs(q[d * a + k]));
  }
  if (!(qmax > 0.0)) qmax = q.size() > 0 ? q.lpNorm<Eigen::Infinity>() : 0.0;
  s.velocity = qmax > 0.0 && std::isfinite(qmax) ? qmax : 1.0;
  double sum = 0.0;
  int count = 0;
  for (int a = 0; a < normal_diagonal.size(); ++a)
    if (normal_diagonal[a] > 0.0) {
      sum += normal_diagonal[a];
      ++count;
    }
  const double wbar = count > 0 ? sum / count : 1.0;
  s.impulse = s.velocity / wbar;
  return s;
}

// The warm start as scaled ray weights (its projection on K, then shifted inside), or 1.
Vector starting_weights(const ConeRays& rays, const SolverOptions& options, const Vector& warm_start,
                        const Scaling& scale) {
  const int p = rays.constraints();
  Vector lambda = Vector::Constant(p, 1.0);
  if (warm_start.size() == rays.d * rays.nc && options.ipm.use_warm_start) {
    Vector r = warm_start / scale.impulse;
    rays.weights(r, lambda);
    for (int i = 0; i < p; ++i) lambda[i] = std::max(lambda[i], 0.0) + options.ipm.warm_start_shift;
  }
  return lambda;
}

// err (formulation.md §4) of a scaled iterate (r', u'), unscaled: r = R r', u = V u'.
double scaled_error(int d, const Vector& mu, double qnorm, const Scaling& scale, const Vector& rs, const Vector& us) {
  const Vector r = scale.impulse * rs, u = scale.velocity * us;
  const NaturalMap f = natural_map_residual(d, mu, r, u);
  const double denominator = std::max({qnorm, r.norm(), u.norm()});
  const double norm_f = std::sqrt(f.squared_norm);
  return denominator < std::numeric_limits<double>::epsilon() ? norm_f : norm_f / denominator;
}

// Runs the interior point on a set-up form; returns the best iterate's unscaled impulses
// (0 when the symbolic analysis failed, with the report saying so).
template <class Form>
Vector interior_point_impulses(Form& form, const ConeRays& rays, const Scaling& scale, double qnorm,
                               const SolverOptions& options, const Vector& warm_start, SolveMonitor& monitor,
                               SolverReport& report) {
  Vector best_scaled = Vector::Zero(rays.d * rays.nc);
  if (!form.analysed()) {
    report.status = SolverStatus::linear_solve_failed;
    report.message = "symbolic analysis of the Newton matrix failed";
    return best_scaled;
  }
  const auto evaluate = [&](const Vector& rs, const Vector& us) {
    return scaled_error(rays.d, *rays.mu, qnorm, scale, rs, us);
  };
  run_interior_point(form, rays, starting_weights(rays, options, warm_start, scale), options, monitor, report,
                     evaluate, best_scaled, scale.impulse);
  return scale.impulse * best_scaled;
}

Vector IpmSolver::iterate(const LocalProblem& problem, const SolverOptions& options, const Vector& warm_start,
                          SolveMonitor& monitor, SolverReport& report) {
  const int d = problem.dimension, nc = problem.contacts(), m = problem.size();
  ConeRays rays{d, nc, d == 1 ? 1 : 2, &problem.mu};
  Vector best_r = Vector::Zero(m);
  if (nc == 0) {
    report.status = SolverStatus::converged;
    report.message = "converged (no contacts)";
    return best_r;
  }
  // A warm start that already meets the tolerance is returned as it is (0 iterations).
  if (warm_start.size() == m) {
    const double warm_error = local_error(problem, warm_start).error;
    if (warm_error <= options.tolerance) {
      monitor.record(0, warm_error, warm_start);
      return warm_start;
    }
  }
  if (d == 3) {
    // The second-order cones (solvers/ipm_soc.cpp), in the contact form.
    if (problem.W.size() > 0) return ipm_soc_impulses(problem, problem.W, options, warm_start, monitor, report);
    const SparseMatrix assembled = problem.factors.H.transpose() * problem.factors.G;
    return ipm_soc_impulses(problem, assembled, options, warm_start, monitor, report);
  }
  const double qnorm = problem.q.norm();

  const Vector minv = problem.factors.empty() ? Vector() : diagonal_inverse_mass(problem.factors);
  if (minv.size() > 0) {
    // Body form on the factors: M = diag(1 / minv), f = 0, w = q (u = H^T M^-1 H r + q).
    const SparseMatrix& H = problem.factors.H;
    Vector wnn(nc);
    for (int a = 0; a < nc; ++a) {
      double sum = 0.0;
      for (SparseMatrix::InnerIterator it(H, d * a); it; ++it) sum += it.value() * it.value() * minv[it.row()];
      wnn[a] = sum;
    }
    const Scaling scale = problem_scaling(problem.q, wnn);
    const double mass_scale = scale.velocity / scale.impulse;  // M' = (V / R) M
    const int n = static_cast<int>(H.rows());
    SparseMatrix M(n, n);
    M.reserve(Eigen::VectorXi::Constant(n, 1));
    for (int i = 0; i < n; ++i) M.insert(i, i) = mass_scale / minv[i];
    M.makeCompressed();
    const Vector minv_scaled = minv / mass_scale;
    const Vector f = Vector::Zero(n), w = problem.q / scale.velocity;
    BodyForm form(rays, M, mass_scale, minv_scaled, nullptr, H, f, w, options.ipm.linearise_friction);
    form.set_damping(options.ipm.damping);
    best_r = interior_point_impulses(form, rays, scale, qnorm, options, warm_start, monitor, report);
  } else {
    SparseMatrix assembled;
    const SparseMatrix* W = &problem.W;
    if (problem.W.size() == 0) {
      assembled = problem.factors.H.transpose() * problem.factors.G;
      W = &assembled;
    }
    Vector wnn(nc);
    for (int a = 0; a < nc; ++a) wnn[a] = W->coeff(d * a, d * a);
    const Scaling scale = problem_scaling(problem.q, wnn);
    const SparseMatrix Ws = *W * (scale.impulse / scale.velocity);
    const Vector qs = problem.q / scale.velocity;
    ContactForm form(rays, Ws, qs, options.ipm.damping, options.ipm.linearise_friction);
    best_r = interior_point_impulses(form, rays, scale, qnorm, options, warm_start, monitor, report);
  }
  return best_r;
}

// Global problems in the body form with M as given (no Delassus operator). An M that
// CHOLMOD cannot factorise, a non-symmetric M (factorised by LU) and an M stored as one
// triangle (SolverOptions::triangular_mass) go through the Delassus reduction instead.
SolverReport IpmSolver::solve_global(const GlobalProblem& problem, const SolverOptions& options,
                                     const Vector& warm_start, Solution& solution) {
  const auto start = std::chrono::steady_clock::now();
  SolverReport report;
  report.solver = name();
  DelassusAssembler mass;
  mass.set_triangular_mass_reading(options.triangular_mass);
  Vector q;
  SparseMatrix mirrored;
  if (problem.dimension == 3 || !mass.factorize(problem.M) || mass.lu() ||
      mirror_mass_triangle(problem.M, options.triangular_mass, mirrored) ||
      !mass.assemble_free_velocity(problem.H, problem.f, problem.w, q))
    return Solver::solve_global(problem, options, warm_start, solution);
  LocalProblem check;  // for the input checks and the error normalisation
  check.dimension = problem.dimension;
  check.q = q;
  check.mu = problem.mu;
  check.W = SparseMatrix(problem.size(), problem.size());
  if (!check_inputs(check, options, warm_start, report)) return report;
  SolveMonitor monitor(options, report);
  const int d = problem.dimension, nc = problem.contacts(), m = problem.size();
  ConeRays rays{d, nc, 2, &problem.mu};
  Vector best_r = Vector::Zero(m);
  if (nc > 0) {
    const SparseMatrix& H = problem.H;
    Vector wnn(nc);
    for (int a = 0; a < nc; ++a) {
      // W_NN estimated with M's diagonal (exact for a diagonal M).
      double sum = 0.0;
      for (SparseMatrix::InnerIterator it(H, d * a); it; ++it) {
        const double mii = problem.M.coeff(it.row(), it.row());
        if (mii > 0.0) sum += it.value() * it.value() / mii;
      }
      wnn[a] = sum;
    }
    const Scaling scale = problem_scaling(q, wnn);
    const double mass_scale = scale.velocity / scale.impulse;
    const SparseMatrix M = problem.M * mass_scale;
    const Vector f = problem.f / scale.impulse, w = problem.w / scale.velocity;
    BodyForm form(rays, M, mass_scale, Vector(), &mass, H, f, w, options.ipm.linearise_friction);
    form.set_damping(options.ipm.damping);
    best_r = interior_point_impulses(form, rays, scale, q.norm(), options, warm_start, monitor, report);
  } else {
    report.status = SolverStatus::converged;
    report.message = "converged (no contacts)";
  }
  solution.r = best_r;
  solution.v = mass.velocity(problem.H, problem.f, solution.r);
  solution.u = problem.H.transpose() * solution.v + problem.w;
  const ErrorMeasure e = global_error(problem, q, solution.r, solution.v);
  report.error = e.error;
  report.max_contact_error = e.max_contact;
  report.equation_residual = e.equation_residual;
  if (!solution.r.allFinite() || !solution.v.allFinite()) {
    report.status = SolverStatus::diverged;
    report.message = "non-finite impulses";
  } else if (report.status == SolverStatus::converged && !(e.error <= options.tolerance)) {
    report.status = SolverStatus::max_iterations;
    report.message = "stopped with an error above the tolerance";
  }
  monitor.finish();
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace

std::string IpmOptions::validate() const {
  const IpmOptions& ipm = *this;  // the messages name the options as SolverOptions holds them
  std::ostringstream msg;
  if (!(ipm.step_fraction > 0.0 && ipm.step_fraction < 1.0))
    msg << "ipm.step_fraction must be in (0, 1) (got " << ipm.step_fraction << ")";
  else if (!(ipm.initial_slack > 0.0) || !(ipm.warm_start_shift > 0.0) || !(ipm.damping >= 0.0) ||
           !(ipm.smoothing >= 0.0))
    msg << "ipm.initial_slack and ipm.warm_start_shift must be > 0, ipm.damping and ipm.smoothing >= 0";
  else if (ipm.stall_iterations < 1)
    msg << "ipm.stall_iterations must be >= 1 (got " << ipm.stall_iterations << ")";
  return msg.str();
}

const SolverEntry& ipm_entry() {
  static const SolverEntry entry{
      .name = "ipm",
      .description = "primal-dual interior point (Mehrotra): 2D on the polyhedral cones, Newton systems in body form when M is known; 3D on the second-order cones; De Saxce's term linearised (semismooth)",
      .make = [] { return std::make_unique<IpmSolver>(); },
      .supports_1d = true,
      .supports_3d = true,
      .uses_factors = true,
      .validate_options = [](const SolverOptions& options) { return options.ipm.validate(); },
  };
  return entry;
}

}  // namespace nscd
