#include "formulation/block_matrix.hpp"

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

void BlockSparseMatrix::multiply(const double* x, double* y, int threads) const {
  const int d = dimension, dd = d * d;
  threads = thread_count(threads);
#pragma omp parallel for schedule(static, 256) num_threads(threads) if (threads > 1 && block_rows > 1024)
  for (int a = 0; a < block_rows; ++a) {
    double acc[3] = {0.0, 0.0, 0.0};
    for (int k = row_start[a]; k < row_start[a + 1]; ++k) {
      const double* blk = values.data() + static_cast<std::size_t>(k) * dd;
      const double* xb = x + column[k] * d;
      for (int i = 0; i < d; ++i)
        for (int j = 0; j < d; ++j) acc[i] += blk[i * d + j] * xb[j];
    }
    for (int i = 0; i < d; ++i) y[a * d + i] = acc[i];
  }
}

std::size_t BlockSparseMatrix::bytes() const {
  return values.size() * sizeof(double) + column.size() * sizeof(int) + row_start.size() * sizeof(int);
}

}  // namespace nscd
