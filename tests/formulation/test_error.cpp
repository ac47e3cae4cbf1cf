// The error measure (formulation.md §4): zero at exact solutions, positive away from them.
#include <catch2/catch.hpp>

#include "formulation/cone.hpp"
#include "formulation/error.hpp"

#include <algorithm>
#include <cmath>
#include <random>

using namespace nscd;

namespace {

LocalProblem one_contact(int d, Eigen::MatrixXd Wd, Vector q, double mu) {
  LocalProblem p;
  p.dimension = d;
  p.W = Wd.sparseView();
  p.q = std::move(q);
  p.mu = Vector::Constant(1, mu);
  return p;
}

}  // namespace

TEST_CASE("error is zero at exact solutions of each regime", "[error]") {
  Eigen::MatrixXd W2(2, 2);
  W2 << 2.0, 0.0, 0.0, 1.0;
  SECTION("separating: q_N > 0, r = 0") {
    auto p = one_contact(2, W2, Vector::Map(std::vector<double>{1.0, 3.0}.data(), 2), 0.5);
    CHECK(local_error(p, Vector::Zero(2)).error == 0.0);
  }
  SECTION("sticking: r = -W^-1 q inside the cone") {
    Vector q(2);
    q << -2.0, 0.2;  // r = (1, -0.2), |r_T| = 0.2 <= 0.5
    auto p = one_contact(2, W2, q, 0.5);
    Vector r(2);
    r << 1.0, -0.2;
    CHECK(local_error(p, r).error == Approx(0.0).margin(1e-16));
  }
  SECTION("sliding: r_T = -mu r_N sign(u_T), u_N = 0") {
    Vector q(2);
    q << -2.0, 3.0;  // r_N = 1, r_T = -0.5 -> u_T = -0.5 + 3 = 2.5 > 0
    auto p = one_contact(2, W2, q, 0.5);
    Vector r(2);
    r << 1.0, -0.5;
    CHECK(local_error(p, r).error == Approx(0.0).margin(1e-16));
    // Wrong sliding direction is an error.
    r << 1.0, 0.5;
    CHECK(local_error(p, r).error > 1e-2);
  }
  SECTION("3D sliding") {
    Eigen::MatrixXd W3 = Eigen::MatrixXd::Identity(3, 3);
    Vector q(3);
    q << -1.0, 3.0, 4.0;  // r_N = 1, r_T = -0.5 (0.6, 0.8), u_T = (3 - 0.3, 4 - 0.4) parallel
    auto p = one_contact(3, W3, q, 0.5);
    Vector r(3);
    r << 1.0, -0.3, -0.4;
    const auto e = local_error(p, r);
    CHECK(e.error == Approx(0.0).margin(1e-15));
    CHECK(e.max_contact == Approx(0.0).margin(1e-15));
  }
}

TEST_CASE("error is positive away from the solution and normalised as stated", "[error]") {
  Eigen::MatrixXd W2(2, 2);
  W2 << 1.0, 0.0, 0.0, 1.0;
  Vector q(2);
  q << -1.0, 0.0;  // solution r = (1, 0)
  LocalProblem p = one_contact(2, W2, q, 0.3);
  // At r = 0: u = q, F = r - P_K(r - u) = -P_K((1, 0)) = (-1, 0): ||F|| = 1;
  // denominator max(||q||, ||r||, ||u||) = 1.
  CHECK(local_error(p, Vector::Zero(2)).error == Approx(1.0));
  CHECK(local_error(p, Vector::Zero(2)).max_contact == Approx(1.0));
  // Scaling q and r by 10 leaves err unchanged (relative measure).
  LocalProblem p10 = p;
  p10.q *= 10.0;
  CHECK(local_error(p10, Vector::Zero(2)).error == Approx(1.0));
}

TEST_CASE("error is unnormalised when q, r and u all vanish", "[error]") {
  LocalProblem p = one_contact(2, Eigen::MatrixXd::Identity(2, 2), Vector::Zero(2), 0.5);
  CHECK(local_error(p, Vector::Zero(2)).error == 0.0);
}

TEST_CASE("max contact error reveals one bad contact", "[error]") {
  LocalProblem p;
  p.dimension = 2;
  const int nc = 100;
  p.W = Eigen::MatrixXd::Identity(2 * nc, 2 * nc).sparseView();
  p.q = Vector::Zero(2 * nc);
  for (int a = 0; a < nc; ++a) p.q[2 * a] = -1.0;
  p.mu = Vector::Constant(nc, 0.5);
  Vector r = Vector::Zero(2 * nc);
  for (int a = 0; a < nc; ++a) r[2 * a] = 1.0;
  CHECK(local_error(p, r).error == Approx(0.0).margin(1e-15));
  r[2 * 7] = 0.9;
  const auto e = local_error(p, r);
  CHECK(e.max_contact == Approx(0.1));
  CHECK(e.error == Approx(0.1 / std::sqrt(double(nc))).epsilon(0.02));
}

TEST_CASE("2D natural map in two-contact lanes gives the per-contact formula's bits", "[error]") {
  // natural_map_residual (error.cpp) evaluates 2D contacts two at a time without a branch;
  // the reference here is formulation.md §4 contact by contact (cone.hpp's projection),
  // summed left to right: fewer contacts than one summation block (kSumBlock = 2048,
  // formulation/parallel.hpp). Every regime appears, with t = 0 and an odd count (a tail).
  const int nc = 1001;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> any(-1.0, 1.0);
  std::uniform_int_distribution<int> kind(0, 5);
  Vector r(2 * nc), u(2 * nc), mu(nc);
  for (int a = 0; a < nc; ++a) {
    mu[a] = a % 7 == 0 ? 0.0 : 0.1 + 0.5 * std::abs(any(rng));
    r[2 * a] = any(rng);
    r[2 * a + 1] = any(rng);
    u[2 * a] = any(rng);
    u[2 * a + 1] = any(rng);
    switch (kind(rng)) {
      case 0: r[2 * a] = r[2 * a + 1] = 0.0; u[2 * a] = std::abs(u[2 * a]); break;  // open
      case 1: u[2 * a] = 0.0; u[2 * a + 1] = 0.0; r[2 * a + 1] = 0.0; break;         // t = 0 cases
      case 2: u[2 * a + 1] = -r[2 * a + 1]; break;                                      // z_T = 2 r_T
      default: break;
    }
  }
  double squared = 0.0, largest_sq = 0.0;
  for (int a = 0; a < nc; ++a) {
    const double* ra = r.data() + 2 * a;
    const double* ua = u.data() + 2 * a;
    double z[2] = {ra[0] - (ua[0] + mu[a] * std::abs(ua[1])), ra[1] - ua[1]};
    friction_cone_projection<2>(z, mu[a]);
    double sq = 0.0;
    for (int k = 0; k < 2; ++k) sq += (ra[k] - z[k]) * (ra[k] - z[k]);
    squared += sq;
    largest_sq = std::max(largest_sq, sq);
  }
  const double largest = std::sqrt(largest_sq);
  for (int threads : {1, 2}) {
    const NaturalMap f = natural_map_residual(2, mu, r, u, threads);
    CHECK(f.squared_norm == squared);
    CHECK(f.max_contact == largest);
  }
}
