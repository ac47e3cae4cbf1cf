#include "formulation/block_matrix.hpp"

#include "formulation/lanes.hpp"
#include "formulation/parallel.hpp"

#include <algorithm>
#include <stdexcept>

namespace nscd {

BlockSparseMatrix BlockSparseMatrix::from_sparse(const SparseMatrix& W, int d) {
  if (d < 1 || d > 3) throw std::invalid_argument("block matrix: d must be 1, 2 or 3");
  if (W.rows() != W.cols() || W.rows() % d != 0)
    throw std::invalid_argument("block matrix: W must be square with a size multiple of d");
  BlockSparseMatrix B;
  B.dimension = d;
  B.block_rows = static_cast<int>(W.rows() / d);
  const int nc = B.block_rows;
  const int dd = d * d;

  // From W's columns (CSC) without a row-major copy: (1) the block pattern per block
  // column (the block rows its d columns touch, sorted), (2) its transpose by counting,
  // which lists each block row's columns in increasing order, (3) the values, each entry
  // into its block through the slot of its block row in the current block column.
  const int* outer = W.outerIndexPtr();
  const int* inner = W.innerIndexPtr();
  const double* value = W.valuePtr();
  const bool compressed = W.isCompressed();
  const int* inner_end = compressed ? nullptr : W.innerNonZeroPtr();
  auto column_end = [&](int c) { return compressed ? outer[c + 1] : outer[c] + inner_end[c]; };
  std::vector<int> column_start(nc + 1, 0), column_rows;  // block column b: block rows, sorted
  std::vector<int> last_seen(nc, -1);                     // block row -> last block column that used it
  for (int b = 0; b < nc; ++b) {
    const std::size_t first = column_rows.size();
    for (int j = 0; j < d; ++j)
      for (int p = outer[b * d + j]; p < column_end(b * d + j); ++p) {
        const int a = inner[p] / d;
        if (last_seen[a] != b) {
          last_seen[a] = b;
          column_rows.push_back(a);
        }
      }
    std::sort(column_rows.begin() + static_cast<std::ptrdiff_t>(first), column_rows.end());
    column_start[b + 1] = static_cast<int>(column_rows.size());
  }
  const std::size_t nnzb = column_rows.size();
  B.row_start.assign(nc + 1, 0);
  B.diagonal.assign(nc, -1);
  for (const int a : column_rows) ++B.row_start[a + 1];
  for (int a = 0; a < nc; ++a) B.row_start[a + 1] += B.row_start[a];
  B.column.resize(nnzb);
  std::vector<int> next(B.row_start.begin(), B.row_start.end() - 1);  // next free block of each row
  std::vector<int> block_of(nnzb);                                     // column-list entry -> block k
  for (int b = 0; b < nc; ++b)
    for (int e = column_start[b]; e < column_start[b + 1]; ++e) {
      const int a = column_rows[e], k = next[a]++;
      B.column[k] = b;
      block_of[e] = k;
      if (a == b) B.diagonal[a] = k;
    }
  B.values.assign(nnzb * dd, 0.0);
  std::vector<int> slot(nc, -1);  // block row -> its block in the current block column
  for (int b = 0; b < nc; ++b) {
    for (int e = column_start[b]; e < column_start[b + 1]; ++e) slot[column_rows[e]] = block_of[e];
    for (int j = 0; j < d; ++j)
      for (int p = outer[b * d + j]; p < column_end(b * d + j); ++p) {
        const int i = inner[p], a = i / d;
        B.values[static_cast<std::size_t>(slot[a]) * dd + (i - a * d) * d + j] += value[p];
      }
  }
  return B;
}

namespace {

// y = W x for a block size D known at compile time. Each entry of y is one sum over its
// row's blocks in order, acc_i += W_ij x_j for j = 0 .. D-1 within a block, in 2D as in
// 1D and 3D: the bits do not depend on D's code path or the thread count (the test
// "block matrix product gives the block-by-block sum's bits").
template <int D>
void multiply_rows(const BlockSparseMatrix& W, const double* x, double* y, int threads) {
  const double* values = W.values.data();
  const int* column = W.column.data();
  const int* row_start = W.row_start.data();
  const int n = W.block_rows;
#pragma omp parallel for schedule(static, 256) num_threads(threads) if (threads > 1 && n > 1024)
  for (int a = 0; a < n; ++a) {
    if constexpr (D == 2) {
      // The two rows in two lanes (SSE2, GCC vector types): the block's columns as
      // (W_00, W_10) and (W_01, W_11), each lane's sum the scalar one. With no runtime
      // d loop, consecutive rows overlap in the core: 2-2.7 times faster per block row
      // than a loop over a runtime d (docs/results/engine.md, "W's product with the
      // block size known").
      Lanes acc = {0.0, 0.0};
      for (int k = row_start[a]; k < row_start[a + 1]; ++k) {
        const double* blk = values + static_cast<std::size_t>(k) * 4;
        const Lanes top = load_lanes(blk), bottom = load_lanes(blk + 2);
        const double* xb = x + 2 * column[k];
        acc += __builtin_shuffle(top, bottom, LaneMask{0, 2}) * xb[0];
        acc += __builtin_shuffle(top, bottom, LaneMask{1, 3}) * xb[1];
      }
      store_lanes(y + 2 * a, acc);
    } else {
      double acc[D] = {};
      for (int k = row_start[a]; k < row_start[a + 1]; ++k) {
        const double* blk = values + static_cast<std::size_t>(k) * D * D;
        const double* xb = x + column[k] * D;
        for (int i = 0; i < D; ++i)
          for (int j = 0; j < D; ++j) acc[i] += blk[i * D + j] * xb[j];
      }
      for (int i = 0; i < D; ++i) y[a * D + i] = acc[i];
    }
  }
}

}  // namespace

void BlockSparseMatrix::multiply(const double* x, double* y, int threads) const {
  threads = thread_count(threads);
  switch (dimension) {
    case 1: multiply_rows<1>(*this, x, y, threads); return;
    case 2: multiply_rows<2>(*this, x, y, threads); return;
    case 3: multiply_rows<3>(*this, x, y, threads); return;
    default: throw std::invalid_argument("block matrix: d must be 1, 2 or 3");
  }
}

std::size_t BlockSparseMatrix::bytes() const {
  return values.size() * sizeof(double) + column.size() * sizeof(int) + row_start.size() * sizeof(int);
}

}  // namespace nscd
