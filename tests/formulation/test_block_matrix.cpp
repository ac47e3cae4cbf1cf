// Block CSR storage of W against the sparse matrix it came from.
#include <catch2/catch.hpp>

#include "formulation/block_matrix.hpp"

#include <cmath>
#include <cstring>
#include <random>

using namespace nscd;

TEST_CASE("block matrix reproduces W x and finds the diagonal blocks", "[block]") {
  const bool compressed = GENERATE(true, false);  // W as stored, or with free room in its columns
  for (int d : {1, 2, 3}) {
    const int nc = 40;
    std::mt19937_64 rng(7 + d);
    std::uniform_real_distribution<double> U(-1.0, 1.0);
    std::uniform_int_distribution<int> C(0, nc - 1);
    std::vector<Eigen::Triplet<double>> t;
    for (int a = 0; a < nc; ++a) {
      if (a == 5) continue;  // a block row without its diagonal block
      for (int i = 0; i < d; ++i)
        for (int j = 0; j < d; ++j) t.emplace_back(a * d + i, a * d + j, U(rng));
    }
    for (int k = 0; k < 200; ++k) t.emplace_back(C(rng) * d + k % d, C(rng) * d + (k / 3) % d, U(rng));
    SparseMatrix W(d * nc, d * nc);
    W.setFromTriplets(t.begin(), t.end());
    if (!compressed) {
      W.reserve(Eigen::VectorXi::Constant(d * nc, 2));  // room left in every column
      W.coeffRef(0, d * nc - 1) += 0.5;                 // and an entry inserted in one
      REQUIRE(!W.isCompressed());
    }
    const BlockSparseMatrix B = BlockSparseMatrix::from_sparse(W, d);
    REQUIRE(B.block_rows == nc);
    Vector x = Vector::Random(d * nc), y(d * nc);
    B.multiply(x.data(), y.data());
    const Vector expected = W * x;
    CHECK((y - expected).norm() <= 1e-13 * expected.norm());
    for (int a = 0; a < nc; ++a)  // each block row's columns in increasing order
      for (int k = B.row_start[a] + 1; k < B.row_start[a + 1]; ++k) REQUIRE(B.column[k - 1] < B.column[k]);
    for (int a = 0; a < nc; ++a) {
      if (a == 5) continue;
      REQUIRE(B.diagonal[a] >= 0);
      const double* blk = B.values.data() + B.diagonal[a] * d * d;
      for (int i = 0; i < d; ++i)
        for (int j = 0; j < d; ++j) CHECK(blk[i * d + j] == W.coeff(a * d + i, a * d + j));
    }
  }
}

TEST_CASE("block matrix product gives the block-by-block sum's bits", "[block]") {
  // multiply() specialises d = 1, 2, 3 (2D in two lanes); the reference here is each
  // entry's sum over the row's blocks in order, acc_i += W_ij x_j for j = 0 .. d-1 within
  // a block: the order the specialisations keep, so the bits must be equal. Rows of
  // 0 to 30 blocks, with a row without any block, over 1 and 2 threads.
  for (int d : {1, 2, 3}) {
    const int nc = 1500;  // more than the 1024 rows from which the product is threaded
    std::mt19937_64 rng(19 + d);
    std::uniform_real_distribution<double> U(-1.0, 1.0);
    std::uniform_int_distribution<int> C(0, nc - 1), length(0, 30);
    std::vector<Eigen::Triplet<double>> t;
    for (int a = 0; a < nc; ++a) {
      if (a == 7) continue;  // an empty block row
      const int blocks = length(rng);
      for (int k = 0; k < blocks; ++k) {
        const int c = C(rng);
        for (int i = 0; i < d; ++i)
          for (int j = 0; j < d; ++j) t.emplace_back(a * d + i, c * d + j, U(rng));
      }
    }
    SparseMatrix W(d * nc, d * nc);
    W.setFromTriplets(t.begin(), t.end());
    const BlockSparseMatrix B = BlockSparseMatrix::from_sparse(W, d);
    Vector x(d * nc);
    for (int i = 0; i < x.size(); ++i) x[i] = U(rng) * std::pow(10.0, (i % 9) - 4);  // magnitudes 1e-4 to 1e4
    Vector expected(d * nc);
    for (int a = 0; a < nc; ++a)
      for (int i = 0; i < d; ++i) {
        double acc = 0.0;
        for (int k = B.row_start[a]; k < B.row_start[a + 1]; ++k)
          for (int j = 0; j < d; ++j) acc += B.values[static_cast<std::size_t>(k) * d * d + i * d + j] * x[B.column[k] * d + j];
        expected[a * d + i] = acc;
      }
    for (int threads : {1, 2}) {
      Vector y = Vector::Constant(d * nc, 1.0);
      B.multiply(x.data(), y.data(), threads);
      INFO("d = " << d << ", threads = " << threads);
      CHECK(std::memcmp(y.data(), expected.data(), sizeof(double) * y.size()) == 0);
    }
  }
}
