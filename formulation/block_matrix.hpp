#pragma once
// W stored as d x d blocks, block row by block row (block CSR). One block per pair
// of contacts that share a body (formulation.md §2); each block is contiguous and
// row-major, so a Gauss-Seidel update of contact a streams row a once.

#include "formulation/problem.hpp"

#include <vector>

#pragma GCC visibility push(default)  // the public API (built with -fvisibility=hidden)
namespace nscd {

struct BlockSparseMatrix {
  int dimension = 2;              // d: block size
  int block_rows = 0;             // nc: number of block rows (and columns)
  std::vector<int> row_start;     // nc + 1: blocks of row a are [row_start[a], row_start[a+1])
  std::vector<int> column;        // nnzb: block column index of each block, sorted within a row
  std::vector<double> values;     // nnzb * d * d: block k is values[k*d*d ...], row-major
  std::vector<int> diagonal;      // nc: index k of block (a, a), or -1 when it is absent

  // Groups the entries of a square (d nc) x (d nc) sparse matrix into d x d blocks.
  static BlockSparseMatrix from_sparse(const SparseMatrix& W, int d);

  int blocks() const { return static_cast<int>(column.size()); }
  // y = W x (x, y of length d * nc; y must not alias x), block rows split over
  // `threads` threads (0 = all cores): each entry of y is one thread's sum, the same
  // bits for any thread count.
  void multiply(const double* x, double* y, int threads = 1) const;
  // Bytes of W read by one pass over all blocks (values, columns, row starts).
  std::size_t bytes() const;
};

}  // namespace nscd
#pragma GCC visibility pop
