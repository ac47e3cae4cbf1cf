// DelassusAssembler: W = H^T M^-1 H, q = H^T M^-1 f + w (formulation.md §2),
// against dense computations, on the block-diagonal and the CHOLMOD paths.
#include <Eigen/Dense>
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "formulation/delassus.hpp"

using nscd::DelassusAssembler;
using nscd::GlobalProblem;
using nscd::LocalProblem;
using nscd::SparseMatrix;
using nscd::TriangularMassReading;
using nscd::Vector;

namespace {

using Triplet = Eigen::Triplet<double, int>;

SparseMatrix sparse(int rows, int cols, const std::vector<Triplet>& triplets) {
  SparseMatrix A(rows, cols);
  A.setFromTriplets(triplets.begin(), triplets.end());
  return A;
}

// max_ij |W_ij - R_ij| / sqrt(R_ii R_jj): W's error on the scale of the PSD reference.
double scaled_difference(const SparseMatrix& W, const Eigen::MatrixXd& R) {
  const Eigen::MatrixXd D = Eigen::MatrixXd(W) - R;
  double worst = 0.0;
  for (int j = 0; j < R.cols(); ++j)
    for (int i = 0; i < R.rows(); ++i)
      worst = std::max(worst, std::abs(D(i, j)) / std::sqrt(R(i, i) * R(j, j)));
  return worst;
}

struct Reference {
  Eigen::MatrixXd W;
  Vector q;
  double f_energy;  // sqrt(f^T M^-1 f): with sqrt(W_ii), the scale of (H^T M^-1 f)_i
};

Reference dense_reference(const SparseMatrix& M, const SparseMatrix& H, const Vector& f,
                          const Vector& w) {
  const Eigen::LLT<Eigen::MatrixXd> llt{Eigen::MatrixXd(M)};
  REQUIRE(llt.info() == Eigen::Success);
  const Eigen::MatrixXd Hd(H);
  const Vector minv_f = llt.solve(f);
  return {Hd.transpose() * llt.solve(Hd), Hd.transpose() * minv_f + w, std::sqrt(f.dot(minv_f))};
}

// max_i |q_i - R_i| / (sqrt(W_ii) sqrt(f^T M^-1 f) + |w_i|)
double scaled_difference(const Vector& q, const Reference& reference, const Vector& w) {
  double worst = 0.0;
  for (int i = 0; i < q.size(); ++i)
    worst =
        std::max(worst, std::abs(q[i] - reference.q[i]) /
                            (std::sqrt(reference.W(i, i)) * reference.f_energy + std::abs(w[i])));
  return worst;
}

bool is_stored(const SparseMatrix& A, int i, int j) {
  for (SparseMatrix::InnerIterator it(A, j); it; ++it)
    if (it.row() == i) return true;
  return false;
}

bool same_pattern(const SparseMatrix& A, const SparseMatrix& B) {
  if (A.rows() != B.rows() || A.cols() != B.cols() || A.nonZeros() != B.nonZeros()) return false;
  for (int j = 0; j <= A.cols(); ++j)
    if (A.outerIndexPtr()[j] != B.outerIndexPtr()[j]) return false;
  for (int p = 0; p < A.nonZeros(); ++p)
    if (A.innerIndexPtr()[p] != B.innerIndexPtr()[p]) return false;
  return true;
}

Vector random_vector(int n, std::mt19937& rng) {
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  Vector v(n);
  for (int i = 0; i < n; ++i) v[i] = uniform(rng);
  return v;
}

// 7 dofs: body A = diag(2, 2, 0.5) (dofs 0-2), body B with a coupled 3x3 inertia
// (dofs 3-5), and a wall moving along x (dof 6, 1x1). Blocks: 1, 1, 1, 3, 1.
std::vector<Triplet> two_bodies_and_wall_triplets(double scale = 1.0) {
  std::vector<Triplet> t = {{0, 0, 2.0}, {1, 1, 2.0}, {2, 2, 0.5}, {6, 6, 5.0}};
  const double inertia[3][3] = {{3.0, 0.2, 0.4}, {0.2, 3.0, -0.3}, {0.4, -0.3, 1.2}};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) t.emplace_back(3 + i, 3 + j, scale * inertia[i][j]);
  return t;
}
SparseMatrix two_bodies_and_wall_mass(double scale = 1.0) {
  return sparse(7, 7, two_bodies_and_wall_triplets(scale));
}

// Columns 2a, 2a+1 (normal, tangent) of a 2D contact on the dofs (vx, vy, omega)
// starting at `dof`, lever arm d = c - x: (n, d x n) and (t, d x t), times sign.
void add_rigid_contact(std::vector<Triplet>& t, int contact, int dof, double sign,
                       const Eigen::Vector2d& lever, const Eigen::Vector2d& n) {
  const Eigen::Vector2d tangent(-n.y(), n.x());
  const Eigen::Vector2d axes[2] = {n, tangent};
  for (int k = 0; k < 2; ++k) {
    const Eigen::Vector2d& e = axes[k];
    t.emplace_back(dof, 2 * contact + k, sign * e.x());
    t.emplace_back(dof + 1, 2 * contact + k, sign * e.y());
    t.emplace_back(dof + 2, 2 * contact + k, sign * (lever.x() * e.y() - lever.y() * e.x()));
  }
}

// 3 contacts: 0 between A and B, 1 between B and the wall, 2 between A and a fixed wall.
SparseMatrix three_contacts(double angle = 0.3) {
  std::vector<Triplet> t;
  const Eigen::Vector2d n0(std::cos(angle), std::sin(angle));
  add_rigid_contact(t, 0, 0, 1.0, Eigen::Vector2d(-0.4, 0.1), n0);
  add_rigid_contact(t, 0, 3, -1.0, Eigen::Vector2d(0.5, 0.2), n0);
  const Eigen::Vector2d n1(-1.0, 0.0);
  add_rigid_contact(t, 1, 3, 1.0, Eigen::Vector2d(0.6, -0.1), n1);
  t.emplace_back(6, 2, 1.0);  // the wall's vx: -n1.x = 1 and -t1.x = 0 (stored)
  t.emplace_back(6, 3, 0.0);
  add_rigid_contact(t, 2, 0, 1.0, Eigen::Vector2d(0.0, -0.5), Eigen::Vector2d(0.0, 1.0));
  return sparse(7, 6, t);
}

// Tridiagonal SPD (diagonally dominant) n x n.
SparseMatrix tridiagonal(int n, std::mt19937& rng, double diagonal = 4.0, double coupling = 1.0) {
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::vector<Triplet> t;
  for (int i = 0; i < n; ++i) {
    t.emplace_back(i, i, diagonal + uniform(rng));
    if (i + 1 < n) {
      const double c = coupling * (2.0 * uniform(rng) - 1.0);
      t.emplace_back(i, i + 1, c);
      t.emplace_back(i + 1, i, c);
    }
  }
  return sparse(n, n, t);
}

// The upper (or lower) triangle of A, diagonal included.
SparseMatrix triangle(const SparseMatrix& A, bool upper) {
  std::vector<Triplet> t;
  for (int j = 0; j < A.outerSize(); ++j)
    for (SparseMatrix::InnerIterator it(A, j); it; ++it)
      if (upper ? it.row() <= it.col() : it.row() >= it.col()) t.emplace_back(it.row(), it.col(), it.value());
  return sparse(static_cast<int>(A.rows()), static_cast<int>(A.cols()), t);
}

// rows x cols with `per_column` random entries per column.
SparseMatrix random_sparse(int rows, int cols, int per_column, std::mt19937& rng) {
  std::uniform_int_distribution<int> row(0, rows - 1);
  std::uniform_real_distribution<double> value(-1.0, 1.0);
  std::vector<Triplet> t;
  for (int j = 0; j < cols; ++j)
    for (int k = 0; k < per_column; ++k) t.emplace_back(row(rng), j, value(rng));
  return sparse(rows, cols, t);
}

// Block diagonal with dense random SPD blocks of the given sizes.
SparseMatrix dense_blocks(const std::vector<int>& sizes) {
  std::vector<Triplet> t;
  int first = 0;
  for (int size : sizes) {
    Eigen::MatrixXd R = Eigen::MatrixXd::Random(size, size);
    const Eigen::MatrixXd B = R * R.transpose() + size * Eigen::MatrixXd::Identity(size, size);
    for (int i = 0; i < size; ++i)
      for (int j = 0; j < size; ++j) t.emplace_back(first + i, first + j, B(i, j));
    first += size;
  }
  return sparse(first, first, t);
}

// A 2D granular packing: a grid of disks (radius 0.5, m ~ 1, I ~ 1e-10 as in the
// gfc2d FCLIB file: badly scaled), contacts between neighbours and with the ground.
GlobalProblem granular_problem(int columns, int rows, std::mt19937& rng) {
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const int bodies = columns * rows;
  GlobalProblem problem;
  problem.dimension = 2;
  std::vector<Triplet> mass;
  std::vector<Eigen::Vector2d> centre(bodies);
  for (int b = 0; b < bodies; ++b) {
    const double m = 0.8 + 0.4 * uniform(rng);
    mass.emplace_back(3 * b, 3 * b, m);
    mass.emplace_back(3 * b + 1, 3 * b + 1, m);
    mass.emplace_back(3 * b + 2, 3 * b + 2, 1e-10 * (1.0 + uniform(rng)));
    centre[b] = Eigen::Vector2d(b % columns, b / columns) +
                0.05 * Eigen::Vector2d(uniform(rng), uniform(rng));
  }
  std::vector<Triplet> h;
  int contact = 0;
  const double radius = 0.5;
  auto contact_between = [&](int i, int j) {  // normal from j to i
    const Eigen::Vector2d n = (centre[i] - centre[j]).normalized();
    add_rigid_contact(h, contact, 3 * i, 1.0, -radius * n, n);
    add_rigid_contact(h, contact, 3 * j, -1.0, radius * n, n);
    ++contact;
  };
  for (int b = 0; b < bodies; ++b) {
    if (b % columns + 1 < columns) contact_between(b + 1, b);
    if (b + columns < bodies) contact_between(b + columns, b);
    if (b < columns) {  // ground below, normal +y
      add_rigid_contact(h, contact, 3 * b, 1.0, Eigen::Vector2d(0.0, -radius),
                        Eigen::Vector2d(0.0, 1.0));
      ++contact;
    }
  }
  problem.M = sparse(3 * bodies, 3 * bodies, mass);
  problem.H = sparse(3 * bodies, 2 * contact, h);
  problem.f = random_vector(3 * bodies, rng);
  for (int b = 0; b < bodies; ++b) problem.f[3 * b + 2] *= 1e-10;  // torques on the inertia's scale
  problem.w = random_vector(2 * contact, rng);
  problem.mu = Vector::Constant(contact, 0.5);
  problem.info.title = "granular";
  problem.info.description = "synthetic packing";
  problem.info.math_info = "none";
  return problem;
}

// Which bodies each contact of granular_problem touches (from H's pattern).
std::vector<std::vector<int>> contact_bodies(const GlobalProblem& problem) {
  std::vector<std::vector<int>> bodies(problem.contacts());
  for (int a = 0; a < problem.contacts(); ++a)
    for (SparseMatrix::InnerIterator it(problem.H, 2 * a); it; ++it) {
      const int body = static_cast<int>(it.row()) / 3;
      if (bodies[a].empty() || bodies[a].back() != body) bodies[a].push_back(body);
    }
  return bodies;
}

constexpr double kTolerance = 1e-12;

}  // namespace

TEST_CASE("block-diagonal M: W and q equal the dense H^T M^-1 H", "[delassus]") {
  std::mt19937 rng(1);
  const SparseMatrix M = two_bodies_and_wall_mass();
  const SparseMatrix H = three_contacts();
  const Vector f = random_vector(7, rng), w = random_vector(6, rng);
  DelassusAssembler assembler;
  REQUIRE(assembler.factorize(M));
  CHECK(assembler.block_diagonal());
  CHECK(assembler.largest_block() == 3);
  CHECK(assembler.symbolic_analyses() == 1);
  SparseMatrix W;
  Vector q;
  REQUIRE(assembler.assemble(H, f, w, W, q));
  const Reference reference = dense_reference(M, H, f, w);
  CHECK(scaled_difference(W, reference.W) <= kTolerance);
  CHECK(scaled_difference(q, reference, w) <= kTolerance);
  CHECK((Eigen::MatrixXd(W) - Eigen::MatrixXd(W).transpose()).norm() == 0.0);

  // One 2x2 block per pair of contacts that share a body: contacts 1 and 2 share none.
  CHECK(is_stored(W, 0, 2));
  CHECK(is_stored(W, 0, 4));
  CHECK_FALSE(is_stored(W, 2, 4));
  CHECK_FALSE(is_stored(W, 5, 3));
}

TEST_CASE("general sparse SPD M (tridiagonal): the CHOLMOD path equals the dense computation",
          "[delassus]") {
  std::mt19937 rng(2);
  const SparseMatrix M = tridiagonal(50, rng);
  const SparseMatrix H = random_sparse(50, 20, 3, rng);
  const Vector f = random_vector(50, rng), w = random_vector(20, rng);
  DelassusAssembler assembler;
  REQUIRE(assembler.factorize(M));
  CHECK_FALSE(assembler.block_diagonal());
  CHECK(assembler.largest_block() == 0);
  SparseMatrix W;
  Vector q;
  REQUIRE(assembler.assemble(H, f, w, W, q));
  const Reference reference = dense_reference(M, H, f, w);
  CHECK(scaled_difference(W, reference.W) <= kTolerance);
  CHECK(scaled_difference(q, reference, w) <= kTolerance);
  CHECK((Eigen::MatrixXd(W) - Eigen::MatrixXd(W).transpose()).norm() == 0.0);
  CHECK(W.nonZeros() == 20 * 20);  // M is irreducible: M^-1 and W are structurally full

  const Vector b = random_vector(50, rng);
  CHECK((assembler.solve_mass(b) - Eigen::MatrixXd(M).llt().solve(b)).norm() <=
        kTolerance * b.norm());
}

TEST_CASE("blocks larger than 12 go to CHOLMOD - forcing CHOLMOD agrees with the block path",
          "[delassus]") {
  std::mt19937 rng(3);
  SECTION("two dense 15 x 15 blocks") {
    const SparseMatrix M = dense_blocks({15, 15});
    std::vector<Triplet> t;  // columns 0-3 in block 0, 4-7 in block 1, 8-9 in both
    for (int j = 0; j < 10; ++j)
      for (int k = 0; k < 3; ++k) t.emplace_back((j < 4 ? 0 : 15) + 5 * k + j % 4, j, 1.0 + j - k);
    t.emplace_back(3, 8, 0.5);
    t.emplace_back(2, 9, -0.5);
    const SparseMatrix H = sparse(30, 10, t);
    const Vector f = random_vector(30, rng), w = random_vector(10, rng);
    DelassusAssembler assembler;
    REQUIRE(assembler.factorize(M));
    CHECK_FALSE(assembler.block_diagonal());
    SparseMatrix W;
    Vector q;
    REQUIRE(assembler.assemble(H, f, w, W, q));
    const Reference reference = dense_reference(M, H, f, w);
    CHECK(scaled_difference(W, reference.W) <= kTolerance);
    CHECK(scaled_difference(q, reference, w) <= kTolerance);
    CHECK_FALSE(is_stored(W, 0, 4));  // different components: structurally zero
    CHECK(is_stored(W, 0, 8));
    CHECK(is_stored(W, 4, 8));
  }
  SECTION("rigid bodies, forced CHOLMOD") {
    const SparseMatrix M = two_bodies_and_wall_mass();
    const SparseMatrix H = three_contacts();
    const Vector f = random_vector(7, rng), w = random_vector(6, rng);
    DelassusAssembler blocks, cholmod;
    cholmod.set_force_cholmod(true);
    REQUIRE(blocks.factorize(M));
    REQUIRE(cholmod.factorize(M));
    CHECK(blocks.block_diagonal());
    CHECK_FALSE(cholmod.block_diagonal());
    SparseMatrix W_blocks, W_cholmod;
    Vector q_blocks, q_cholmod;
    REQUIRE(blocks.assemble(H, f, w, W_blocks, q_blocks));
    REQUIRE(cholmod.assemble(H, f, w, W_cholmod, q_cholmod));
    CHECK(same_pattern(W_blocks, W_cholmod));
    const Reference reference = dense_reference(M, H, f, w);
    CHECK(scaled_difference(W_cholmod, Eigen::MatrixXd(W_blocks)) <= kTolerance);
    CHECK(scaled_difference(q_cholmod, reference, w) <= kTolerance);
    CHECK(scaled_difference(q_blocks, reference, w) <= kTolerance);
  }
  SECTION("granular packing, forced CHOLMOD") {
    const GlobalProblem problem = granular_problem(5, 4, rng);
    DelassusAssembler blocks, cholmod;
    cholmod.set_force_cholmod(true);
    LocalProblem from_blocks, from_cholmod;
    REQUIRE(blocks.reduce(problem, from_blocks));
    REQUIRE(cholmod.reduce(problem, from_cholmod));
    CHECK(same_pattern(from_blocks.W, from_cholmod.W));
    CHECK(scaled_difference(from_cholmod.W, Eigen::MatrixXd(from_blocks.W)) <= kTolerance);
    const Reference reference = dense_reference(problem.M, problem.H, problem.f, problem.w);
    CHECK(scaled_difference(from_cholmod.q, reference, problem.w) <= kTolerance);
  }
}

TEST_CASE("the symbolic analysis is reused while the pattern of M is unchanged", "[delassus]") {
  std::mt19937 rng(4);
  SparseMatrix W;
  Vector q;
  SECTION("block path") {
    const SparseMatrix H = three_contacts();
    const Vector f = random_vector(7, rng), w = random_vector(6, rng);
    DelassusAssembler assembler;
    REQUIRE(assembler.factorize(two_bodies_and_wall_mass()));
    REQUIRE(assembler.assemble(H, f, w, W, q));
    const SparseMatrix first_W = W;
    const SparseMatrix M2 = two_bodies_and_wall_mass(1.7);
    REQUIRE(assembler.factorize(M2));
    CHECK(assembler.symbolic_analyses() == 1);
    const SparseMatrix H2 = three_contacts(0.9);  // same pattern, new values
    REQUIRE(assembler.assemble(H2, f, w, W, q));
    CHECK(same_pattern(W, first_W));
    const Reference reference = dense_reference(M2, H2, f, w);
    CHECK(scaled_difference(W, reference.W) <= kTolerance);
    CHECK(scaled_difference(q, reference, w) <= kTolerance);

    std::vector<Triplet> coupled = two_bodies_and_wall_triplets();
    coupled.emplace_back(0, 1, 0.1);
    coupled.emplace_back(1, 0, 0.1);
    const SparseMatrix M3 = sparse(7, 7, coupled);
    REQUIRE(assembler.factorize(M3));
    CHECK(assembler.symbolic_analyses() == 2);
    REQUIRE(assembler.assemble(H2, f, w, W, q));
    CHECK(scaled_difference(W, dense_reference(M3, H2, f, w).W) <= kTolerance);

    assembler.set_force_cholmod(true);
    REQUIRE(assembler.factorize(M3));
    CHECK(assembler.symbolic_analyses() == 3);
    CHECK_FALSE(assembler.block_diagonal());
  }
  SECTION("CHOLMOD path") {
    const SparseMatrix M = tridiagonal(50, rng);
    const SparseMatrix H = random_sparse(50, 12, 2, rng);
    const Vector f = random_vector(50, rng), w = random_vector(12, rng);
    DelassusAssembler assembler;
    REQUIRE(assembler.factorize(M));
    SparseMatrix M2 = M;  // same pattern, new (symmetric) values
    for (int j = 0; j < M2.outerSize(); ++j)
      for (SparseMatrix::InnerIterator it(M2, j); it; ++it)
        it.valueRef() *= 1.0 + 0.1 * std::sin(it.row() + j);
    REQUIRE(assembler.factorize(M2));
    CHECK(assembler.symbolic_analyses() == 1);
    REQUIRE(assembler.assemble(H, f, w, W, q));
    const Reference reference = dense_reference(M2, H, f, w);
    CHECK(scaled_difference(W, reference.W) <= kTolerance);
    CHECK(scaled_difference(q, reference, w) <= kTolerance);

    std::vector<Triplet> t;
    for (int j = 0; j < M.outerSize(); ++j)
      for (SparseMatrix::InnerIterator it(M, j); it; ++it)
        t.emplace_back(it.row(), it.col(), it.value());
    t.emplace_back(0, 49, 0.01);
    t.emplace_back(49, 0, 0.01);
    const SparseMatrix M3 = sparse(50, 50, t);
    REQUIRE(assembler.factorize(M3));
    CHECK(assembler.symbolic_analyses() == 2);
    REQUIRE(assembler.assemble(H, f, w, W, q));
    CHECK(scaled_difference(W, dense_reference(M3, H, f, w).W) <= kTolerance);
  }
}

namespace {

// W = H^T M^-1 H and q = H^T M^-1 f + w by a dense LU of M (any invertible M), and
// max_ij |W_ij - R_ij| / sqrt(|R_ii R_jj|), max_i |q_i - R_i| / (1 + |R_i|).
struct DenseLuReference {
  Eigen::MatrixXd W;
  Vector q;
};
DenseLuReference dense_lu_reference(const Eigen::MatrixXd& M, const SparseMatrix& H, const Vector& f,
                                    const Vector& w) {
  const Eigen::PartialPivLU<Eigen::MatrixXd> lu(M);
  const Eigen::MatrixXd Hd(H);
  return {Hd.transpose() * lu.solve(Hd), Hd.transpose() * lu.solve(f) + w};
}
double lu_scaled_difference(const SparseMatrix& W, const Eigen::MatrixXd& R) {
  const Eigen::MatrixXd D = Eigen::MatrixXd(W) - R;
  double worst = 0.0;
  for (int j = 0; j < R.cols(); ++j)
    for (int i = 0; i < R.rows(); ++i)
      worst = std::max(worst, std::abs(D(i, j)) / std::sqrt(std::abs(R(i, i) * R(j, j))));
  return worst;
}
double lu_scaled_difference(const Vector& q, const Vector& reference) {
  return ((q - reference).array().abs() / (1.0 + reference.array().abs())).maxCoeff();
}

}  // namespace

TEST_CASE("how M is read: full symmetric, one triangle, non-symmetric, each against a dense LU",
          "[delassus]") {
  std::mt19937 rng(11);
  // 30 dofs (one 30 x 30 block: CHOLMOD for the symmetric readings), 10 contacts in 2D.
  const SparseMatrix full = tridiagonal(30, rng);
  const Eigen::MatrixXd full_dense(full);
  GlobalProblem problem;
  problem.dimension = 2;
  problem.H = random_sparse(30, 20, 3, rng);
  problem.f = random_vector(30, rng);
  problem.w = random_vector(20, rng);
  problem.mu = Vector::Constant(10, 0.4);

  auto check_against = [&](const SparseMatrix& M, const Eigen::MatrixXd& reference_M, TriangularMassReading reading,
                           const std::string& expected_reading, bool expect_lu) {
    INFO("expected reading: " << expected_reading);
    problem.M = M;
    DelassusAssembler assembler;
    assembler.set_triangular_mass_reading(reading);
    LocalProblem local;
    REQUIRE(assembler.reduce(problem, local));
    CHECK(assembler.mass_reading() == expected_reading);
    CHECK(assembler.lu() == expect_lu);
    const DenseLuReference reference = dense_lu_reference(reference_M, problem.H, problem.f, problem.w);
    CHECK(lu_scaled_difference(local.W, reference.W) <= kTolerance);
    CHECK(lu_scaled_difference(local.q, reference.q) <= kTolerance);
    const Vector b = random_vector(30, rng);
    CHECK((assembler.solve_mass(b) - reference_M.partialPivLu().solve(b)).norm() <= kTolerance * b.norm());
    return Eigen::MatrixXd(local.W);
  };

  SECTION("full symmetric M: CHOLMOD, W exactly symmetric") {
    const Eigen::MatrixXd W = check_against(full, full_dense, TriangularMassReading::symmetric_half,
                                            "M read as given: symmetric, CHOLMOD LL^T", false);
    CHECK((W - W.transpose()).norm() == 0.0);
  }
  SECTION("its upper and lower triangles: read as the symmetric M they halve (default)") {
    for (bool upper : {true, false}) {
      const std::string side = upper ? "upper" : "lower";
      const Eigen::MatrixXd W =
          check_against(triangle(full, upper), full_dense, TriangularMassReading::symmetric_half,
                        "M read as the " + side + " triangle of a symmetric matrix (mirrored), CHOLMOD LL^T", false);
      CHECK((W - W.transpose()).norm() == 0.0);
    }
  }
  SECTION("its upper and lower triangles read as given: triangular, UMFPACK LU, W non-symmetric") {
    for (bool upper : {true, false}) {
      const SparseMatrix T = triangle(full, upper);
      const std::string side = upper ? "upper" : "lower";
      const Eigen::MatrixXd W = check_against(T, Eigen::MatrixXd(T), TriangularMassReading::as_given,
                                              "M read as given: " + side + " triangular (non-symmetric), UMFPACK LU",
                                              true);
      CHECK((W - W.transpose()).norm() > 1e-3 * W.norm());
    }
  }
  SECTION("a non-symmetric M (both triangles, M_ij != M_ji): UMFPACK LU whatever the reading") {
    SparseMatrix M = full;
    for (int j = 0; j < M.outerSize(); ++j)
      for (SparseMatrix::InnerIterator it(M, j); it; ++it)
        if (it.row() > it.col()) it.valueRef() += 0.3;
    for (TriangularMassReading reading : {TriangularMassReading::symmetric_half, TriangularMassReading::as_given})
      check_against(M, Eigen::MatrixXd(M), reading, "M read as given: non-symmetric, UMFPACK LU", true);
  }
  SECTION("rigid bodies: the upper triangle of a block-diagonal M stays on the block path") {
    problem.M = triangle(two_bodies_and_wall_mass(), true);
    problem.H = three_contacts();
    problem.f = random_vector(7, rng);
    problem.w = random_vector(6, rng);
    problem.mu = Vector::Constant(3, 0.4);
    DelassusAssembler assembler;
    LocalProblem local;
    REQUIRE(assembler.reduce(problem, local));
    CHECK(assembler.block_diagonal());
    CHECK_FALSE(local.factors.empty());
    CHECK(assembler.mass_reading() ==
          "M read as the upper triangle of a symmetric matrix (mirrored), block diagonal (largest block 3): dense "
          "LL^T per block");
    const DenseLuReference reference =
        dense_lu_reference(Eigen::MatrixXd(two_bodies_and_wall_mass()), problem.H, problem.f, problem.w);
    CHECK(lu_scaled_difference(local.W, reference.W) <= kTolerance);
    CHECK(lu_scaled_difference(local.q, reference.q) <= kTolerance);

    // The same block, non-symmetric in both triangles: LU, no factors.
    std::vector<Triplet> t = two_bodies_and_wall_triplets();
    t.emplace_back(3, 4, 0.25);
    problem.M = sparse(7, 7, t);
    REQUIRE(assembler.reduce(problem, local));
    CHECK(assembler.lu());
    CHECK_FALSE(assembler.block_diagonal());
    CHECK(local.factors.empty());
    const DenseLuReference skew = dense_lu_reference(Eigen::MatrixXd(problem.M), problem.H, problem.f, problem.w);
    CHECK(lu_scaled_difference(local.W, skew.W) <= kTolerance);
    CHECK(lu_scaled_difference(local.q, skew.q) <= kTolerance);
    const Vector r = random_vector(6, rng);
    const Vector v = assembler.velocity(problem.H, problem.f, r);
    CHECK((problem.M * v - problem.H * r - problem.f).norm() <= 1e-12 * (problem.H * r + problem.f).norm());
  }
}

TEST_CASE("W's pattern depends on the patterns only: stored zeros stay", "[delassus]") {
  std::mt19937 rng(5);
  const SparseMatrix M = two_bodies_and_wall_mass();
  const SparseMatrix H = three_contacts();
  SparseMatrix H_zero = H;  // same pattern, one contact's column set to zero
  for (SparseMatrix::InnerIterator it(H_zero, 2); it; ++it) it.valueRef() = 0.0;
  for (SparseMatrix::InnerIterator it(H_zero, 3); it; ++it) it.valueRef() = 0.0;
  const Vector f = random_vector(7, rng), w = random_vector(6, rng);
  DelassusAssembler assembler;
  REQUIRE(assembler.factorize(M));
  SparseMatrix W, W_zero;
  Vector q;
  REQUIRE(assembler.assemble(H, f, w, W, q));
  REQUIRE(assembler.assemble(H_zero, f, w, W_zero, q));
  CHECK(same_pattern(W, W_zero));
  CHECK(is_stored(W_zero, 2, 2));
  CHECK(W_zero.coeff(2, 2) == 0.0);
  CHECK(scaled_difference(W_zero.block(0, 0, 2, 2),
                          dense_reference(M, H_zero, f, w).W.block(0, 0, 2, 2)) <= kTolerance);
}

TEST_CASE("factorize rejects bad M with a one-line message", "[delassus]") {
  std::mt19937 rng(6);
  DelassusAssembler assembler;
  auto rejects = [&assembler](const SparseMatrix& M, const std::string& expected) {
    INFO("expected a message containing '" << expected << "'");
    CHECK_FALSE(assembler.factorize(M));
    INFO("message: " << assembler.message());
    CHECK(assembler.message().find(expected) != std::string::npos);
    CHECK(assembler.message().find('\n') == std::string::npos);
  };
  auto with_block = [](double a00, double a01, double a10, double a11) {
    std::vector<Triplet> t = {{0, 0, 2.0}, {1, 1, 2.0}, {2, 2, 0.5}, {5, 5, 1.0}, {6, 6, 5.0}};
    t.emplace_back(3, 3, a00);
    t.emplace_back(3, 4, a01);
    t.emplace_back(4, 3, a10);
    t.emplace_back(4, 4, a11);
    return sparse(7, 7, t);
  };
  rejects(SparseMatrix(3, 4), "not square");
  SparseMatrix nan = two_bodies_and_wall_mass();
  nan.coeffRef(4, 4) = std::numeric_limits<double>::quiet_NaN();
  rejects(nan, "non-finite");
  rejects(with_block(1.0, 2.0, 2.0, 1.0), "M block 3 (rows 3-4) is not positive definite");
  rejects(with_block(1.0, 1.0, 1.0, 1.0 + 1e-15), "M block 3 (rows 3-4) is numerically singular");
  rejects(with_block(1.0, 2.0, 0.5, 1.0), "M is numerically singular (UMFPACK LU");  // non-symmetric, det 0
  SparseMatrix negative = two_bodies_and_wall_mass();
  negative.coeffRef(6, 6) = -1.0;
  rejects(negative, "M block 4 (row 6) is not positive definite");

  rejects(tridiagonal(50, rng, 1.0, 4.0), "not positive definite");
  std::vector<Triplet> laplacian;  // singular: the constants are in its kernel
  for (int i = 0; i < 30; ++i) {
    laplacian.emplace_back(i, i, (i == 0 || i == 29) ? 1.0 : 2.0);
    if (i + 1 < 30) {
      laplacian.emplace_back(i, i + 1, -1.0);
      laplacian.emplace_back(i + 1, i, -1.0);
    }
  }
  CHECK_FALSE(assembler.factorize(sparse(30, 30, laplacian)));
  CHECK_FALSE(assembler.message().empty());
  SparseMatrix upper_indefinite = triangle(tridiagonal(50, rng, 1.0, 4.0), true);
  rejects(upper_indefinite, "not positive definite");
  rejects(upper_indefinite, "(M read as the upper triangle of a symmetric matrix (mirrored))");

  SparseMatrix W;
  Vector q;
  CHECK_FALSE(assembler.assemble(three_contacts(), Vector::Zero(7), Vector::Zero(6), W, q));
  CHECK(assembler.message().find("factoriz") != std::string::npos);
  CHECK_THROWS_AS(assembler.solve_mass(Vector::Zero(7)), std::logic_error);
}

TEST_CASE("assemble checks the sizes of H, f and w", "[delassus]") {
  DelassusAssembler assembler;
  REQUIRE(assembler.factorize(two_bodies_and_wall_mass()));
  const SparseMatrix H = three_contacts();
  SparseMatrix W;
  Vector q;
  CHECK_FALSE(assembler.assemble(SparseMatrix(6, 6), Vector::Zero(7), Vector::Zero(6), W, q));
  CHECK(assembler.message().find("H has 6 rows") != std::string::npos);
  CHECK_FALSE(assembler.assemble(H, Vector::Zero(6), Vector::Zero(6), W, q));
  CHECK(assembler.message().find("f has size 6") != std::string::npos);
  CHECK_FALSE(assembler.assemble(H, Vector::Zero(7), Vector::Zero(5), W, q));
  CHECK(assembler.message().find("w has size 5") != std::string::npos);
  CHECK_THROWS_AS(assembler.solve_mass(Vector::Zero(6)), std::invalid_argument);
  CHECK_THROWS_AS(assembler.velocity(H, Vector::Zero(7), Vector::Zero(5)), std::invalid_argument);

  GlobalProblem problem;
  problem.M = two_bodies_and_wall_mass();
  problem.H = H;
  problem.f = Vector::Zero(7);
  problem.w = Vector::Zero(6);
  problem.mu = Vector::Constant(2, 0.3);  // 2 contacts, H has 3
  LocalProblem local;
  CHECK_FALSE(assembler.reduce(problem, local));
  CHECK(assembler.message().find("H has 6 columns") != std::string::npos);

  REQUIRE(assembler.assemble(SparseMatrix(7, 0), Vector::Zero(7), Vector(), W, q));  // no contacts
  CHECK(W.rows() == 0);
  CHECK(q.size() == 0);
}

TEST_CASE("velocity: v = M^-1 (H r + f)", "[delassus]") {
  std::mt19937 rng(7);
  const SparseMatrix H = three_contacts();
  const Vector f = random_vector(7, rng), r = random_vector(6, rng);
  for (bool force_cholmod : {false, true}) {
    DelassusAssembler assembler;
    assembler.set_force_cholmod(force_cholmod);
    const SparseMatrix M = two_bodies_and_wall_mass();
    REQUIRE(assembler.factorize(M));
    const Vector expected = Eigen::MatrixXd(M).llt().solve(Eigen::MatrixXd(H) * r + f);
    CHECK((assembler.velocity(H, f, r) - expected).norm() <= kTolerance * expected.norm());
  }
}

TEST_CASE("reduce on synthetic granular packings (2D and 3D rigid bodies)", "[delassus]") {
  std::mt19937 rng(8);
  SECTION("2D disks, badly scaled inertia") {
    const GlobalProblem problem = granular_problem(6, 5, rng);
    DelassusAssembler assembler;
    LocalProblem local;
    REQUIRE(assembler.reduce(problem, local));
    CHECK(assembler.block_diagonal());
    CHECK(assembler.largest_block() == 1);
    CHECK(local.dimension == 2);
    CHECK(local.mu == problem.mu);
    CHECK(local.info.title == "granular");
    CHECK(local.info.description == "synthetic packing");
    CHECK(local.info.math_info == "none");
    const Reference reference = dense_reference(problem.M, problem.H, problem.f, problem.w);
    CHECK(scaled_difference(local.W, reference.W) <= kTolerance);
    CHECK(scaled_difference(local.q, reference, problem.w) <= kTolerance);
    CHECK((Eigen::MatrixXd(local.W) - Eigen::MatrixXd(local.W).transpose()).norm() == 0.0);

    // Block (a, b) is stored iff contacts a and b share a body.
    const std::vector<std::vector<int>> bodies = contact_bodies(problem);
    int mismatches = 0;
    for (int a = 0; a < problem.contacts(); ++a)
      for (int b = 0; b < problem.contacts(); ++b) {
        bool share = false;
        for (int i : bodies[a])
          for (int j : bodies[b]) share = share || i == j;
        for (int k = 0; k < 2; ++k)
          for (int l = 0; l < 2; ++l)
            mismatches += is_stored(local.W, 2 * a + k, 2 * b + l) != share;
      }
    CHECK(mismatches == 0);

    // A new step with the same contact set: values refilled, the pattern kept.
    GlobalProblem next = problem;
    next.f = random_vector(problem.dofs(), rng);
    for (int p = 0; p < next.H.nonZeros(); ++p) next.H.valuePtr()[p] *= 1.0 + 0.01 * std::cos(p);
    LocalProblem next_local;
    REQUIRE(assembler.reduce(next, next_local));
    CHECK(assembler.symbolic_analyses() == 1);
    CHECK(same_pattern(next_local.W, local.W));
    CHECK(scaled_difference(next_local.W, dense_reference(next.M, next.H, next.f, next.w).W) <=
          kTolerance);
  }
  SECTION("3D bodies with full rotational inertia (6 x 6: 1, 1, 1 and a 3 x 3)") {
    const int bodies = 8, contacts = 14;
    GlobalProblem problem;
    problem.dimension = 3;
    std::vector<Triplet> mass, h;
    for (int b = 0; b < bodies; ++b) {
      const double m = 1.0 + 0.1 * b;
      for (int k = 0; k < 3; ++k) mass.emplace_back(6 * b + k, 6 * b + k, m);
      const Eigen::Matrix3d R = Eigen::Matrix3d::Random();
      const Eigen::Matrix3d J = 0.01 * (R * R.transpose() + Eigen::Matrix3d::Identity());
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) mass.emplace_back(6 * b + 3 + i, 6 * b + 3 + j, J(i, j));
    }
    std::uniform_int_distribution<int> body(0, bodies - 1);
    for (int a = 0; a < contacts; ++a) {
      const int i = body(rng), j = (i + 1 + body(rng) % (bodies - 1)) % bodies;
      for (int k = 0; k < 3; ++k) {
        const Vector axis = random_vector(3, rng), lever_i = random_vector(3, rng),
                     lever_j = random_vector(3, rng);
        const Eigen::Vector3d e = Eigen::Vector3d(axis).normalized();
        const Eigen::Vector3d ti = Eigen::Vector3d(lever_i).cross(e),
                              tj = Eigen::Vector3d(lever_j).cross(e);
        for (int c = 0; c < 3; ++c) {
          h.emplace_back(6 * i + c, 3 * a + k, e[c]);
          h.emplace_back(6 * i + 3 + c, 3 * a + k, ti[c]);
          h.emplace_back(6 * j + c, 3 * a + k, -e[c]);
          h.emplace_back(6 * j + 3 + c, 3 * a + k, -tj[c]);
        }
      }
    }
    problem.M = sparse(6 * bodies, 6 * bodies, mass);
    problem.H = sparse(6 * bodies, 3 * contacts, h);
    problem.f = random_vector(6 * bodies, rng);
    problem.w = random_vector(3 * contacts, rng);
    problem.mu = Vector::Constant(contacts, 0.3);
    DelassusAssembler assembler;
    LocalProblem local;
    REQUIRE(assembler.reduce(problem, local));
    CHECK(assembler.block_diagonal());
    CHECK(assembler.largest_block() == 3);
    CHECK(local.dimension == 3);
    const Reference reference = dense_reference(problem.M, problem.H, problem.f, problem.w);
    CHECK(scaled_difference(local.W, reference.W) <= kTolerance);
    CHECK(scaled_difference(local.q, reference, problem.w) <= kTolerance);
  }
}

TEST_CASE("a moved assembler keeps its factorization", "[delassus]") {
  std::mt19937 rng(9);
  DelassusAssembler first;
  REQUIRE(first.factorize(tridiagonal(20, rng)));
  DelassusAssembler second(std::move(first));
  CHECK(second.symbolic_analyses() == 1);
  const Vector b = random_vector(20, rng);
  CHECK(second.solve_mass(b).size() == 20);
  DelassusAssembler third;
  third = std::move(second);
  CHECK_FALSE(third.block_diagonal());
  CHECK(third.solve_mass(b).allFinite());
}

// factor(): W = H^T G with G = M^-1 H (problem.hpp), for a block-diagonal M only.
TEST_CASE("factor: G equals the dense M^-1 H and H^T G equals W", "[delassus]") {
  std::mt19937 rng(11);
  const SparseMatrix M = two_bodies_and_wall_mass();
  const SparseMatrix H = three_contacts();
  const Vector f = random_vector(7, rng), w = random_vector(6, rng);
  DelassusAssembler assembler;
  REQUIRE(assembler.factorize(M));
  SparseMatrix W;
  Vector q;
  REQUIRE(assembler.assemble(H, f, w, W, q));
  nscd::DelassusFactors factors;
  REQUIRE(assembler.factor(H, factors));
  const Eigen::MatrixXd G_dense = Eigen::MatrixXd(M).llt().solve(Eigen::MatrixXd(H));
  CHECK((Eigen::MatrixXd(factors.G) - G_dense).cwiseAbs().maxCoeff() <= 1e-12 * G_dense.cwiseAbs().maxCoeff());
  CHECK((Eigen::MatrixXd(factors.H) - Eigen::MatrixXd(H)).norm() == 0.0);
  const SparseMatrix HtG = SparseMatrix(factors.H.transpose()) * factors.G;
  CHECK(scaled_difference(HtG, Eigen::MatrixXd(W)) <= kTolerance);
  // G_j stores the rows of the blocks of M that H_j touches (blocks {0}, {1}, {2},
  // {3, 4, 5}, {6}): body B's whole 3 x 3 block as soon as H_j has one of its rows.
  const int block_of[7] = {0, 1, 2, 3, 3, 3, 4};
  for (int j = 0; j < factors.G.cols(); ++j) {
    std::vector<int> expected;
    for (int row = 0; row < 7; ++row)
      for (SparseMatrix::InnerIterator it(H, j); it; ++it)
        if (block_of[it.row()] == block_of[row]) {
          expected.push_back(row);
          break;
        }
    const std::vector<int> stored(factors.G.innerIndexPtr() + factors.G.outerIndexPtr()[j],
                                  factors.G.innerIndexPtr() + factors.G.outerIndexPtr()[j + 1]);
    CHECK(stored == expected);
  }

  SECTION("reduce sets the factors of a block-diagonal M") {
    GlobalProblem problem;
    problem.M = M;
    problem.H = H;
    problem.f = f;
    problem.w = w;
    problem.mu = Vector::Constant(3, 0.5);
    LocalProblem local;
    REQUIRE(assembler.reduce(problem, local));
    REQUIRE_FALSE(local.factors.empty());
    CHECK((Eigen::MatrixXd(local.factors.G) - G_dense).cwiseAbs().maxCoeff() <= 1e-12 * G_dense.cwiseAbs().maxCoeff());
  }
  SECTION("a general sparse M (CHOLMOD) has no sparse factors: false, a message, empty factors") {
    DelassusAssembler cholmod;
    cholmod.set_force_cholmod(true);
    REQUIRE(cholmod.factorize(M));
    CHECK_FALSE(cholmod.factor(H, factors));
    CHECK(factors.empty());
    CHECK(cholmod.message().find("not block diagonal") != std::string::npos);
  }
  SECTION("wrong sizes are refused") {
    CHECK_FALSE(assembler.factor(SparseMatrix(5, 6), factors));
    CHECK(assembler.message().find("H has 5 rows, M has 7") != std::string::npos);
  }
}
