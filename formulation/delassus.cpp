// Sparse Delassus assembly, W = H^T M^-1 H and q = H^T M^-1 f + w (formulation.md §2).
//
// factorize(M), how M is read (from its values): symmetric when
// |M_ij - M_ji| <= kSymmetryTolerance sqrt(|M_ii M_jj|) for every entry; otherwise
// one triangle when every nonzero off-diagonal entry lies on one side of the
// diagonal, mirrored into a full symmetric matrix (TriangularMassReading::
// symmetric_half) or kept as given; otherwise non-symmetric.
// factorize(M), pattern part (the symbolic analysis, redone only when the pattern
// of the matrix factorised, or the method, changes):
//   - contiguous diagonal blocks: the finest partition of 0..n-1 into intervals
//     such that every stored entry (i, j) has i and j in the same interval;
//   - connected components of the graph of M (they give the pattern of W);
//   - for a symmetric M, CHOLMOD's ordering and supernodal pattern, when some block
//     is larger than kLargestDirectBlock (or CHOLMOD is forced);
//   - for a non-symmetric M, UMFPACK's column ordering and symbolic LU.
// factorize(M), values: each block's inverse M_b^-1 from a dense LLT, CHOLMOD's
// supernodal LL^T, or UMFPACK's P R M Q = L U (R: row scaling).
//
// assemble(): column j of X = M^-1 H (block by block, by panels of dense
// right-hand sides through CHOLMOD, or one LU solve per column), then
// W_ij = H_i . X_j for the stored i >= j, mirrored to W_ji so that W is exactly
// symmetric; with the LU (non-symmetric M, so W = H^T M^-1 H is too) for every
// stored i.

#include "formulation/delassus.hpp"

#include <cholmod.h>
#include <umfpack.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace nscd {
namespace {

// Blocks up to this size are inverted directly (rigid bodies: 1, 3 or 6).
constexpr int kLargestDirectBlock = 12;
// |M_ij - M_ji| <= kSymmetryTolerance * sqrt(|M_ii M_jj|): symmetric enough.
constexpr double kSymmetryTolerance = 1e-10;
// A Cholesky pivot with L_kk^2 <= kPivotLoss * M_kk lost all its digits to
// cancellation: M is numerically singular (the test is invariant under diagonal scaling).
constexpr double kPivotLoss = 1e-14;
// CHOLMOD path: dense right-hand-side panels of at most this many entries / columns.
constexpr std::size_t kPanelEntries = std::size_t{1} << 22;
constexpr int kLargestPanel = 32;

using BlockMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor,
                                  kLargestDirectBlock, kLargestDirectBlock>;

// The pattern (dimensions, column pointers, row indices) of a compressed matrix.
struct Pattern {
  Eigen::Index rows = -1;
  std::vector<int> outer;
  std::vector<int> inner;

  bool matches(const SparseMatrix& A) const {
    const int* a_outer = A.outerIndexPtr();
    const int* a_inner = A.innerIndexPtr();
    return rows == A.rows() && outer.size() == static_cast<std::size_t>(A.cols() + 1) &&
           std::equal(outer.begin(), outer.end(), a_outer) &&
           inner.size() == static_cast<std::size_t>(A.nonZeros()) &&
           std::equal(inner.begin(), inner.end(), a_inner);
  }
  void assign(const SparseMatrix& A) {
    rows = A.rows();
    outer.assign(A.outerIndexPtr(), A.outerIndexPtr() + A.cols() + 1);
    inner.assign(A.innerIndexPtr(), A.innerIndexPtr() + A.nonZeros());
  }
  void clear() {
    rows = -1;
    outer.clear();
    inner.clear();
  }
};

// How M is stored, from its values (see the top of this file).
enum class MassStorage { symmetric, upper, lower, general };

// The position of entry (row, col) is found by find_entry below.
int find_entry(const SparseMatrix& A, int row, int col);

MassStorage classify_mass(const SparseMatrix& M) {
  const int n = static_cast<int>(M.cols());
  const int* outer = M.outerIndexPtr();
  const int* inner = M.innerIndexPtr();
  const double* values = M.valuePtr();
  const Vector diagonal = M.diagonal();
  bool symmetric = true, above = false, below = false;
  for (int j = 0; j < n; ++j)
    for (int p = outer[j]; p < outer[j + 1]; ++p) {
      const int i = inner[p];
      if (i == j || values[p] == 0.0) continue;
      (i < j ? above : below) = true;
      if (!symmetric) continue;
      const int mirror = find_entry(M, j, i);
      const double transposed = mirror < 0 ? 0.0 : values[mirror];
      if (std::abs(values[p] - transposed) >
          kSymmetryTolerance * std::sqrt(std::abs(diagonal[i] * diagonal[j])))
        symmetric = false;
    }
  if (symmetric) return MassStorage::symmetric;
  if (!below) return MassStorage::upper;
  if (!above) return MassStorage::lower;
  return MassStorage::general;
}

// T + T^T - diag(T) for the triangle T of M that holds its off-diagonal entries (the
// other triangle's stored entries are zeros and are dropped). Sorted and compressed.
SparseMatrix mirrored_triangle(const SparseMatrix& M, MassStorage storage) {
  std::vector<Eigen::Triplet<double, int>> entries;
  entries.reserve(2 * static_cast<std::size_t>(M.nonZeros()));
  for (int j = 0; j < M.outerSize(); ++j)
    for (SparseMatrix::InnerIterator it(M, j); it; ++it) {
      const int i = static_cast<int>(it.row());
      const bool in_triangle = storage == MassStorage::upper ? i <= j : i >= j;
      if (!in_triangle) continue;
      entries.emplace_back(i, j, it.value());
      if (i != j) entries.emplace_back(j, i, it.value());
    }
  SparseMatrix full(M.rows(), M.cols());
  full.setFromTriplets(entries.begin(), entries.end());
  full.makeCompressed();
  return full;
}

// A compressed matrix: A itself, or a compressed copy held in `storage`.
const SparseMatrix& compressed(const SparseMatrix& A, SparseMatrix& storage) {
  if (A.isCompressed()) return A;
  storage = A;
  storage.makeCompressed();
  return storage;
}

std::string rows_text(int first, int end) {
  return end - first == 1 ? "row " + std::to_string(first)
                          : "rows " + std::to_string(first) + "-" + std::to_string(end - 1);
}

// CHOLMOD views of Eigen storage (no copy; CHOLMOD does not write through them).
cholmod_sparse cholmod_view(const SparseMatrix& A, int stype) {
  cholmod_sparse view{};
  view.nrow = static_cast<std::size_t>(A.rows());
  view.ncol = static_cast<std::size_t>(A.cols());
  view.nzmax = static_cast<std::size_t>(A.nonZeros());
  view.p = const_cast<int*>(A.outerIndexPtr());
  view.i = const_cast<int*>(A.innerIndexPtr());
  view.x = const_cast<double*>(A.valuePtr());
  view.stype = stype;
  view.itype = CHOLMOD_INT;
  view.xtype = CHOLMOD_REAL;
  view.dtype = CHOLMOD_DOUBLE;
  view.sorted = 1;
  view.packed = 1;
  return view;
}

cholmod_dense cholmod_view(const Vector& b) {
  cholmod_dense view{};
  view.nrow = static_cast<std::size_t>(b.size());
  view.ncol = 1;
  view.nzmax = view.nrow;
  view.d = view.nrow;
  view.x = const_cast<double*>(b.data());
  view.xtype = CHOLMOD_REAL;
  view.dtype = CHOLMOD_DOUBLE;
  return view;
}

// Position of entry (row, col) of a compressed matrix with sorted columns, or -1.
int find_entry(const SparseMatrix& A, int row, int col) {
  const int* first = A.innerIndexPtr() + A.outerIndexPtr()[col];
  const int* last = A.innerIndexPtr() + A.outerIndexPtr()[col + 1];
  const int* it = std::lower_bound(first, last, row);
  return (it != last && *it == row) ? static_cast<int>(it - A.innerIndexPtr()) : -1;
}

}  // namespace

struct DelassusAssembler::Impl {
  // How M is factorised: block inverses, CHOLMOD (symmetric), UMFPACK (non-symmetric).
  enum class Method { blocks, cholmod, lu };

  Impl() {
    cholmod_start(&common);
    common.print = 0;                        // failures are reported through message()
    common.supernodal = CHOLMOD_SUPERNODAL;  // always LL^T: reliable SPD test, L solves
    umfpack_di_defaults(lu_control);
    lu_control[UMFPACK_PRL] = 0;             // silent
  }
  ~Impl() {
    free_lu();
    cholmod_free_factor(&factor, &common);
    cholmod_free_dense(&solve_x, &common);
    cholmod_free_dense(&solve_y, &common);
    cholmod_free_dense(&solve_e, &common);
    cholmod_finish(&common);
  }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  bool fail(std::string text) {
    message = std::move(text);
    return false;
  }

  void free_lu() {
    if (lu_numeric) umfpack_di_free_numeric(&lu_numeric);
    if (lu_symbolic) umfpack_di_free_symbolic(&lu_symbolic);
  }

  void analyse_pattern(const SparseMatrix& M);
  bool analyse_cholmod(const SparseMatrix& M);
  bool analyse_lu(const SparseMatrix& M);
  bool factorize_blocks(const SparseMatrix& M);
  bool factorize_cholmod(const SparseMatrix& M);
  bool factorize_lu(const SparseMatrix& M);
  bool lu_solve(const double* b, double* x);
  void build_coupling_pattern(const SparseMatrix& H);
  void fill_column(const SparseMatrix& H, int j, const double* x_j, bool lower_only, double* w_values) const;
  void assemble_blocks(const SparseMatrix& H, double* w_values);
  bool assemble_cholmod(const SparseMatrix& H, double* w_values);
  bool assemble_lu(const SparseMatrix& H, double* w_values);
  void solve_mass(const Vector& b, Vector& x);

  bool force_cholmod = false;
  TriangularMassReading triangular_reading = TriangularMassReading::symmetric_half;
  std::string message;
  std::string mass_reading;
  int symbolic_analyses = 0;
  bool factorized = false;

  // Symbolic analysis of the matrix factorised (pattern only), valid for mass_pattern.
  Pattern mass_pattern;
  bool analysed_with_forced_cholmod = false;
  Method method = Method::blocks;
  bool use_blocks = false;  // method == Method::blocks
  int largest_block = 0;
  std::vector<int> block_start;   // block b is [block_start[b], block_start[b + 1])
  std::vector<int> block_of;      // block of each dof
  std::vector<int> component_of;  // connected component of each dof in the graph of M
  int components = 0;
  cholmod_common common{};
  cholmod_factor* factor = nullptr;

  // Values: M_b^-1 (column-major, block_offset[b]) or the CHOLMOD factor.
  std::vector<double> block_inverse;
  std::vector<std::size_t> block_offset;
  Vector mass_diagonal;
  cholmod_dense* solve_x = nullptr;  // cholmod_solve2 result and workspace, reused
  cholmod_dense* solve_y = nullptr;
  cholmod_dense* solve_e = nullptr;
  // UMFPACK: its objects, settings and statistics, the matrix factorised (its
  // iterative refinement reads it), the solve's workspace and one dense column.
  void* lu_symbolic = nullptr;
  void* lu_numeric = nullptr;
  double lu_control[UMFPACK_CONTROL];
  double lu_info[UMFPACK_INFO];
  SparseMatrix lu_matrix;
  std::vector<int> lu_int_work;
  std::vector<double> lu_work;
  Vector lu_column;

  // Pattern of W for coupling_h_pattern and the analysis numbered coupling_analysis.
  Pattern coupling_h_pattern;
  int coupling_analysis = -1;
  std::vector<int> w_outer;
  std::vector<int> w_inner;
  std::vector<int> w_mirror;  // w_mirror[p]: position of W_ji for the entry W_ij at p
  Vector work;                // one column of X = M^-1 H
};

// Blocks: with reach[s] the largest index coupled to s by an entry (i, j) with
// min(i, j) = s, a block closes at k when no entry starting at or before k reaches
// beyond k. Components: union-find over the entries.
void DelassusAssembler::Impl::analyse_pattern(const SparseMatrix& M) {
  const int n = static_cast<int>(M.rows());
  const int* outer = M.outerIndexPtr();
  const int* inner = M.innerIndexPtr();

  std::vector<int> reach(n);
  std::iota(reach.begin(), reach.end(), 0);
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  auto root = [&parent](int i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  for (int j = 0; j < n; ++j) {
    for (int p = outer[j]; p < outer[j + 1]; ++p) {
      const int i = inner[p];
      const int low = std::min(i, j), high = std::max(i, j);
      reach[low] = std::max(reach[low], high);
      const int ri = root(i), rj = root(j);
      if (ri != rj) parent[std::max(ri, rj)] = std::min(ri, rj);
    }
  }

  block_start.assign(1, 0);
  block_of.resize(n);
  largest_block = 0;
  for (int k = 0, end = 0; k < n; ++k) {
    end = std::max(end, reach[k]);
    block_of[k] = static_cast<int>(block_start.size()) - 1;
    if (k == end) {
      largest_block = std::max(largest_block, k + 1 - block_start.back());
      block_start.push_back(k + 1);
      end = k + 1;
    }
  }

  component_of.resize(n);
  components = 0;
  for (int i = 0; i < n; ++i) {  // roots are the smallest index of their component
    const int r = root(i);
    component_of[i] = (r == i) ? components++ : component_of[r];
  }
}

bool DelassusAssembler::Impl::analyse_cholmod(const SparseMatrix& M) {
  cholmod_free_factor(&factor, &common);
  cholmod_sparse view = cholmod_view(M, -1);
  factor = cholmod_analyze(&view, &common);
  if (factor == nullptr)
    return fail("CHOLMOD analysis of M failed (status " + std::to_string(common.status) + ")");
  return true;
}

bool DelassusAssembler::Impl::analyse_lu(const SparseMatrix& M) {
  free_lu();
  const int n = static_cast<int>(M.rows());
  const int status = umfpack_di_symbolic(n, n, M.outerIndexPtr(), M.innerIndexPtr(), M.valuePtr(),
                                         &lu_symbolic, lu_control, lu_info);
  if (status != UMFPACK_OK)
    return fail("UMFPACK analysis of M failed (status " + std::to_string(status) + ")");
  return true;
}

// Per block: dense copy, LLT (SPD test), pivot test, M_b^-1 = L^-T L^-1 (the block is
// symmetric: factorize() checked M).
bool DelassusAssembler::Impl::factorize_blocks(const SparseMatrix& M) {
  const int blocks = static_cast<int>(block_start.size()) - 1;
  const int* outer = M.outerIndexPtr();
  const int* inner = M.innerIndexPtr();
  const double* values = M.valuePtr();

  block_offset.resize(blocks + 1);
  block_offset[0] = 0;
  for (int b = 0; b < blocks; ++b) {
    const std::size_t size = block_start[b + 1] - block_start[b];
    block_offset[b + 1] = block_offset[b] + size * size;
  }
  block_inverse.resize(block_offset[blocks]);

  BlockMatrix block, identity;
  Eigen::LLT<BlockMatrix> llt;
  for (int b = 0; b < blocks; ++b) {
    const int first = block_start[b], size = block_start[b + 1] - first;
    block.setZero(size, size);
    for (int j = first; j < first + size; ++j)
      for (int p = outer[j]; p < outer[j + 1]; ++p) block(inner[p] - first, j - first) = values[p];

    auto block_fails = [&](const char* what) {
      return fail("M block " + std::to_string(b) + " (" + rows_text(first, first + size) + ") is " +
                  what);
    };
    llt.compute(block);
    if (llt.info() != Eigen::Success) return block_fails("not positive definite");
    for (int k = 0; k < size; ++k) {
      const double pivot = llt.matrixLLT()(k, k);
      if (pivot * pivot <= kPivotLoss * block(k, k)) return block_fails("numerically singular");
    }
    identity.setIdentity(size, size);
    Eigen::Map<Eigen::MatrixXd>(block_inverse.data() + block_offset[b], size, size) =
        llt.solve(identity);
  }
  return true;
}

// Supernodal LL^T = P M P^T (M is symmetric and stored in full: factorize() checked
// or mirrored it; CHOLMOD reads its lower triangle), pivot test on diag(L) against
// the matching diagonal of M.
bool DelassusAssembler::Impl::factorize_cholmod(const SparseMatrix& M) {
  mass_diagonal = M.diagonal();
  cholmod_sparse view = cholmod_view(M, -1);
  cholmod_factorize(&view, factor, &common);
  if (common.status == CHOLMOD_NOT_POSDEF || factor->minor < factor->n)
    return fail("M is not positive definite (CHOLMOD: leading minor of order " +
                std::to_string(factor->minor + 1) + " of the permuted M)");
  if (common.status < CHOLMOD_OK)
    return fail("CHOLMOD factorization of M failed (status " + std::to_string(common.status) + ")");

  // Supernode s holds columns [super[s], super[s+1]) of L, column-major with
  // leading dimension pi[s+1] - pi[s], from x[px[s]].
  const int* super = static_cast<const int*>(factor->super);
  const int* pi = static_cast<const int*>(factor->pi);
  const int* px = static_cast<const int*>(factor->px);
  const int* perm = static_cast<const int*>(factor->Perm);
  const double* lx = static_cast<const double*>(factor->x);
  for (std::size_t s = 0; s < factor->nsuper; ++s) {
    const int rows = pi[s + 1] - pi[s];
    for (int k = super[s]; k < super[s + 1]; ++k) {
      const int local = k - super[s];
      const double pivot = lx[px[s] + local + static_cast<std::size_t>(local) * rows];
      if (pivot * pivot <= kPivotLoss * mass_diagonal[perm[k]])
        return fail("M is numerically singular (CHOLMOD pivot of row " + std::to_string(perm[k]) +
                    ")");
    }
  }
  return true;
}

// P R M Q = L U by UMFPACK (threshold partial pivoting, row scaling). Singular, or
// numerically so: a zero pivot, or UMFPACK's estimate min |U_kk| / max |U_kk| of the
// reciprocal condition number at or below kPivotLoss (computed on the row-scaled M,
// so a badly scaled but regular M, e.g. rotational inertia 1e-10, passes).
bool DelassusAssembler::Impl::factorize_lu(const SparseMatrix& M) {
  if (lu_numeric) umfpack_di_free_numeric(&lu_numeric);
  lu_matrix = M;
  const int status = umfpack_di_numeric(lu_matrix.outerIndexPtr(), lu_matrix.innerIndexPtr(),
                                        lu_matrix.valuePtr(), lu_symbolic, &lu_numeric, lu_control,
                                        lu_info);
  const double rcond = lu_info[UMFPACK_RCOND];
  if (status == UMFPACK_WARNING_singular_matrix || (status == UMFPACK_OK && !(rcond > kPivotLoss))) {
    std::ostringstream text;
    text << "M is numerically singular (UMFPACK LU: reciprocal pivot ratio " << rcond << ")";
    return fail(text.str());
  }
  if (status != UMFPACK_OK)
    return fail("UMFPACK factorization of M failed (status " + std::to_string(status) + ")");
  const std::size_t n = static_cast<std::size_t>(M.rows());
  lu_int_work.resize(n);
  lu_work.resize(5 * n);  // with iterative refinement (UMFPACK_IRSTEP > 0)
  lu_column.setZero(static_cast<Eigen::Index>(n));
  return true;
}

// x = M^-1 b from the LU (with UMFPACK's iterative refinement); false on failure.
bool DelassusAssembler::Impl::lu_solve(const double* b, double* x) {
  const int status = umfpack_di_wsolve(UMFPACK_A, lu_matrix.outerIndexPtr(), lu_matrix.innerIndexPtr(),
                                       lu_matrix.valuePtr(), x, b, lu_numeric, lu_control, lu_info,
                                       lu_int_work.data(), lu_work.data());
  return status == UMFPACK_OK || status == UMFPACK_WARNING_singular_matrix;
}

// W_ij is stored iff columns i and j of H touch a common component of M. Built from
// the component lists of H's columns and the column lists of each component.
void DelassusAssembler::Impl::build_coupling_pattern(const SparseMatrix& H) {
  const int m = static_cast<int>(H.cols());
  const int* outer = H.outerIndexPtr();
  const int* inner = H.innerIndexPtr();

  std::vector<int> column_components_start(m + 1, 0);
  std::vector<int> column_components;
  std::vector<int> component_mark(components, -1);
  std::vector<int> component_columns_start(components + 1, 0);
  for (int j = 0; j < m; ++j) {
    for (int p = outer[j]; p < outer[j + 1]; ++p) {
      const int c = component_of[inner[p]];
      if (component_mark[c] == j) continue;
      component_mark[c] = j;
      column_components.push_back(c);
      ++component_columns_start[c + 1];
    }
    column_components_start[j + 1] = static_cast<int>(column_components.size());
  }
  std::partial_sum(component_columns_start.begin(), component_columns_start.end(),
                   component_columns_start.begin());
  std::vector<int> component_columns(column_components.size());
  std::vector<int> next(component_columns_start.begin(), component_columns_start.end() - 1);
  for (int j = 0; j < m; ++j)
    for (int p = column_components_start[j]; p < column_components_start[j + 1]; ++p)
      component_columns[next[column_components[p]]++] = j;

  std::vector<int> column_mark(m, -1);
  w_outer.assign(m + 1, 0);
  w_inner.clear();
  for (int j = 0; j < m; ++j) {
    for (int p = column_components_start[j]; p < column_components_start[j + 1]; ++p) {
      const int c = column_components[p];
      for (int q = component_columns_start[c]; q < component_columns_start[c + 1]; ++q) {
        const int i = component_columns[q];
        if (column_mark[i] == j) continue;
        column_mark[i] = j;
        w_inner.push_back(i);
      }
    }
    w_outer[j + 1] = static_cast<int>(w_inner.size());
    std::sort(w_inner.begin() + w_outer[j], w_inner.end());
  }

  // The pattern is symmetric: walking the columns in order meets the entries of
  // row i in the order in which column i stores them.
  w_mirror.resize(w_inner.size());
  next.assign(w_outer.begin(), w_outer.end() - 1);
  for (int j = 0; j < m; ++j)
    for (int p = w_outer[j]; p < w_outer[j + 1]; ++p) w_mirror[p] = next[w_inner[p]]++;
}

// W_ij = H_i . X_j for the stored i >= j of column j (lower_only), or for every
// stored i (X_j = M^-1 H_j, dense).
void DelassusAssembler::Impl::fill_column(const SparseMatrix& H, int j, const double* x_j,
                                          bool lower_only, double* w_values) const {
  const int* h_outer = H.outerIndexPtr();
  const int* h_inner = H.innerIndexPtr();
  const double* h_values = H.valuePtr();
  const int first =
      lower_only ? static_cast<int>(std::lower_bound(w_inner.begin() + w_outer[j],
                                                     w_inner.begin() + w_outer[j + 1], j) -
                                    w_inner.begin())
                 : w_outer[j];
  for (int p = first; p < w_outer[j + 1]; ++p) {
    const int i = w_inner[p];
    double sum = 0.0;
    for (int e = h_outer[i]; e < h_outer[i + 1]; ++e) sum += h_values[e] * x_j[h_inner[e]];
    w_values[p] = sum;
  }
}

// X_j = sum over the blocks b touched by H_j of M_b^-1 H_b,j, in the dense `work`.
void DelassusAssembler::Impl::assemble_blocks(const SparseMatrix& H, double* w_values) {
  const int m = static_cast<int>(H.cols());
  const int* outer = H.outerIndexPtr();
  const int* inner = H.innerIndexPtr();
  const double* values = H.valuePtr();
  work.setZero(H.rows());
  for (int j = 0; j < m; ++j) {
    for (int p = outer[j]; p < outer[j + 1]; ++p) {
      const int k = inner[p], b = block_of[k];
      const int first = block_start[b], size = block_start[b + 1] - first;
      const double* inverse_column =
          block_inverse.data() + block_offset[b] + static_cast<std::size_t>(k - first) * size;
      for (int r = 0; r < size; ++r) work[first + r] += inverse_column[r] * values[p];
    }
    fill_column(H, j, work.data(), true, w_values);
    for (int p = outer[j]; p < outer[j + 1]; ++p) {
      const int b = block_of[inner[p]];
      work.segment(block_start[b], block_start[b + 1] - block_start[b]).setZero();
    }
  }
}

// X = M^-1 H by panels of dense right-hand sides (CHOLMOD's sparse solve does the
// same internally, 4 columns at a time); M^-1 itself is never formed.
bool DelassusAssembler::Impl::assemble_cholmod(const SparseMatrix& H, double* w_values) {
  const int m = static_cast<int>(H.cols());
  const std::size_t n = static_cast<std::size_t>(H.rows());
  if (m == 0) return true;
  const int* outer = H.outerIndexPtr();
  const int* inner = H.innerIndexPtr();
  const double* values = H.valuePtr();
  const int panel = static_cast<int>(std::clamp<std::size_t>(
      kPanelEntries / std::max<std::size_t>(n, 1), 1, std::min(kLargestPanel, m)));

  cholmod_dense* rhs = cholmod_zeros(n, panel, CHOLMOD_REAL, &common);
  if (rhs == nullptr) return fail("CHOLMOD could not allocate a right-hand-side panel");
  double* rhs_values = static_cast<double*>(rhs->x);
  bool ok = true;
  for (int first = 0; first < m && ok; first += panel) {
    const int last = std::min(m, first + panel);
    rhs->ncol = last - first;
    for (int j = first; j < last; ++j)
      for (int p = outer[j]; p < outer[j + 1]; ++p)
        rhs_values[(j - first) * n + inner[p]] = values[p];
    ok = cholmod_solve2(CHOLMOD_A, factor, rhs, nullptr, &solve_x, nullptr, &solve_y, &solve_e,
                        &common);
    if (ok) {
      const double* x = static_cast<const double*>(solve_x->x);
      for (int j = first; j < last; ++j)
        fill_column(H, j, x + (j - first) * solve_x->d, true, w_values);
    }
    for (int j = first; j < last; ++j)
      for (int p = outer[j]; p < outer[j + 1]; ++p) rhs_values[(j - first) * n + inner[p]] = 0.0;
  }
  cholmod_free_dense(&rhs, &common);
  if (!ok) return fail("CHOLMOD solve failed (status " + std::to_string(common.status) + ")");
  return true;
}

// X_j = M^-1 H_j by one LU solve per column of H (UMFPACK solves one right-hand side
// at a time), then every stored W_ij of column j.
bool DelassusAssembler::Impl::assemble_lu(const SparseMatrix& H, double* w_values) {
  const int m = static_cast<int>(H.cols());
  const int* outer = H.outerIndexPtr();
  const int* inner = H.innerIndexPtr();
  const double* values = H.valuePtr();
  work.resize(H.rows());
  for (int j = 0; j < m; ++j) {
    for (int p = outer[j]; p < outer[j + 1]; ++p) lu_column[inner[p]] = values[p];
    const bool ok = lu_solve(lu_column.data(), work.data());
    for (int p = outer[j]; p < outer[j + 1]; ++p) lu_column[inner[p]] = 0.0;
    if (!ok) return fail("UMFPACK solve with M failed (status " + std::to_string(static_cast<int>(lu_info[UMFPACK_STATUS])) + ")");
    fill_column(H, j, work.data(), false, w_values);
  }
  return true;
}

// Block path: x_b = M_b^-1 b_b. CHOLMOD path: x = P^T L^-T L^-1 P b. LU path:
// UMFPACK's solve.
void DelassusAssembler::Impl::solve_mass(const Vector& b, Vector& x) {
  x.resize(b.size());
  if (use_blocks) {
    const int blocks = static_cast<int>(block_start.size()) - 1;
    for (int k = 0; k < blocks; ++k) {
      const int first = block_start[k], size = block_start[k + 1] - first;
      x.segment(first, size).noalias() =
          Eigen::Map<const Eigen::MatrixXd>(block_inverse.data() + block_offset[k], size, size) *
          b.segment(first, size);
    }
    return;
  }
  if (method == Method::lu) {
    if (!lu_solve(b.data(), x.data()))
      throw std::runtime_error("DelassusAssembler: UMFPACK solve failed (status " +
                               std::to_string(static_cast<int>(lu_info[UMFPACK_STATUS])) + ")");
    return;
  }
  cholmod_dense rhs = cholmod_view(b);
  if (!cholmod_solve2(CHOLMOD_A, factor, &rhs, nullptr, &solve_x, nullptr, &solve_y, &solve_e,
                      &common))
    throw std::runtime_error("DelassusAssembler: CHOLMOD solve failed (status " +
                             std::to_string(common.status) + ")");
  x = Eigen::Map<const Vector>(static_cast<const double*>(solve_x->x), b.size());
}

bool mirror_mass_triangle(const SparseMatrix& M_in, TriangularMassReading reading, SparseMatrix& mirrored) {
  if (reading != TriangularMassReading::symmetric_half || M_in.rows() != M_in.cols()) return false;
  SparseMatrix storage;
  const SparseMatrix& M = compressed(M_in, storage);
  const MassStorage layout = classify_mass(M);
  if (layout != MassStorage::upper && layout != MassStorage::lower) return false;
  mirrored = mirrored_triangle(M, layout);
  return true;
}

DelassusAssembler::DelassusAssembler() : impl_(std::make_unique<Impl>()) {}
DelassusAssembler::~DelassusAssembler() = default;
DelassusAssembler::DelassusAssembler(DelassusAssembler&&) noexcept = default;
DelassusAssembler& DelassusAssembler::operator=(DelassusAssembler&&) noexcept = default;

bool DelassusAssembler::factorize(const SparseMatrix& M_in) {
  Impl& s = *impl_;
  s.factorized = false;
  if (M_in.rows() != M_in.cols())
    return s.fail("M is " + std::to_string(M_in.rows()) + " x " + std::to_string(M_in.cols()) +
                  ", not square");
  SparseMatrix storage;
  const SparseMatrix& M = compressed(M_in, storage);
  for (int j = 0; j < M.outerSize(); ++j)
    for (SparseMatrix::InnerIterator it(M, j); it; ++it)
      if (!std::isfinite(it.value()))
        return s.fail("M has a non-finite entry at (" + std::to_string(it.row()) + ", " +
                      std::to_string(it.col()) + ")");

  // How M is read: as given, or one triangle mirrored into the symmetric M it halves.
  const MassStorage layout = classify_mass(M);
  const bool triangle = layout == MassStorage::upper || layout == MassStorage::lower;
  const char* side = layout == MassStorage::upper ? "upper" : "lower";
  const bool mirror = triangle && s.triangular_reading == TriangularMassReading::symmetric_half;
  SparseMatrix mirrored;
  if (mirror) mirrored = mirrored_triangle(M, layout);
  const SparseMatrix& A = mirror ? mirrored : M;
  const bool symmetric = layout == MassStorage::symmetric || mirror;
  std::string reading = mirror ? std::string("M read as the ") + side + " triangle of a symmetric matrix (mirrored)"
                        : triangle ? std::string("M read as given: ") + side + " triangular (non-symmetric)"
                        : symmetric ? std::string("M read as given: symmetric")
                                    : std::string("M read as given: non-symmetric");

  const bool pattern_changed = !s.mass_pattern.matches(A);
  if (pattern_changed) {
    s.mass_pattern.clear();
    s.analyse_pattern(A);
  }
  const Impl::Method method = !symmetric ? Impl::Method::lu
                              : (!s.force_cholmod && s.largest_block <= kLargestDirectBlock) ? Impl::Method::blocks
                                                                                             : Impl::Method::cholmod;
  if (pattern_changed || method != s.method || s.analysed_with_forced_cholmod != s.force_cholmod) {
    s.mass_pattern.clear();
    s.method = method;
    s.use_blocks = method == Impl::Method::blocks;
    if (method == Impl::Method::cholmod && !s.analyse_cholmod(A)) return false;
    if (method == Impl::Method::lu && !s.analyse_lu(A)) return false;
    s.mass_pattern.assign(A);
    s.analysed_with_forced_cholmod = s.force_cholmod;
    ++s.symbolic_analyses;
  }
  const bool factorized = method == Impl::Method::blocks    ? s.factorize_blocks(A)
                          : method == Impl::Method::cholmod ? s.factorize_cholmod(A)
                                                            : s.factorize_lu(A);
  if (!factorized) {
    if (triangle) s.message += " (" + reading + ")";
    return false;
  }
  switch (method) {
    case Impl::Method::blocks:
      reading += ", block diagonal (largest block " + std::to_string(s.largest_block) + "): dense LL^T per block";
      break;
    case Impl::Method::cholmod: reading += ", CHOLMOD LL^T"; break;
    case Impl::Method::lu: reading += ", UMFPACK LU"; break;
  }
  s.mass_reading = std::move(reading);
  s.factorized = true;
  s.message.clear();
  return true;
}

void DelassusAssembler::set_triangular_mass_reading(TriangularMassReading reading) {
  impl_->triangular_reading = reading;
}
const std::string& DelassusAssembler::mass_reading() const { return impl_->mass_reading; }
bool DelassusAssembler::lu() const { return impl_->factorized && impl_->method == Impl::Method::lu; }

Vector DelassusAssembler::solve_mass(const Vector& b) const {
  if (!impl_->factorized)
    throw std::logic_error("DelassusAssembler::solve_mass: no valid factorization of M");
  if (b.size() != impl_->mass_pattern.rows)
    throw std::invalid_argument("DelassusAssembler::solve_mass: b has size " +
                                std::to_string(b.size()) + ", M has " +
                                std::to_string(impl_->mass_pattern.rows) + " rows");
  Vector x;
  impl_->solve_mass(b, x);
  return x;
}

bool DelassusAssembler::assemble(const SparseMatrix& H_in, const Vector& f, const Vector& w,
                                 SparseMatrix& W, Vector& q) {
  Impl& s = *impl_;
  if (!s.factorized) return s.fail("no valid factorization of M: factorize() first");
  const Eigen::Index n = s.mass_pattern.rows;
  if (H_in.rows() != n)
    return s.fail("H has " + std::to_string(H_in.rows()) + " rows, M has " + std::to_string(n));
  if (f.size() != n)
    return s.fail("f has size " + std::to_string(f.size()) + ", M has " + std::to_string(n) +
                  " rows");
  if (w.size() != H_in.cols())
    return s.fail("w has size " + std::to_string(w.size()) + ", H has " +
                  std::to_string(H_in.cols()) + " columns");
  SparseMatrix storage;
  const SparseMatrix& H = compressed(H_in, storage);

  if (s.coupling_analysis != s.symbolic_analyses || !s.coupling_h_pattern.matches(H)) {
    s.build_coupling_pattern(H);
    s.coupling_h_pattern.assign(H);
    s.coupling_analysis = s.symbolic_analyses;
  }

  const int m = static_cast<int>(H.cols());
  W.resize(m, m);
  W.resizeNonZeros(static_cast<Eigen::Index>(s.w_inner.size()));
  std::copy(s.w_outer.begin(), s.w_outer.end(), W.outerIndexPtr());
  std::copy(s.w_inner.begin(), s.w_inner.end(), W.innerIndexPtr());
  double* w_values = W.valuePtr();
  if (s.method == Impl::Method::lu) {
    if (!s.assemble_lu(H, w_values)) return false;
  } else {
    if (s.use_blocks)
      s.assemble_blocks(H, w_values);
    else if (!s.assemble_cholmod(H, w_values))
      return false;
    for (int j = 0; j < m; ++j)
      for (int p = s.w_outer[j]; p < s.w_outer[j + 1]; ++p)
        if (s.w_inner[p] > j) w_values[s.w_mirror[p]] = w_values[p];
  }
  return assemble_free_velocity(H, f, w, q);
}

bool DelassusAssembler::assemble_free_velocity(const SparseMatrix& H, const Vector& f, const Vector& w, Vector& q) {
  Impl& s = *impl_;
  if (!s.factorized) return s.fail("no valid factorization of M: factorize() first");
  const Eigen::Index n = s.mass_pattern.rows;
  if (H.rows() != n) return s.fail("H has " + std::to_string(H.rows()) + " rows, M has " + std::to_string(n));
  if (f.size() != n)
    return s.fail("f has size " + std::to_string(f.size()) + ", M has " + std::to_string(n) + " rows");
  if (w.size() != H.cols())
    return s.fail("w has size " + std::to_string(w.size()) + ", H has " + std::to_string(H.cols()) + " columns");
  Vector minv_f;
  s.solve_mass(f, minv_f);
  q.noalias() = H.transpose() * minv_f;
  q += w;
  s.message.clear();
  return true;
}

// G_j = sum over the blocks b touched by H_j of M_b^-1 H_b,j: the rows of G_j are
// those of the blocks touched (H_j's rows are sorted and blocks are intervals, so
// each block is met once, in order).
bool DelassusAssembler::factor(const SparseMatrix& H_in, DelassusFactors& out) {
  Impl& s = *impl_;
  const auto fail = [&](const std::string& why) {
    out = DelassusFactors{};
    return s.fail(why);
  };
  if (!s.factorized) return fail("no valid factorization of M: factorize() first");
  if (!s.use_blocks) return fail("M is not block diagonal: W has no factors H^T M^-1 H with a sparse M^-1 H");
  if (H_in.rows() != s.mass_pattern.rows)
    return fail("H has " + std::to_string(H_in.rows()) + " rows, M has " + std::to_string(s.mass_pattern.rows));
  SparseMatrix storage;
  const SparseMatrix& H = compressed(H_in, storage);
  const int m = static_cast<int>(H.cols());
  const int* outer = H.outerIndexPtr();
  const int* inner = H.innerIndexPtr();
  const double* values = H.valuePtr();
  out.H = H;  // reuses out's storage when it is large enough
  if (s.largest_block <= 1) {
    // M diagonal (rigid bodies in 2D: m, m, I): G = M^-1 H has H's pattern, each entry
    // scaled by its row's 1 / M_kk; one pass, the values of the general path below.
    out.G = H;
    double* g = out.G.valuePtr();
    const int* rows = out.G.innerIndexPtr();
    const Eigen::Index nnz = out.G.nonZeros();
    for (Eigen::Index p = 0; p < nnz; ++p) g[p] = s.block_inverse[s.block_offset[s.block_of[rows[p]]]] * g[p];
    s.message.clear();
    return true;
  }
  // Pass 1: the pattern's size (the blocks each column touches); pass 2: the values,
  // into out.G's storage (kept from call to call: the engine calls this every step).
  auto for_each_block = [&](int j, auto&& visit) {
    int last_block = -1;
    for (int p = outer[j]; p < outer[j + 1]; ++p) {
      const int b = s.block_of[inner[p]];
      if (b == last_block) continue;
      last_block = b;
      visit(b, p);
    }
  };
  Eigen::Index nnz = 0;
  for (int j = 0; j < m; ++j)
    for_each_block(j, [&](int b, int) { nnz += s.block_start[b + 1] - s.block_start[b]; });
  out.G.resize(H.rows(), m);
  out.G.resizeNonZeros(nnz);
  int* g_outer = out.G.outerIndexPtr();
  int* g_inner = out.G.innerIndexPtr();
  double* g_values = out.G.valuePtr();
  int k = 0;
  g_outer[0] = 0;
  for (int j = 0; j < m; ++j) {
    for_each_block(j, [&](int b, int p) {
      const int first = s.block_start[b], size = s.block_start[b + 1] - first;
      for (int r = 0; r < size; ++r) {
        g_inner[k + r] = first + r;
        g_values[k + r] = 0.0;
      }
      // The entries of H_j in block b are p .. (while in the block).
      for (int e = p; e < outer[j + 1] && s.block_of[inner[e]] == b; ++e) {
        const double* inverse_column =
            s.block_inverse.data() + s.block_offset[b] + static_cast<std::size_t>(inner[e] - first) * size;
        for (int r = 0; r < size; ++r) g_values[k + r] += inverse_column[r] * values[e];
      }
      k += size;
    });
    g_outer[j + 1] = k;
  }
  s.message.clear();
  return true;
}

bool DelassusAssembler::reduce(const GlobalProblem& problem, LocalProblem& local) {
  if (problem.H.cols() != problem.size())
    return impl_->fail("H has " + std::to_string(problem.H.cols()) + " columns, expected " +
                       std::to_string(problem.size()) + " (dimension x contacts)");
  if (!factorize(problem.M) || !assemble(problem.H, problem.f, problem.w, local.W, local.q))
    return false;
  if (impl_->use_blocks && !factor(problem.H, local.factors)) return false;
  if (!impl_->use_blocks) local.factors = DelassusFactors{};
  local.dimension = problem.dimension;
  local.mu = problem.mu;
  local.info = problem.info;
  return true;
}

Vector DelassusAssembler::velocity(const SparseMatrix& H, const Vector& f, const Vector& r) const {
  if (H.rows() != f.size() || H.cols() != r.size())
    throw std::invalid_argument("DelassusAssembler::velocity: H is " + std::to_string(H.rows()) +
                                " x " + std::to_string(H.cols()) + ", f has size " +
                                std::to_string(f.size()) + ", r has size " +
                                std::to_string(r.size()));
  Vector generalised_impulse = H * r + f;
  return solve_mass(generalised_impulse);
}

void DelassusAssembler::set_force_cholmod(bool force) { impl_->force_cholmod = force; }
bool DelassusAssembler::block_diagonal() const { return impl_->use_blocks; }
int DelassusAssembler::largest_block() const {
  return impl_->use_blocks ? impl_->largest_block : 0;
}
int DelassusAssembler::symbolic_analyses() const { return impl_->symbolic_analyses; }
const std::string& DelassusAssembler::message() const { return impl_->message; }

}  // namespace nscd
