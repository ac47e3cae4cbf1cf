// The exact one-contact solves of nonlinear Gauss-Seidel (solvers/contact_local_solve.hpp),
// on random SPD and non-symmetric blocks, including stick-slip boundary cases.
#include <catch2/catch.hpp>

#include "solvers/contact_local_solve.hpp"

#include <Eigen/Dense>
#include <random>

using namespace nscd;

namespace {

template <int D>
Eigen::Matrix<double, D, D, Eigen::RowMajor> random_block(std::mt19937_64& rng, double asymmetry) {
  std::normal_distribution<double> N(0.0, 1.0);
  Eigen::Matrix<double, D, D, Eigen::RowMajor> G, S;
  for (int i = 0; i < D; ++i)
    for (int j = 0; j < D; ++j) G(i, j) = N(rng);
  Eigen::Matrix<double, D, D, Eigen::RowMajor> A = G * G.transpose();
  A.diagonal().array() += 0.2;
  for (int i = 0; i < D; ++i)
    for (int j = 0; j < D; ++j) S(i, j) = N(rng);
  return A + asymmetry * (S - S.transpose());
}

template <int D>
void check_random_blocks(double asymmetry, bool boundary) {
  std::mt19937_64 rng(1234 + D);
  std::normal_distribution<double> N(0.0, 1.0);
  std::uniform_real_distribution<double> U(0.0, 1.5);
  int solved = 0;
  const int trials = 4000;
  for (int trial = 0; trial < trials; ++trial) {
    const auto A = random_block<D>(rng, asymmetry);
    const double mu = U(rng);
    double b[D], r[D] = {0.0};
    if (boundary) {
      // b = -A r* with r* exactly on the cone's boundary: sticking and sliding coincide.
      double rstar[D];
      rstar[0] = 1.0;
      const double ang = 6.283185307179586 * U(rng) / 1.5;
      if (D == 2) {
        rstar[1] = (trial % 2 ? mu : -mu);
      } else {
        rstar[1] = mu * std::cos(ang);
        rstar[D - 1] = mu * std::sin(ang);
      }
      for (int i = 0; i < D; ++i) {
        b[i] = 0.0;
        for (int j = 0; j < D; ++j) b[i] -= A(i, j) * rstar[j];
      }
    } else {
      for (int i = 0; i < D; ++i) b[i] = N(rng);
    }
    bool ok;
    if constexpr (D == 2) {
      ok = contact_local_solve_2d(A.data(), b, mu, r);
      // The division-free form with the per-contact factors (nsgs's sweeps): the same
      // case, the same impulse to round-off.
      const LocalSolve2dFactors f = local_solve_2d_factors(A.data(), mu);
      double r2[2] = {0.0, 0.0};
      const bool ok2 = contact_local_solve_2d(f, A.data(), b, mu, r2);
      INFO("trial " << trial << ": r = " << r[0] << " " << r[1] << ", with the factors " << r2[0] << " " << r2[1]);
      if (asymmetry == 0.0) REQUIRE(ok2);
      const double size = 1.0 + std::abs(r[0]) + std::abs(r[1]);
      REQUIRE(std::abs(r2[0] - r[0]) + std::abs(r2[1] - r[1]) <= 1e-9 * size);
    } else
      ok = contact_local_solve_3d(A.data(), b, mu, r);
    double u[D];
    local_velocity<D>(A.data(), b, r, u);
    const double scale = 1.0 + std::abs(b[0]) + std::abs(b[1]);
    const double res = contact_residual<D>(r, u, mu);
    if (ok && res <= 1e-10 * scale) ++solved;
    INFO("trial " << trial << " boundary " << boundary << " mu " << mu << " residual " << res << "\nA = "
                  << A << "\nb = " << b[0] << " " << b[1] << " " << b[D - 1]);
    // An SPD block always has a solution: the local solve must find it.
    if (asymmetry == 0.0) {
      REQUIRE(ok);
      REQUIRE(res <= 1e-10 * scale);
    }
  }
  // Non-symmetric blocks: existence is not guaranteed for large asymmetry; require most.
  CHECK(solved >= (asymmetry == 0.0 ? trials : trials * 9 / 10));
}

}  // namespace

TEST_CASE("2D local solve: exact on random SPD blocks", "[local-solve]") {
  check_random_blocks<2>(0.0, false);
  check_random_blocks<2>(0.0, true);
}

TEST_CASE("3D local solve: exact on random SPD blocks", "[local-solve]") {
  check_random_blocks<3>(0.0, false);
  check_random_blocks<3>(0.0, true);
}

TEST_CASE("local solves on mildly non-symmetric blocks", "[local-solve]") {
  check_random_blocks<2>(0.05, false);
  check_random_blocks<3>(0.05, false);
}

// The projected local update of the nsgs step rules: iterated, it reaches the exact local
// solution on SPD blocks with the spectral step (nonexpansive), and the step lengths are
// those the rules state.
template <int D>
void check_projected_steps_reach_local_solution() {
  std::mt19937_64 rng(99 + D);
  std::normal_distribution<double> N(0.0, 1.0);
  std::uniform_real_distribution<double> U(0.0, 1.5);
  for (int trial = 0; trial < 300; ++trial) {
    const auto A = random_block<D>(rng, 0.0);
    const double mu = U(rng);
    double b[D], r[D] = {0.0}, rho[D];
    for (int i = 0; i < D; ++i) b[i] = N(rng);
    contact_step_lengths<D>(A.data(), NsgsStepRule::spectral, rho);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, D, D>> eig(A);
    for (int i = 0; i < D; ++i) REQUIRE(rho[i] == Approx(1.0 / eig.eigenvalues()(D - 1)).epsilon(1e-12));
    // Projected steps converge linearly (rate 1 - lambda_min / lambda_max): run enough of them.
    contact_projected_steps<D>(A.data(), b, mu, rho, 200000, r);
    double u[D];
    local_velocity<D>(A.data(), b, r, u);
    const double scale = 1.0 + std::abs(b[0]) + std::abs(b[D - 1]);
    INFO("trial " << trial << " mu " << mu << " cond " << eig.eigenvalues()(D - 1) / eig.eigenvalues()(0));
    CHECK(contact_residual<D>(r, u, mu) <= 1e-9 * scale);
  }
}

TEST_CASE("nsgs step rules: projected steps reach the local Coulomb solution", "[local-solve]") {
  check_projected_steps_reach_local_solution<2>();
  check_projected_steps_reach_local_solution<3>();
}

TEST_CASE("nsgs step rules: step lengths from the diagonal block", "[local-solve]") {
  // A = [[2, 0.5], [0.5, 6]]: lambda_max = 4 + sqrt(4 + 0.25), trace / 2 = 4, A_NN = 2.
  const double A[4] = {2.0, 0.5, 0.5, 6.0};
  double rho[2];
  contact_step_lengths<2>(A, NsgsStepRule::spectral, rho);
  CHECK(rho[0] == Approx(1.0 / (4.0 + std::sqrt(4.25))));
  CHECK(rho[1] == rho[0]);
  contact_step_lengths<2>(A, NsgsStepRule::trace, rho);
  CHECK(rho[0] == Approx(0.25));
  contact_step_lengths<2>(A, NsgsStepRule::normal, rho);
  CHECK(rho[0] == Approx(0.5));
  CHECK(rho[1] == Approx(0.5));
  // A degenerate block leaves the contact as it is (rho = 0), never a non-finite step.
  const double Z[4] = {0.0, 0.0, 0.0, -1.0};
  contact_step_lengths<2>(Z, NsgsStepRule::spectral, rho);
  CHECK(rho[0] == 0.0);
  contact_step_lengths<2>(Z, NsgsStepRule::normal, rho);
  CHECK(rho[0] == 0.0);
  // One projected step with rho = 1 / A_NN on a frictionless single contact is the exact
  // projected Gauss-Seidel update r = max(0, -b_N / A_NN).
  const double A1[1] = {4.0};
  double b1[1] = {-2.0}, r1[1] = {0.0}, rho1[1];
  contact_step_lengths<1>(A1, NsgsStepRule::normal, rho1);
  contact_projected_steps<1>(A1, b1, 0.0, rho1, 1, r1);
  CHECK(r1[0] == Approx(0.5));
}
