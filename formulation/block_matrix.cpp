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

  // Pass 1: the block pattern, row by row, from a row-major copy of W.
  Eigen::SparseMatrix<double, Eigen::RowMajor, int> Wr(W);
  Wr.makeCompressed();
  B.row_start.assign(nc + 1, 0);
  B.diagonal.assign(nc, -1);
  std::vector<int> last_seen(nc, -1);  // block column -> last block row that used it
  std::vector<int> row_columns;
  for (int a = 0; a < nc; ++a) {
    row_columns.clear();
    for (int k = 0; k < d; ++k) {
      const int row = a * d + k;
      for (int p = Wr.outerIndexPtr()[row]; p < Wr.outerIndexPtr()[row + 1]; ++p) {
        const int b = Wr.innerIndexPtr()[p] / d;
        if (last_seen[b] != a) {
          last_seen[b] = a;
          row_columns.push_back(b);
        }
      }
    }
    std::sort(row_columns.begin(), row_columns.end());
    B.row_start[a + 1] = B.row_start[a] + static_cast<int>(row_columns.size());
    B.column.insert(B.column.end(), row_columns.begin(), row_columns.end());
  }
  // Pass 2: values into their blocks.
  B.values.assign(static_cast<std::size_t>(B.column.size()) * dd, 0.0);
  for (int a = 0; a < nc; ++a) {
    const int begin = B.row_start[a], end = B.row_start[a + 1];
    for (int k = begin; k < end; ++k)
      if (B.column[k] == a) B.diagonal[a] = k;
    for (int i = 0; i < d; ++i) {
      const int row = a * d + i;
      for (int p = Wr.outerIndexPtr()[row]; p < Wr.outerIndexPtr()[row + 1]; ++p) {
        const int col = Wr.innerIndexPtr()[p];
        const int b = col / d;
        const int k = static_cast<int>(
            std::lower_bound(B.column.begin() + begin, B.column.begin() + end, b) - B.column.begin());
        B.values[static_cast<std::size_t>(k) * dd + i * d + (col - b * d)] += Wr.valuePtr()[p];
      }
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
