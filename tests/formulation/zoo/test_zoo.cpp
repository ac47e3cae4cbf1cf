// The problem zoo (formulation/zoo/zoo.hpp): the sizes and structure its users rely on.
#include <catch2/catch.hpp>

#include "formulation/block_matrix.hpp"
#include "formulation/zoo/zoo.hpp"

#include <Eigen/Dense>
#include <map>

using namespace nscd;

namespace {

double asymmetry(const SparseMatrix& W) {
  const Eigen::MatrixXd D(W);
  return (D - D.transpose()).norm() / D.norm();
}

}  // namespace

TEST_CASE("zoo: the hard cases are the 69 problems of nscd stress, symmetric PSD W", "[zoo]") {
  const std::vector<zoo::HardCase> cases = zoo::hard_cases();
  REQUIRE(cases.size() == 69);
  std::map<std::string, int> per_family;
  for (const zoo::HardCase& c : cases) {
    ++per_family[c.family];
    const LocalProblem& p = c.problem;
    INFO(c.family << " " << c.parameter);
    REQUIRE(p.W.rows() == p.size());
    REQUIRE(p.q.size() == p.size());
    CHECK(asymmetry(p.W) < 1e-14);
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig{Eigen::MatrixXd(p.W)};
    CHECK(eig.eigenvalues().minCoeff() >= -1e-12 * eig.eigenvalues().cwiseAbs().maxCoeff());
  }
  CHECK(per_family["mass-ratio"] == 4);
  CHECK(per_family["friction"] == 11);
  CHECK(per_family["scale"] == 11);
  CHECK(per_family["degenerate-3d"] == 5);
  // The 3x3 pile: 21 contacts for 27 DOFs; the tetrahedral pile: 9 contacts in 3D.
  CHECK(cases[8].parameter == "mu=0");
  CHECK(cases[8].problem.contacts() == 21);
  CHECK(cases[4].family == "mass-ratio-3d");
  CHECK(cases[4].problem.dimension == 3);
  CHECK(cases[4].problem.contacts() == 9);
}

TEST_CASE("zoo: the granular lattice of the kernel benchmark", "[zoo]") {
  const LocalProblem p = zoo::granular_lattice(500, 42);
  CHECK(p.dimension == 2);
  CHECK(p.contacts() == 1433);
  CHECK(BlockSparseMatrix::from_sparse(p.W, 2).blocks() == 15069);
  CHECK(asymmetry(p.W) < 1e-14);
  // W = H^T G with the factors kept beside it.
  const Eigen::MatrixXd HtG = Eigen::MatrixXd(p.factors.H).transpose() * Eigen::MatrixXd(p.factors.G);
  CHECK((HtG - Eigen::MatrixXd(p.W)).norm() <= 1e-12 * HtG.norm());
  // The same seed gives the same problem.
  CHECK((zoo::granular_lattice(500, 42).q - p.q).norm() == 0.0);
}

TEST_CASE("zoo: the pressed lattice is the same lattice with every contact closing", "[zoo]") {
  const LocalProblem random = zoo::granular_lattice(500, 42);
  const LocalProblem pressed = zoo::pressed_lattice(500, 42);
  REQUIRE(pressed.contacts() == random.contacts());
  CHECK((Eigen::MatrixXd(pressed.W) - Eigen::MatrixXd(random.W)).norm() == 0.0);
  // q = H^T M^-1 f + w: a tenth of the random lattice's body forces, and w_N = -1.
  Vector expected = 0.1 * random.q;
  for (int a = 0; a < random.contacts(); ++a) expected[2 * a] -= 1.0;
  CHECK((pressed.q - expected).norm() <= 1e-12 * expected.norm());
  // Every contact approaching in the pressed one; about half in the random one.
  int closing_pressed = 0, closing_random = 0;
  for (int a = 0; a < random.contacts(); ++a) {
    closing_pressed += pressed.q[2 * a] < 0.0;
    closing_random += random.q[2 * a] < 0.0;
  }
  CHECK(closing_pressed == pressed.contacts());
  CHECK(closing_random < 0.75 * random.contacts());
  CHECK(closing_random > 0.25 * random.contacts());
}

TEST_CASE("zoo: random dense and overflowing problems", "[zoo]") {
  std::mt19937 rng(3);
  const LocalProblem p = zoo::random_dense(10, 0.5, 0.0, rng);
  CHECK(p.contacts() == 10);
  CHECK(p.W.rows() == 20);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig{Eigen::MatrixXd(p.W)};
  CHECK(eig.eigenvalues().minCoeff() >= 1.0 - 1e-12);  // B B^T / m + I
  const LocalProblem skewed = zoo::random_dense(10, 0.5, 0.3, rng);
  CHECK(asymmetry(skewed.W) > 0.01);
  const LocalProblem o = zoo::overflowing();
  CHECK(o.contacts() == 1);
  CHECK(o.q[0] == -1e300);
  CHECK(o.W.coeff(0, 0) == 1e-300);
}
