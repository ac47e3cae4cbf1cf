// nsgs: projected / nonlinear Gauss-Seidel over contacts (Jean & Moreau 1992;
// Jourdan, Alart & Jean 1998). One iteration = one sweep over the contacts (a
// symmetric iteration = a forward and a backward sweep). For contact a:
//
//   b_a = q_a + sum_{c != a} W_ac r_c        (local free velocity, others frozen)
//   r_a <- (1 - omega) r_a + omega * local_solve(W_aa, b_a, mu_a)
//
// with the exact local solves of contact_local_solve.hpp, or (nsgs.step_rule other
// than exact) with projected steps of length rho_a fixed per contact from W_aa
// (contact_step_lengths, contact_projected_steps). b_a comes either from W read as
// d x d blocks row by row (formulation/block_matrix.hpp: one pass over W per sweep),
// or, when the problem carries the factors W = H^T G (nsgs.use_factors), from the
// generalised velocities v = G r: b_a = H_a^T v + q_a - W_aa r_a, then v += G_a dr_a
// (the body-velocity form of LMGC90 and Chrono; one pass over H and G per sweep), on
// per-contact records of H (and G, or M's inverse diagonal) when every contact has at
// most two rigid bodies' DOFs (Packed, nsgs.pack_factors), else on the CSC factors.
// With nsgs.pair_correlation (2D), two contacts with nearly parallel normal rows of W are
// updated as one block by the exact 2-contact solve (ContactPairs, contact_pair_solve_2d).
// The error of formulation.md §4 is evaluated every `check_every` sweeps with a
// separate u = W r + q, and (nsgs.predict_check) after a sweep whose cheap estimate
// kappa * ||(W_aa dr_a)_a|| / scale predicts the tolerance is reached: after an exact
// local update the error of contact a comes from its neighbours' later changes, of the
// size of the velocity changes W_aa dr_a; kappa calibrates the estimate against the
// last evaluation (made after the first sweep, whenever the estimate has fallen a
// decade since, and after 25 % more sweeps). The best iterate is kept and returned.
//
// Threads (SolverOptions::threads): the coloured sweep (SweepOrder::coloured, Colouring
// below) updates the contacts of one colour in parallel, a multi-colour Gauss-Seidel as
// in LMGC90's OpenMP NLGS; u = W r + q of the evaluations and the error are computed in
// parallel too. The other orders sweep on one thread. Results never depend on the thread
// count: updates inside a colour are independent, and every sum is made of fixed blocks.

#include "formulation/block_matrix.hpp"
#include "formulation/error.hpp"
#include "formulation/lanes.hpp"
#include "formulation/parallel.hpp"
#include "solvers/contact_local_solve.hpp"
#include "solvers/monitor.hpp"
#include "solvers/solver.hpp"

#include <algorithm>
#include <cstring>
#include <cstdint>
#include <memory>
#include <numeric>
#include <random>
#include <sstream>
#include <type_traits>

namespace nscd {

namespace {

class NsgsSolver final : public Solver {
 public:
  std::string name() const override { return "nsgs"; }

 protected:
  Vector iterate(const LocalProblem& problem, const SolverOptions& options, const Vector& warm_start,
                 SolveMonitor& monitor, SolverReport& report) override;
};

// W as block rows (formulation/block_matrix.hpp): the update of contact a reads row a.
template <int D>
struct BlockRows {
  BlockSparseMatrix W;

  // W_aa, row-major d x d, or nullptr when the block is absent.
  const double* diagonal_block(int a) const {
    const int k = W.diagonal[a];
    return k < 0 ? nullptr : W.values.data() + static_cast<std::size_t>(k) * D * D;
  }
  // b = q_a + sum_{c != a} W_ac r_c.
  void local_free_velocity(int a, const double* q, const double* r, double* b) const {
    if constexpr (D == 2) {
      local_free_velocity_2d(a, q, r, b);
      return;
    }
    // One partial sum per entry of the block (d^2 independent chains, one addition per
    // block each, instead of d chains of d additions per block), added per row at the end.
    constexpr int DD = D * D;
    double sum[DD] = {};
    const int diag = W.diagonal[a];
    for (int k = W.row_start[a]; k < W.row_start[a + 1]; ++k) {
      if (k == diag) continue;
      const double* blk = W.values.data() + static_cast<std::size_t>(k) * DD;
      const double* rc = r + W.column[k] * D;
      for (int i = 0; i < D; ++i)
        for (int j = 0; j < D; ++j) sum[i * D + j] += blk[i * D + j] * rc[j];
    }
    for (int i = 0; i < D; ++i) {
      double row = 0.0;
      for (int j = 0; j < D; ++j) row += sum[i * D + j];
      b[i] = q[a * D + i] + row;
    }
  }
  // The same sum in 2D, in two lanes: W_ac's row i times r_c is one product of two lanes,
  // kept in four partial sums (rows 0 and 1, even and odd blocks) added at the end. The
  // additions then chain over half the row's blocks instead of twice its blocks (one
  // scalar sum per row, two products per block), and the diagonal block is skipped by
  // splitting the row around it instead of a test per block.
  [[gnu::always_inline]] void local_free_velocity_2d(int a, const double* q, const double* r, double* b) const {
    const double* values = W.values.data();
    const int* column = W.column.data();
    const Lanes zero = {0.0, 0.0};
    Lanes even0 = zero, even1 = zero, odd0 = zero, odd1 = zero;
    auto add = [&](int begin, int end) {
      int k = begin;
      for (; k + 1 < end; k += 2) {
        const double* e = values + static_cast<std::size_t>(k) * 4;
        const Lanes re = load_lanes(r + 2 * column[k]), ro = load_lanes(r + 2 * column[k + 1]);
        even0 += load_lanes(e) * re;
        even1 += load_lanes(e + 2) * re;
        odd0 += load_lanes(e + 4) * ro;
        odd1 += load_lanes(e + 6) * ro;
      }
      if (k < end) {
        const double* e = values + static_cast<std::size_t>(k) * 4;
        const Lanes re = load_lanes(r + 2 * column[k]);
        even0 += load_lanes(e) * re;
        even1 += load_lanes(e + 2) * re;
      }
    };
    const int diag = W.diagonal[a], start = W.row_start[a], end = W.row_start[a + 1];
    if (diag < 0) {
      add(start, end);
    } else {
      add(start, diag);
      add(diag + 1, end);
    }
    const Lanes row0 = even0 + odd0, row1 = even1 + odd1;
    b[0] = q[2 * a] + (row0[0] + row0[1]);
    b[1] = q[2 * a + 1] + (row1[0] + row1[1]);
  }
  void impulse_changed(int, const double*) {}
  void restart(const double*) {}
  // Software prefetch of row a's blocks and column indices, a few updates ahead.
  void prefetch(int a) const {
    const char* begin = reinterpret_cast<const char*>(W.values.data() + static_cast<std::size_t>(W.row_start[a]) * D * D);
    const char* end = reinterpret_cast<const char*>(W.values.data() + static_cast<std::size_t>(W.row_start[a + 1]) * D * D);
    for (const char* p = begin; p < end; p += 64) __builtin_prefetch(p);
    __builtin_prefetch(W.column.data() + W.row_start[a]);
  }
  Vector* velocity() { return nullptr; }  // no state besides r
  // u = W r + q, block rows over `threads` threads (the same bits for any count).
  void velocities(const double* r, const Vector& q, Vector& u, int threads) {
    W.multiply(r, u.data(), threads);
    u += q;
  }
};

// v = G r, from scratch (v may be longer than G's rows: the rest is set to 0).
void factor_velocity(const SparseMatrix& G, const double* r, Vector& v) {
  v.setZero();
  const int* go = G.outerIndexPtr();
  const int* gi = G.innerIndexPtr();
  const double* gv = G.valuePtr();
  for (int c = 0; c < G.cols(); ++c)
    if (r[c] != 0.0)
      for (int p = go[c]; p < go[c + 1]; ++p) v[gi[p]] += gv[p] * r[c];
}

// W = H^T G (problem.factors, formulation/problem.hpp) through the generalised
// velocities v = G r, kept current: u_a = H_a^T v + q_a, so
// b_a = u_a - W_aa r_a, and a change dr_a of r_a moves v by G_a dr_a. The same
// iterates as BlockRows to round-off; v is recomputed from r at every evaluation.
template <int D>
struct Factored {
  const SparseMatrix& H;
  const SparseMatrix& G;
  std::vector<double> diagonal;  // nc * d * d: W_aa = H_a^T G_a, row-major
  std::vector<char> has_diagonal;  // nc: H_a has an entry (else W_aa is absent, as in W's pattern)
  Vector v;                      // ndof: G r

  Factored(const DelassusFactors& factors, int nc) : H(factors.H), G(factors.G) {
    const int* ho = H.outerIndexPtr();
    const int* hi = H.innerIndexPtr();
    const double* hv = H.valuePtr();
    const int* go = G.outerIndexPtr();
    const int* gi = G.innerIndexPtr();
    const double* gv = G.valuePtr();
    diagonal.assign(static_cast<std::size_t>(nc) * D * D, 0.0);
    has_diagonal.assign(nc, 0);
    std::vector<double> column(H.rows(), 0.0);
    for (int a = 0; a < nc; ++a) {
      has_diagonal[a] = ho[D * a + D] > ho[D * a];
      for (int j = 0; j < D; ++j) {
        const int cj = D * a + j;
        for (int p = go[cj]; p < go[cj + 1]; ++p) column[gi[p]] += gv[p];
        for (int i = 0; i < D; ++i) {
          const int ci = D * a + i;
          double sum = 0.0;
          for (int p = ho[ci]; p < ho[ci + 1]; ++p) sum += hv[p] * column[hi[p]];
          diagonal[static_cast<std::size_t>(a) * D * D + i * D + j] = sum;
        }
        for (int p = go[cj]; p < go[cj + 1]; ++p) column[gi[p]] = 0.0;
      }
    }
    v.setZero(H.rows());
  }

  const double* diagonal_block(int a) const {
    return has_diagonal[a] ? diagonal.data() + static_cast<std::size_t>(a) * D * D : nullptr;
  }
  void local_free_velocity(int a, const double* q, const double* r, double* b) const {
    const int* ho = H.outerIndexPtr();
    const int* hi = H.innerIndexPtr();
    const double* hv = H.valuePtr();
    const double* A = diagonal.data() + static_cast<std::size_t>(a) * D * D;
    for (int i = 0; i < D; ++i) {
      const int c = D * a + i;
      double u = q[c];
      for (int p = ho[c]; p < ho[c + 1]; ++p) u += hv[p] * v[hi[p]];
      for (int j = 0; j < D; ++j) u -= A[i * D + j] * r[D * a + j];
      b[i] = u;
    }
  }
  void impulse_changed(int a, const double* dr) {
    const int* go = G.outerIndexPtr();
    const int* gi = G.innerIndexPtr();
    const double* gv = G.valuePtr();
    for (int i = 0; i < D; ++i) {
      if (dr[i] == 0.0) continue;
      const int c = D * a + i;
      for (int p = go[c]; p < go[c + 1]; ++p) v[gi[p]] += gv[p] * dr[i];
    }
  }
  void prefetch(int) const {}
  Vector* velocity() { return &v; }
  // v = G r from scratch.
  void restart(const double* r) { factor_velocity(G, r, v); }
  // u = H^T v + q with v = G r recomputed (no drift from the sweeps' updates).
  void velocities(const double* r, const Vector& q, Vector& u, int) {
    restart(r);
    u.noalias() = H.transpose() * v;
    u += q;
  }
};

// The factors packed per contact (the hot loop's layout, MuJoCo / Box2D style): each
// contact touches at most K generalised velocities (2D rigid bodies: two bodies x 3
// DOFs), so its columns of H are stored as one contiguous record of K DOF indices and
// a D x K block, zero-padded. Padding points at the record's first DOF with zero
// entries (a record without DOF at a scratch slot v[ndof] that stays 0): no branch and
// no index per entry in the sweep. When M is diagonal (rigid bodies in 2D: m, m, I per
// body), G = M^-1 H is not stored: its entries are minv[dof] * H's, with minv read off
// the factors (and checked on every entry); else G's columns are a second D x K block
// per contact. Same arithmetic as Factored
// (b_a = H_a^T v + q_a - W_aa r_a, v += G_a dr_a) on (4 + 8 D) K bytes per contact
// ((4 + 16 D) K with G), one stream, instead of two CSC streams with an index per entry.
template <int D, int K>
struct PackedFactors {
  struct Record {
    int dof[K];      // generalised velocity indices (padding: dof[0] with zero entries)
    double h[D][K];  // H_a^T: h[i][k] = H(dof[k], D a + i)
  };
  std::vector<Record> records;     // nc
  std::vector<double> g;           // nc * D * K: G_a^T like h (only when !diagonal_mass; else empty)
  Vector inverse_mass;             // ndof + 1: G = diag(inverse_mass) H (when diagonal_mass; last: 0)
  std::vector<double> diagonal;    // nc * d * d: W_aa = H_a^T G_a, row-major
  std::vector<char> has_diagonal;  // nc: H_a has an entry
  bool ok = true;                  // every contact has at most K DOFs
  int most_dofs = 0;               // the most DOFs of one contact (when ok)
  bool diagonal_mass = true;       // G = diag(inverse_mass) H on every entry (relative 1e-12)

  // Packed on the guess that M is diagonal (G not stored); where it is not, packed again
  // with G's blocks kept.
  PackedFactors(const DelassusFactors& factors, int nc) {
    pack(factors, nc, false);
    if (ok && !diagonal_mass) pack(factors, nc, true);
  }

 private:
  void pack(const DelassusFactors& factors, int nc, bool keep_g) {
    ok = true;
    most_dofs = 0;
    diagonal_mass = true;
    if (keep_g) g.assign(static_cast<std::size_t>(nc) * D * K, 0.0);
    const SparseMatrix& H = factors.H;
    const SparseMatrix& G = factors.G;
    const int ndof = static_cast<int>(H.rows());
    const int* ho = H.outerIndexPtr();
    const int* hi = H.innerIndexPtr();
    const double* hv = H.valuePtr();
    const int* go = G.outerIndexPtr();
    const int* gi = G.innerIndexPtr();
    const double* gv = G.valuePtr();
    records.resize(nc);
    diagonal.resize(static_cast<std::size_t>(nc) * D * D);
    has_diagonal.resize(nc);
    inverse_mass.setZero(ndof + 1);
    std::vector<char> mass_known(ndof, 0);
    // The slot of `dof` in a record of `count` distinct DOFs, added if new; -1 when full.
    auto slot_of = [](Record& rec, int& count, int dof) {
      int k = 0;
      while (k < count && rec.dof[k] != dof) ++k;
      if (k < count) return k;
      if (count == K) return -1;
      rec.dof[count] = dof;
      return count++;
    };
    // Contact a's G_a^T, like h, into out (D x K); false where G touches a DOF beyond K.
    auto gather_g = [&](int a, int& count, double* out) {
      for (int i = 0; i < D * K; ++i) out[i] = 0.0;
      for (int i = 0; i < D; ++i)
        for (int p = go[D * a + i]; p < go[D * a + i + 1]; ++p) {
          const int k = slot_of(records[a], count, gi[p]);
          if (k < 0) return false;
          out[i * K + k] += gv[p];
        }
      return true;
    };
    double ga_local[D * K];
    for (int a = 0; a < nc && ok; ++a) {
      Record& rec = records[a];
      int count = 0;
      for (int k = 0; k < K; ++k) rec.dof[k] = ndof;
      for (int i = 0; i < D; ++i)
        for (int k = 0; k < K; ++k) rec.h[i][k] = 0.0;
      for (int i = 0; i < D && ok; ++i)
        for (int p = ho[D * a + i]; p < ho[D * a + i + 1] && ok; ++p) {
          const int k = slot_of(rec, count, hi[p]);
          if (k < 0) ok = false;
          else rec.h[i][k] += hv[p];
        }
      double* ga = keep_g ? g.data() + static_cast<std::size_t>(a) * D * K : ga_local;
      if (!ok || !gather_g(a, count, ga)) {
        ok = false;
        break;
      }
      has_diagonal[a] = ho[D * a + D] > ho[D * a];
      most_dofs = std::max(most_dofs, count);
      // Padding reads and adds 0 to the record's first DOF: a padded slot pointing at a
      // slot shared by every record would chain all updates through one memory word.
      if (count > 0)
        for (int k = count; k < K; ++k) rec.dof[k] = rec.dof[0];
      for (int i = 0; i < D; ++i)
        for (int j = 0; j < D; ++j) {
          double sum = 0.0;
          for (int k = 0; k < K; ++k) sum += rec.h[i][k] * ga[j * K + k];
          diagonal[static_cast<std::size_t>(a) * D * D + i * D + j] = sum;
        }
      // Diagonal mass: one ratio g / h per DOF, the same on every entry.
      for (int k = 0; k < count && diagonal_mass; ++k) {
        const int dof = rec.dof[k];
        for (int i = 0; i < D && diagonal_mass; ++i) {
          const double h = rec.h[i][k], gk = ga[i * K + k];
          if (h == 0.0) {
            diagonal_mass = gk == 0.0;
            continue;
          }
          if (!mass_known[dof]) {
            inverse_mass[dof] = gk / h;
            mass_known[dof] = 1;
          }
          diagonal_mass = std::abs(gk - inverse_mass[dof] * h) <= 1e-12 * std::abs(gk);
        }
      }
      if (!diagonal_mass && !keep_g) return;  // packed again with G kept
    }
  }
};

template <int D, int K, bool kDiagonalMass>
struct Packed {
  using Data = PackedFactors<D, K>;
  const Data& data;
  Vector v;  // ndof + 1: G r, then the scratch slot (always 0)

  explicit Packed(const Data& packed) : data(packed) { v.setZero(packed.inverse_mass.size()); }

  const double* diagonal_block(int a) const {
    return data.has_diagonal[a] ? data.diagonal.data() + static_cast<std::size_t>(a) * D * D : nullptr;
  }
  // x . y over N entries as a pairwise sum (a depth of log2 N additions, not N).
  template <int N>
  static double pairwise_dot(const double* x, const double* y) {
    if constexpr (N == 1)
      return x[0] * y[0];
    else
      return pairwise_dot<N / 2>(x, y) + pairwise_dot<N - N / 2>(x + N / 2, y + N / 2);
  }
  // b_a = q_a - W_aa r_a + H_a^T v. The sweep is a chain through v (one update's v is the
  // next one's input), so the terms without v come first (they wait for nothing) and
  // H_a^T v is a pairwise sum: a product and log2 K additions on the chain instead of K.
  // Inline, so that b stays in registers (GCC left it out of line: a call per update).
  [[gnu::always_inline]] void local_free_velocity(int a, const double* q, const double* r, double* b) const {
    const auto& rec = data.records[a];
    const double* A = data.diagonal.data() + static_cast<std::size_t>(a) * D * D;
    double base[D];
    for (int i = 0; i < D; ++i) {
      double u = q[D * a + i];
      for (int j = 0; j < D; ++j) u -= A[i * D + j] * r[D * a + j];
      base[i] = u;
    }
    double vk[K];
    for (int k = 0; k < K; ++k) vk[k] = v[rec.dof[k]];
    for (int i = 0; i < D; ++i) b[i] = base[i] + pairwise_dot<K>(rec.h[i], vk);
  }
  // v += G_a dr_a; with a diagonal M, G's entries minv h are formed off the chain (they do
  // not depend on dr).
  void impulse_changed(int a, const double* dr) {
    const auto& rec = data.records[a];
    if constexpr (kDiagonalMass) {
      for (int k = 0; k < K; ++k) {
        const double m = data.inverse_mass[rec.dof[k]];
        double dv = 0.0;
        for (int i = 0; i < D; ++i) dv += (m * rec.h[i][k]) * dr[i];
        v[rec.dof[k]] += dv;
      }
    } else {
      const double* ga = data.g.data() + static_cast<std::size_t>(a) * D * K;
      for (int k = 0; k < K; ++k) {
        double dv = 0.0;
        for (int i = 0; i < D; ++i) dv += ga[i * K + k] * dr[i];
        v[rec.dof[k]] += dv;
      }
    }
  }
  // Software prefetch of contact a's record and W_aa, a few updates ahead.
  void prefetch(int a) const {
    __builtin_prefetch(&data.records[a]);
    __builtin_prefetch(reinterpret_cast<const char*>(&data.records[a]) + 64);
    __builtin_prefetch(data.diagonal.data() + static_cast<std::size_t>(a) * D * D);
  }
  Vector* velocity() { return &v; }
  // v = G r from scratch, on the records (contacts with r_a = 0 add nothing; padding
  // and the scratch slot get 0).
  void restart(const double* r) {
    v.setZero();
    const int nc = static_cast<int>(data.records.size());
    for (int a = 0; a < nc; ++a) {
      bool zero = true;
      for (int i = 0; i < D; ++i) zero = zero && r[D * a + i] == 0.0;
      if (!zero) impulse_changed(a, r + D * a);
    }
  }
  // u = H^T v + q with v = G r recomputed (no drift from the sweeps' updates); the
  // scatter v = G r on one thread, u contact by contact over `threads` threads.
  void velocities(const double* r, const Vector& q, Vector& u, int threads) {
    restart(r);
    const int nc = static_cast<int>(data.records.size());
#pragma omp parallel for schedule(static, 512) num_threads(threads) if (threads > 1 && nc > 2048)
    for (int a = 0; a < nc; ++a) {
      const auto& rec = data.records[a];
      double vk[K];
      for (int k = 0; k < K; ++k) vk[k] = v[rec.dof[k]];
      for (int i = 0; i < D; ++i) {
        double acc = q[D * a + i];
        for (int k = 0; k < K; ++k) acc += rec.h[i][k] * vk[k];
        u[D * a + i] = acc;
      }
    }
  }
};

// The parallel sweeps (SweepOrder::coloured and SweepOrder::domains) as groups of
// blocks: the groups one after the other (Gauss-Seidel between groups), the blocks of
// a group at the same time, each block's contacts one after the other in its order.
// Two contacts conflict when their updates touch a common unknown: a DOF of v = G r
// through their columns of H and G, or, sweeping on W, an impulse r_c through a block
// W_ac or W_ca. No two blocks of a group hold conflicting contacts, so a group's blocks
// are independent and the sweep equals the sequential sweep in the order `order`, for
// any thread count. Each block has its own partial sum of ||W_aa dr_a||^2, and those
// are added in block order.
//   coloured: contacts coloured greedily in contact order (the smallest colour none of
//     their conflicting contacts has; at most 64 colours); a colour is a group, cut into
//     blocks of kBlock contacts (LMGC90's multi-colour NLGS).
//   domains:  the contacts cut into nsgs.domains ranges of consecutive contacts (in the
//     engine, bodies in deposition order: horizontal slabs of the packing); the first
//     group holds one block per domain, its contacts that conflict with no contact of
//     another domain, swept forward as in the sequential sweep (block Gauss-Seidel, as in
//     LMGC90's and Chrono's domain sweeps); then the separators, the contacts that
//     conflict with contacts of one neighbouring domain only (one block per pair of
//     neighbouring domains, swept forward: the even pairs as one group, the odd pairs as
//     the next, a nested dissection of the slabs); the few others coloured as above.
// Contacts at a hub (a DOF of more than kHubContacts contacts, a free wall; a row of W
// with more blocks), contacts without DOFs and contacts left without a colour form the
// last group, one block, swept one after the other.
struct Colouring {
  static constexpr int kBlock = 256;
  static constexpr int kHubContacts = 32;
  std::vector<int> order;        // every contact once, group by group, block by block
  std::vector<int> block_begin;  // blocks + 1: block b is order[block_begin[b] .. block_begin[b + 1])
  std::vector<int> group_start;  // groups + 1: group g is blocks [group_start[g], group_start[g + 1])
  std::vector<double> partial;   // blocks: the blocks' sums of ||W_aa dr_a||^2

  int groups() const { return static_cast<int>(group_start.size()) - 1; }
  int blocks() const { return group_start.back(); }

  // Conflicts of the contacts: contacts a, c conflict when they share an entry of
  // `resources` (DOFs), or, when `neighbours` is set, when c is listed for a or a for c.
  struct Conflicts {
    std::vector<int> start, items;  // nc + 1, and the resources (or neighbours) of each contact
    bool neighbours = false;
    int resources = 0;              // DOFs (resource mode)
  };

  static Conflicts dofs_of(const DelassusFactors& factors, int d, int nc) {
    Conflicts c;
    c.resources = static_cast<int>(factors.H.rows());
    c.start.assign(nc + 1, 0);
    for (int a = 0; a < nc; ++a) {
      for (const SparseMatrix* m : {&factors.H, &factors.G})
        for (int i = 0; i < d; ++i)
          for (SparseMatrix::InnerIterator it(*m, d * a + i); it; ++it) {
            const int dof = static_cast<int>(it.row());
            if (std::find(c.items.begin() + c.start[a], c.items.end(), dof) == c.items.end()) c.items.push_back(dof);
          }
      c.start[a + 1] = static_cast<int>(c.items.size());
    }
    return c;
  }

  static Conflicts blocks_of(const BlockSparseMatrix& W) {
    Conflicts c;
    c.neighbours = true;
    const int nc = W.block_rows;
    c.start.assign(nc + 1, 0);
    for (int a = 0; a < nc; ++a) {
      for (int k = W.row_start[a]; k < W.row_start[a + 1]; ++k)
        if (W.column[k] != a) c.items.push_back(W.column[k]);
      c.start[a + 1] = static_cast<int>(c.items.size());
    }
    return c;
  }

  // Hubs: a contact without DOFs, at a DOF of more than kHubContacts contacts, or (W)
  // with more than kHubContacts neighbours.
  static std::vector<char> hubs(const Conflicts& c) {
    const int nc = static_cast<int>(c.start.size()) - 1;
    std::vector<char> hub(nc, 0);
    std::vector<int> contacts_at(c.neighbours ? 0 : c.resources, 0);
    if (!c.neighbours)
      for (const int dof : c.items) ++contacts_at[dof];
    for (int a = 0; a < nc; ++a) {
      const int count = c.start[a + 1] - c.start[a];
      hub[a] = c.neighbours ? count > kHubContacts : count == 0;
      if (!c.neighbours)
        for (int k = c.start[a]; k < c.start[a + 1]; ++k) hub[a] = hub[a] || contacts_at[c.items[k]] > kHubContacts;
    }
    return hub;
  }

  // Greedy colours (0 .. 63) of the contacts with take[a], in contact order; -1 for the
  // others and for those left without a colour.
  static std::vector<int> greedy(const Conflicts& c, const std::vector<char>& take) {
    const int nc = static_cast<int>(c.start.size()) - 1;
    std::vector<int> colour(nc, -1);
    std::vector<std::uint64_t> used(c.neighbours ? nc : c.resources, 0);  // colours at a DOF / blocked for a contact
    for (int a = 0; a < nc; ++a) {
      if (!take[a]) continue;
      std::uint64_t forbidden = c.neighbours ? used[a] : 0;
      for (int k = c.start[a]; k < c.start[a + 1]; ++k) {
        const int item = c.items[k];
        if (!c.neighbours)
          forbidden |= used[item];
        else if (colour[item] >= 0)
          forbidden |= std::uint64_t{1} << colour[item];
      }
      if (forbidden == ~std::uint64_t{0}) continue;
      colour[a] = __builtin_ctzll(~forbidden);
      for (int k = c.start[a]; k < c.start[a + 1]; ++k) used[c.items[k]] |= std::uint64_t{1} << colour[a];
    }
    return colour;
  }

  void add_block(const std::vector<int>& contacts, int begin, int end) {
    order.insert(order.end(), contacts.begin() + begin, contacts.begin() + end);
    block_begin.push_back(static_cast<int>(order.size()));
  }
  void end_group() { group_start.push_back(static_cast<int>(block_begin.size()) - 1); }

  // The colour groups of `colour` (blocks of kBlock), then the rest of `left` (contacts
  // with colour -1) as the last group.
  void add_colours(const std::vector<int>& colour, const std::vector<int>& left) {
    std::vector<int> members[64], sequential;
    for (const int a : left) (colour[a] < 0 ? sequential : members[colour[a]]).push_back(a);
    for (const auto& m : members) {
      if (m.empty()) continue;
      const int count = static_cast<int>(m.size());
      for (int begin = 0; begin < count; begin += kBlock) add_block(m, begin, std::min(count, begin + kBlock));
      end_group();
    }
    if (!sequential.empty()) {
      add_block(sequential, 0, static_cast<int>(sequential.size()));
      end_group();
    }
  }

  void start() {
    order.clear();
    block_begin.assign(1, 0);
    group_start.assign(1, 0);
  }
  void finish() { partial.assign(static_cast<std::size_t>(blocks()), 0.0); }

  static Colouring coloured(const Conflicts& c) {
    const int nc = static_cast<int>(c.start.size()) - 1;
    const std::vector<char> hub = hubs(c);
    std::vector<char> take(nc);
    std::vector<int> all(nc);
    for (int a = 0; a < nc; ++a) {
      take[a] = !hub[a];
      all[a] = a;
    }
    Colouring out;
    out.start();
    out.add_colours(greedy(c, take), all);
    out.finish();
    return out;
  }

  static Colouring domains(const Conflicts& c, int domains) {
    const int nc = static_cast<int>(c.start.size()) - 1;
    const std::vector<char> hub = hubs(c);
    const auto domain_of = [&](int a) { return static_cast<int>(static_cast<long long>(a) * domains / nc); };
    // span_lo[a] .. span_hi[a]: the domains of the contacts that a conflicts with (a's own
    // included): through a shared DOF, or (W) as a neighbour listed either way.
    std::vector<int> span_lo(nc), span_hi(nc);
    for (int a = 0; a < nc; ++a) span_lo[a] = span_hi[a] = domain_of(a);
    if (c.neighbours) {
      for (int a = 0; a < nc; ++a)
        for (int k = c.start[a]; k < c.start[a + 1]; ++k) {
          const int n = c.items[k], da = domain_of(a), dn = domain_of(n);
          span_lo[a] = std::min(span_lo[a], dn);
          span_hi[a] = std::max(span_hi[a], dn);
          span_lo[n] = std::min(span_lo[n], da);
          span_hi[n] = std::max(span_hi[n], da);
        }
    } else {
      std::vector<int> lowest(c.resources, domains), highest(c.resources, -1);
      for (int a = 0; a < nc; ++a)
        for (int k = c.start[a]; k < c.start[a + 1]; ++k) {
          lowest[c.items[k]] = std::min(lowest[c.items[k]], domain_of(a));
          highest[c.items[k]] = std::max(highest[c.items[k]], domain_of(a));
        }
      for (int a = 0; a < nc; ++a)
        for (int k = c.start[a]; k < c.start[a + 1]; ++k) {
          span_lo[a] = std::min(span_lo[a], lowest[c.items[k]]);
          span_hi[a] = std::max(span_hi[a], highest[c.items[k]]);
        }
    }
    // Interior (span one domain), a separator between domains s and s + 1 (span exactly
    // those two), or the rest. Two contacts whose spans are disjoint do not conflict (a
    // conflict puts each one's domain into the other's span), so the domains' interiors
    // are independent of one another, and so are the separators s = 0, 2, 4, ... (their
    // spans are disjoint), and the separators s = 1, 3, 5, ...
    std::vector<int> inner, rest;
    std::vector<std::vector<int>> separator(static_cast<std::size_t>(std::max(domains - 1, 0)));
    for (int a = 0; a < nc; ++a) {
      if (hub[a])
        rest.push_back(a);
      else if (span_lo[a] == span_hi[a])
        inner.push_back(a);
      else if (span_hi[a] == span_lo[a] + 1)
        separator[span_lo[a]].push_back(a);
      else
        rest.push_back(a);
    }
    Colouring out;
    out.start();
    // One block per domain: its interior contacts (consecutive in `inner`), swept forward.
    int begin = 0;
    for (int k = 0; k < domains; ++k) {
      int end = begin;
      while (end < static_cast<int>(inner.size()) && domain_of(inner[end]) == k) ++end;
      out.add_block(inner, begin, end);
      begin = end;
    }
    out.end_group();
    // The even separators, then the odd ones: one block each, swept forward.
    for (int parity = 0; parity < 2; ++parity) {
      bool any = false;
      for (int s = parity; s < domains - 1; s += 2)
        if (!separator[s].empty()) {
          out.add_block(separator[s], 0, static_cast<int>(separator[s].size()));
          any = true;
        }
      if (any) out.end_group();
    }
    // The rest (contacts reaching over three or more domains, and hubs): coloured among
    // themselves; the hubs and those left without a colour, one after the other.
    std::vector<char> take(nc, 0);
    for (const int a : rest) take[a] = !hub[a];
    out.add_colours(greedy(c, take), rest);
    out.finish();
    return out;
  }
};

// Near-coincident contact pairs (nsgs.pair_correlation, 2D): contacts a < c whose normal
// rows of W are nearly parallel, rho_ac = W_ac,NN / sqrt(W_aa,NN W_cc,NN) above the
// threshold (on the factors W_ac = H_a^T G_c: with G = M^-1 H, rho_ac is the cosine
// between the normal columns of M^-1/2 H; W_ac,NN and W_ca,NN are averaged, which changes
// nothing for a symmetric W). Gauss-Seidel between two such contacts, both active,
// converges like rho_ac^2 per sweep, so the pair is updated jointly and exactly (contact_pair_solve_2d)
// at the visit of a, and c's own visit does nothing. Found once per solve, before the
// sweeps: candidates are the contacts that share a block of W (or a DOF of H, G),
// accepted greedily from the strongest correlation down (ties in contact order), each
// contact in at most one pair.
struct ContactPair {
  int a = 0, c = 0;  // a < c
  double W[16];      // W_pp = [[W_aa, W_ac], [W_ca, W_cc]], row-major (components N_a, T_a, N_c, T_c)
};

struct ContactPairs {
  std::vector<ContactPair> pairs;
  std::vector<int> role;  // nc: -1 alone, -2 the second contact of a pair, k >= 0 the first of pairs[k]

  struct Candidate {
    double correlation;
    int a, c;
    double ac[4], ca[4];  // W_ac, W_ca (2 x 2, row-major)
  };

  // Greedy choice among the candidates: strongest first, ties in contact order. W_aa and
  // W_cc are those the sweep uses (op.diagonal_block).
  template <class Op>
  static ContactPairs choose(std::vector<Candidate> candidates, const Op& op, int nc) {
    std::sort(candidates.begin(), candidates.end(), [](const Candidate& x, const Candidate& y) {
      if (x.correlation != y.correlation) return x.correlation > y.correlation;
      return x.a != y.a ? x.a < y.a : x.c < y.c;
    });
    ContactPairs out;
    out.role.assign(nc, -1);
    for (const Candidate& k : candidates) {
      if (out.role[k.a] != -1 || out.role[k.c] != -1) continue;
      const double* A = op.diagonal_block(k.a);
      const double* C = op.diagonal_block(k.c);
      ContactPair p;
      p.a = k.a;
      p.c = k.c;
      for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2; ++j) {
          p.W[i * 4 + j] = A[i * 2 + j];
          p.W[i * 4 + 2 + j] = k.ac[i * 2 + j];
          p.W[(2 + i) * 4 + j] = k.ca[i * 2 + j];
          p.W[(2 + i) * 4 + 2 + j] = C[i * 2 + j];
        }
      out.role[k.a] = static_cast<int>(out.pairs.size());
      out.role[k.c] = -2;
      out.pairs.push_back(p);
    }
    return out;
  }

  // From W's 2 x 2 blocks (BlockRows).
  template <class Op>
  static ContactPairs of_blocks(const BlockSparseMatrix& W, const Op& op, double threshold) {
    const int nc = W.block_rows;
    std::vector<Candidate> candidates;
    auto nn = [&](int a) {
      const double* A = op.diagonal_block(a);
      return A ? A[0] : 0.0;
    };
    for (int a = 0; a < nc; ++a) {
      const double daa = nn(a);
      if (!(daa > 0.0)) continue;
      for (int k = W.row_start[a]; k < W.row_start[a + 1]; ++k) {
        const int c = W.column[k];
        if (c <= a) continue;
        const double dcc = nn(c);
        if (!(dcc > 0.0)) continue;
        int back = -1;  // the block W_ca
        for (int j = W.row_start[c]; j < W.row_start[c + 1]; ++j)
          if (W.column[j] == a) back = j;
        Candidate cand{};
        cand.a = a;
        cand.c = c;
        for (int i = 0; i < 4; ++i) {
          cand.ac[i] = W.values[static_cast<std::size_t>(k) * 4 + i];
          cand.ca[i] = back < 0 ? 0.0 : W.values[static_cast<std::size_t>(back) * 4 + i];
        }
        cand.correlation = 0.5 * (cand.ac[0] + cand.ca[0]) / std::sqrt(daa * dcc);
        if (cand.correlation > threshold) candidates.push_back(cand);
      }
    }
    return choose(std::move(candidates), op, nc);
  }

  // From the factors W = H^T G: the contacts sharing a DOF of H or G; W_ac = H_a^T G_c
  // by dot products of the CSC columns through a dense scatter of contact a's columns.
  template <class Op>
  static ContactPairs of_factors(const DelassusFactors& factors, const Op& op, int nc, double threshold) {
    const SparseMatrix& H = factors.H;
    const SparseMatrix& G = factors.G;
    const int ndof = static_cast<int>(H.rows());
    // The contacts at each DOF (CSR), each contact listed once per DOF.
    std::vector<int> start(ndof + 1, 0), last(ndof, -1);
    auto each_dof = [&](int a, auto visit) {
      for (const SparseMatrix* m : {&H, &G})
        for (int i = 0; i < 2; ++i)
          for (SparseMatrix::InnerIterator it(*m, 2 * a + i); it; ++it) {
            const int dof = static_cast<int>(it.row());
            if (last[dof] == a) continue;
            last[dof] = a;
            visit(dof);
          }
    };
    for (int a = 0; a < nc; ++a) each_dof(a, [&](int dof) { ++start[dof + 1]; });
    for (int d = 0; d < ndof; ++d) start[d + 1] += start[d];
    std::vector<int> at(start.back()), fill(start.begin(), start.end() - 1);
    std::fill(last.begin(), last.end(), -1);
    for (int a = 0; a < nc; ++a) each_dof(a, [&](int dof) { at[fill[dof]++] = a; });
    // Dense scatters of contact a's columns of H and G (normal, tangential).
    std::vector<double> h[2], g[2];
    for (int i = 0; i < 2; ++i) {
      h[i].assign(ndof, 0.0);
      g[i].assign(ndof, 0.0);
    }
    auto dot = [](const SparseMatrix& m, int column, const std::vector<double>& dense) {
      double sum = 0.0;
      for (SparseMatrix::InnerIterator it(m, column); it; ++it) sum += it.value() * dense[it.row()];
      return sum;
    };
    auto scatter = [&](int a) {
      for (int i = 0; i < 2; ++i) {
        for (SparseMatrix::InnerIterator it(H, 2 * a + i); it; ++it) h[i][it.row()] += it.value();
        for (SparseMatrix::InnerIterator it(G, 2 * a + i); it; ++it) g[i][it.row()] += it.value();
      }
    };
    std::vector<int> seen(nc, -1);
    std::vector<Candidate> candidates;
    std::fill(last.begin(), last.end(), -1);
    for (int a = 0; a < nc; ++a) {
      const double* A = op.diagonal_block(a);
      if (!(A && A[0] > 0.0)) continue;
      scatter(a);
      each_dof(a, [&](int dof) {
        for (int k = start[dof]; k < start[dof + 1]; ++k) {
          const int c = at[k];
          if (c <= a || seen[c] == a) continue;
          seen[c] = a;
          const double* C = op.diagonal_block(c);
          if (!(C && C[0] > 0.0)) continue;
          // W_ac,NN = H_aN . G_cN and W_ca,NN = H_cN . G_aN.
          const double correlation = 0.5 * (dot(G, 2 * c, h[0]) + dot(H, 2 * c, g[0])) / std::sqrt(A[0] * C[0]);
          if (!(correlation > threshold)) continue;
          Candidate cand{};
          cand.a = a;
          cand.c = c;
          cand.correlation = correlation;
          for (int i = 0; i < 2; ++i)
            for (int j = 0; j < 2; ++j) {
              cand.ac[i * 2 + j] = dot(G, 2 * c + j, h[i]);  // H_a,i . G_c,j
              cand.ca[i * 2 + j] = dot(H, 2 * c + i, g[j]);  // H_c,i . G_a,j
            }
          candidates.push_back(cand);
        }
      });
      // Clear the scatter.
      for (int i = 0; i < 2; ++i) {
        for (SparseMatrix::InnerIterator it(H, 2 * a + i); it; ++it) h[i][it.row()] = 0.0;
        for (SparseMatrix::InnerIterator it(G, 2 * a + i); it; ++it) g[i][it.row()] = 0.0;
      }
    }
    return choose(std::move(candidates), op, nc);
  }
};

// Scratch and state of one solve, as flat arrays; Op is BlockRows, Factored or Packed.
template <int D, class Op>
struct NsgsWork {
  Op& op;
  const double* q;   // d*nc
  const double* mu;  // nc
  double omega;
  int local_iterations;
  NsgsStepRule step_rule;
  int projection_steps;
  const double* rho;             // d*nc: per-contact diagonal steps (step rules other than exact)
  const LocalSolve2dFactors* local2d;  // nc: the 2D exact local solve's A-only parts (D = 2, exact)
  int skip_after;                // see SolverOptions::Nsgs
  int revisit_every;
  std::vector<int>& zero_updates;  // nc: consecutive updates that left r_a = 0
  double change_sq = 0.0;          // this sweep's sum of ||W_aa (r_a new - r_a old)||^2
  // nsgs.pair_correlation (2D): ContactPairs' role per contact and its pairs; null when off.
  const int* pair_role = nullptr;
  const ContactPair* pairs = nullptr;

  // One update of contact a, counting the consecutive updates that left its impulse
  // zero (LMGC90's skipping: the sweep skips it after skip_after of them, except in
  // every revisit_every-th sweep). ||W_aa dr_a||^2 is added to `change` (change_sq,
  // or a block's partial sum in the coloured sweep). Touches only contact a's entries
  // of r and zero_updates and (through op) its DOFs of v: contacts of one colour may
  // be updated at the same time. Forced inline, as update() below: GCC kept both out
  // of line, a call per contact update in the sweep.
  [[gnu::always_inline]] void update_counting(int a, double* r, double& change) {
    if constexpr (D == 2) {
      if (pair_role != nullptr && pair_role[a] != -1) {
        // The first contact of a pair updates both (its skip counter counts the updates
        // that left both zero); the second one's visit does nothing.
        if (pair_role[a] >= 0) {
          const ContactPair& p = pairs[pair_role[a]];
          update_pair(p, r, change);
          const bool zero = r[2 * p.a] == 0.0 && r[2 * p.a + 1] == 0.0 && r[2 * p.c] == 0.0 && r[2 * p.c + 1] == 0.0;
          zero_updates[a] = zero ? zero_updates[a] + 1 : 0;
        }
        return;
      }
    }
    update(a, r, change);
    bool zero = true;
    for (int i = 0; i < D; ++i) zero = zero && r[a * D + i] == 0.0;
    zero_updates[a] = zero ? zero_updates[a] + 1 : 0;
  }

  // The joint update of a pair (2D): b_p = (b_a - W_ac r_c, b_c - W_ca r_a), the local
  // free velocities without the partner's current contribution, then the exact
  // 2-contact solve (contact_pair_solve_2d), relaxed and projected per contact as in
  // update(). When no combination of states is valid, the two point updates instead.
  void update_pair(const ContactPair& p, double* r, double& change) {
    double b[4];
    op.local_free_velocity(p.a, q, r, b);
    op.local_free_velocity(p.c, q, r, b + 2);
    double* ra = r + 2 * p.a;
    double* rc = r + 2 * p.c;
    const double current[4] = {ra[0], ra[1], rc[0], rc[1]};
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j) {
        b[i] -= p.W[i * 4 + 2 + j] * current[2 + j];
        b[2 + i] -= p.W[(2 + i) * 4 + j] * current[j];
      }
    double rnew[4];
    if (!contact_pair_solve_2d(p.W, b, mu[p.a], mu[p.c], current, rnew)) {
      update(p.a, r, change);
      update(p.c, r, change);
      return;
    }
    if (omega != 1.0) {
      for (int i = 0; i < 4; ++i) rnew[i] = (1.0 - omega) * current[i] + omega * rnew[i];
      friction_cone_projection<2>(rnew, mu[p.a]);  // keep each impulse in its cone after relaxation
      friction_cone_projection<2>(rnew + 2, mu[p.c]);
    }
    double dr[4];
    for (int i = 0; i < 4; ++i) dr[i] = rnew[i] - current[i];
    ra[0] = rnew[0];
    ra[1] = rnew[1];
    rc[0] = rnew[2];
    rc[1] = rnew[3];
    op.impulse_changed(p.a, dr);
    op.impulse_changed(p.c, dr + 2);
    for (int i = 0; i < 4; ++i) {
      double du = 0.0;
      for (int j = 0; j < 4; ++j) du += p.W[i * 4 + j] * dr[j];
      change += du * du;
    }
  }

  // One contact update (the formula in the file comment).
  [[gnu::always_inline]] void update(int a, double* r, double& change) {
    double b[D];
    op.local_free_velocity(a, q, r, b);
    const double* A = op.diagonal_block(a);
    double* ra = r + a * D;
    double rnew[D];
    for (int i = 0; i < D; ++i) rnew[i] = ra[i];
    if (A == nullptr) {
      // No diagonal block: W_aa = 0, u_a = b_a does not depend on r_a.
      // r_a = 0 is a solution when b_N >= 0; otherwise nothing can be done locally.
      for (int i = 0; i < D; ++i) rnew[i] = 0.0;
    } else {
      if (step_rule != NsgsStepRule::exact)
        contact_projected_steps<D>(A, b, mu[a], rho + a * D, projection_steps, rnew);
      else if constexpr (D == 1)
        rnew[0] = (b[0] >= 0.0 || !(A[0] > 0.0)) ? 0.0 : -b[0] / A[0];  // projected GS on the LCP
      else if constexpr (D == 2)
        contact_local_solve_2d(local2d[a], A, b, mu[a], rnew);
      else
        contact_local_solve_3d(A, b, mu[a], rnew, local_iterations);
    }
    double dr[D];
    if (omega == 1.0) {
      for (int i = 0; i < D; ++i) {
        dr[i] = rnew[i] - ra[i];
        ra[i] = rnew[i];
      }
    } else {
      double rold[D];
      for (int i = 0; i < D; ++i) {
        rold[i] = ra[i];
        ra[i] = (1.0 - omega) * ra[i] + omega * rnew[i];
      }
      friction_cone_projection<D>(ra, mu[a]);  // keep r_a in K after relaxation
      for (int i = 0; i < D; ++i) dr[i] = ra[i] - rold[i];
    }
    op.impulse_changed(a, dr);
    if (A != nullptr)
      for (int i = 0; i < D; ++i) {
        double du = 0.0;
        for (int j = 0; j < D; ++j) du += A[i * D + j] * dr[j];
        change += du * du;
      }
  }
};

// Anderson acceleration (type II; Walker & Ni 2011, SIAM J. Numer. Anal. 49(4)) of the
// sweep map S (one sweep: r -> S(r)), on the residual f = D (S(r) - r), D = diag(W)
// (velocity units, so that contacts of different compliance weigh alike):
//   gamma = argmin ||f_k - dF gamma||_2 ,   r_{k+1} = P_K(S(r_k) - dG gamma)
// dF, dG: the last m differences of f and of S(r); P_K: per-contact projection on the
// friction cone (formulation.md §3) keeps the iterate admissible. The memory is cleared
// when ||f|| grows more than `growth` times from one sweep to the next (the active set
// changed: the differences no longer describe the map). With Factored, v = G r is mixed
// with the same gamma (it is linear in r) and corrected by G_a dr_a where the projection
// moved r_a: no pass over G.
template <int D>
struct Anderson {
  static constexpr double kMixedNormGrowth = 2.0;
  int memory;
  double growth;
  Vector weight;                 // d*nc: diag(W)
  Eigen::MatrixXd dF, dG;        // d*nc x memory: a ring of difference columns (slots)
  Eigen::MatrixXd dV;            // ndof x memory: the differences of v = G S(r) (Factored only)
  Eigen::MatrixXd gram;          // memory x memory: dF_i . dF_j, kept column by column
  Vector f_prev, g_prev, v_prev; // the last sweep's f, S(r) and v
  Vector rhs, gamma;             // memory: dF^T f and the mixing coefficients
  Eigen::LDLT<Eigen::MatrixXd> ldlt;
  int count = 0, head = 0;       // live columns (slots 0 .. count-1 once full: all); next slot
  bool has_prev = false;
  double f_prev_norm = 0.0;

  // All storage is sized here: a step allocates nothing (except a new LDLT size after
  // the memory was cleared, at most `memory` times per clearing).
  Anderson(int m, double grow, Vector w, Eigen::Index ndof)
      : memory(m), growth(grow), weight(std::move(w)) {
    const Eigen::Index n = weight.size();
    dF.resize(n, m);
    dG.resize(n, m);
    dV.resize(ndof, m);
    gram.setZero(m, m);
    f_prev.setZero(n);
    g_prev.setZero(n);
    v_prev.setZero(ndof);
    rhs.resize(m);
    gamma.resize(m);
  }

  struct Sums {
    double* dot_new;  // dF_new . dF_others[k]
    double* rhs_old;  // dF_others[k] . f
    double& f_sq;     // ||f||^2
    double& output_sq;  // ||S(r)||^2
    double& new_sq;   // ||dF_new||^2
    double& new_f;    // dF_new . f
  };
  // The passes' sums in two lanes (Lanes above): each sum is kept as two partial sums
  // (even and odd entries) added at the end, so the loops vectorise without -ffast-math.

  // f = weight (S(r) - r_before), the new difference columns dF_new = f - f_prev and
  // dG_new = S(r) - g_prev, the sums, then f_prev = f and g_prev = S(r).
  template <int O>
  void first_pass(const Vector& r_before, const Vector& r, const int* others, Sums& out) {
    const Eigen::Index n = r.size();
    const double* w = weight.data();
    const double* rb = r_before.data();
    const double* x = r.data();
    double* fp = f_prev.data();
    double* gp = g_prev.data();
    double* df = dF.col(head).data();
    double* dg = dG.col(head).data();
    const double* old[O > 0 ? O : 1];
    for (int k = 0; k < O; ++k) old[k] = dF.col(others[k]).data();
    const Lanes zero = {0.0, 0.0};
    Lanes dn[O > 0 ? O : 1], ro[O > 0 ? O : 1];
    for (int k = 0; k < O; ++k) dn[k] = ro[k] = zero;
    Lanes fs = zero, os = zero, ns = zero, nf = zero;
    Eigen::Index i = 0;
    for (; i + 2 <= n; i += 2) {
      const Lanes xi = load_lanes(x + i);
      const Lanes fi = load_lanes(w + i) * (xi - load_lanes(rb + i));
      const Lanes dfi = fi - load_lanes(fp + i);
      fs += fi * fi;
      os += xi * xi;
      ns += dfi * dfi;
      nf += dfi * fi;
      for (int k = 0; k < O; ++k) {
        const Lanes ok = load_lanes(old[k] + i);
        dn[k] += dfi * ok;
        ro[k] += ok * fi;
      }
      store_lanes(df + i, dfi);
      store_lanes(dg + i, xi - load_lanes(gp + i));
      store_lanes(fp + i, fi);
      store_lanes(gp + i, xi);
    }
    double fs1 = fs[0] + fs[1], os1 = os[0] + os[1], ns1 = ns[0] + ns[1], nf1 = nf[0] + nf[1];
    double dn1[O > 0 ? O : 1], ro1[O > 0 ? O : 1];
    for (int k = 0; k < O; ++k) {
      dn1[k] = dn[k][0] + dn[k][1];
      ro1[k] = ro[k][0] + ro[k][1];
    }
    for (; i < n; ++i) {  // an odd length (d = 1): the last entry
      const double fi = w[i] * (x[i] - rb[i]);
      const double dfi = fi - fp[i];
      fs1 += fi * fi;
      os1 += x[i] * x[i];
      ns1 += dfi * dfi;
      nf1 += dfi * fi;
      for (int k = 0; k < O; ++k) {
        dn1[k] += dfi * old[k][i];
        ro1[k] += old[k][i] * fi;
      }
      df[i] = dfi;
      dg[i] = x[i] - gp[i];
      fp[i] = fi;
      gp[i] = x[i];
    }
    out.f_sq = fs1;
    out.output_sq = os1;
    out.new_sq = ns1;
    out.new_f = nf1;
    for (int k = 0; k < O; ++k) {
      out.dot_new[k] = dn1[k];
      out.rhs_old[k] = ro1[k];
    }
  }

  // Pass 2 for C live columns: x -= D gamma (D: dG for r, dV for v), returning ||x||^2
  // (one loop).
  template <int C>
  double mix(Vector& target, const Eigen::MatrixXd& differences) const {
    const Eigen::Index n = target.size();
    double* x = target.data();
    const double* g[C];
    double c[C];
    for (int k = 0; k < C; ++k) {
      g[k] = differences.col(k).data();
      c[k] = gamma[k];
    }
    Lanes sq = {0.0, 0.0};
    Eigen::Index i = 0;
    for (; i + 2 <= n; i += 2) {
      Lanes xi = load_lanes(x + i);
      for (int k = 0; k < C; ++k) xi -= load_lanes(g[k] + i) * c[k];
      store_lanes(x + i, xi);
      sq += xi * xi;
    }
    double total = sq[0] + sq[1];
    for (; i < n; ++i) {
      for (int k = 0; k < C; ++k) x[i] -= g[k][i] * c[k];
      total += x[i] * x[i];
    }
    return total;
  }
  double mix_any(Vector& target, const Eigen::MatrixXd& differences) const {
    switch (count) {
      case 1: return mix<1>(target, differences);
      case 2: return mix<2>(target, differences);
      case 3: return mix<3>(target, differences);
      default:
        target.noalias() -= differences.leftCols(count) * gamma.head(count);
        return target.squaredNorm();
    }
  }

  // r_before: the iterate the sweep started from; r: S(r_before), replaced by r_{k+1}
  // (and op's v kept equal to G r). Pass 1 forms f, the new difference column, its dot
  // products with the live columns and dF^T f; pass 2 mixes; pass 3 projects. The
  // vectors are d*nc long and memory bound: each pass costs a fraction of a sweep.
  template <class Op>
  void step(const Vector& r_before, Vector& r, const Vector& mu, Op& op) {
    Vector* v = op.velocity();
    // The live slots besides `head` (which the new column overwrites).
    int others[16];
    int n_others = 0;
    const int live = count < memory ? count : memory;
    for (int j = 0; j < live && n_others < 16; ++j)
      if (j != head) others[n_others++] = j;
    // Pass 1 in one loop over the d*nc entries (the vectors are memory bound: one pass
    // instead of a dozen), with the number of other columns a compile-time constant so
    // that every sum stays in a register (up to 7 of them; more are dot products after).
    double dot_new[16] = {0.0}, rhs_old[16] = {0.0};
    double f_sq = 0.0, output_sq = 0.0, new_sq = 0.0, new_f = 0.0;
    Sums sums{dot_new, rhs_old, f_sq, output_sq, new_sq, new_f};
    switch (n_others) {
      case 0: first_pass<0>(r_before, r, others, sums); break;
      case 1: first_pass<1>(r_before, r, others, sums); break;
      case 2: first_pass<2>(r_before, r, others, sums); break;
      case 3: first_pass<3>(r_before, r, others, sums); break;
      case 4: first_pass<4>(r_before, r, others, sums); break;
      case 5: first_pass<5>(r_before, r, others, sums); break;
      case 6: first_pass<6>(r_before, r, others, sums); break;
      default: {
        // More than 7 other columns: the first 7 in the pass, the rest by dot products
        // with the stored new column and f (now f_prev).
        first_pass<7>(r_before, r, others, sums);
        for (int k = 7; k < n_others; ++k) {
          dot_new[k] = dF.col(others[k]).dot(dF.col(head));
          rhs_old[k] = dF.col(others[k]).dot(f_prev);
        }
        break;
      }
    }
    const double f_norm = std::sqrt(f_sq);
    // Clear the memory when the change grew (the active set changed: the differences
    // no longer describe the map).
    const bool accept = has_prev && !(f_norm > growth * f_prev_norm);
    if (has_prev && !accept) count = head = 0;
    if (v != nullptr) {
      if (accept) dV.col(head) = *v - v_prev;
      v_prev = *v;  // same size: no allocation
    }
    f_prev_norm = f_norm;
    has_prev = true;
    if (!accept) return;
    gram(head, head) = new_sq;
    rhs[head] = new_f;
    for (int k = 0; k < n_others; ++k) {
      gram(head, others[k]) = gram(others[k], head) = dot_new[k];
      rhs[others[k]] = rhs_old[k];
    }
    head = (head + 1) % memory;
    count = std::min(count + 1, memory);
    // gamma = argmin ||f - dF gamma|| by the normal equations, with a relative Tikhonov
    // term against the near-dependence of successive differences.
    const auto normal = gram.topLeftCorner(count, count);
    const double largest = normal.diagonal().maxCoeff();
    ldlt.compute(normal + Eigen::MatrixXd::Identity(count, count) * (largest > 0.0 ? 1e-12 * largest : 1e-300));
    gamma.head(count) = ldlt.solve(rhs.head(count));
    if (!gamma.head(count).allFinite()) return;
    // Pass 2: r = S(r) - dG gamma. Safeguard: the mixed iterate may not grow the
    // impulses past kMixedNormGrowth times the sweep's output. Extrapolating along the
    // null space of a hyperstatic W (self-stress) changes no velocity, but a large ||r||
    // loosens err's denominator max(||q||, ||r||, ||u||) (formulation.md §4), and a step
    // then stops with overlapping contacts.
    const double mixed_sq = mix_any(r, dG);
    if (mixed_sq > kMixedNormGrowth * kMixedNormGrowth * output_sq) {
      r = g_prev;  // back to the sweep's output (same size: no allocation)
      count = head = 0;
      return;
    }
    // Pass 3: v follows (dV gamma), r_a is projected on K_a where it left it, and v gets
    // G_a times what the projection moved.
    if (v != nullptr) mix_any(*v, dV);  // (its norm unused: a few flops beside the loads)
    const int nc = static_cast<int>(mu.size());
    for (int a = 0; a < nc; ++a) {
      double* ra = r.data() + a * D;
      if (in_friction_cone<D>(ra, mu[a])) continue;
      double before[D];
      for (int i = 0; i < D; ++i) before[i] = ra[i];
      friction_cone_projection<D>(ra, mu[a]);
      double dr[D];
      for (int i = 0; i < D; ++i) dr[i] = ra[i] - before[i];
      op.impulse_changed(a, dr);
    }
  }

  // True when z is in the cone K (no projection needed): r_N >= 0, ||r_T|| <= mu r_N.
  template <int E>
  static bool in_friction_cone(const double* z, double mu) {
    if (!(z[0] >= 0.0)) return false;
    if constexpr (E == 1) return true;
    double t_sq = 0.0;
    for (int i = 1; i < E; ++i) t_sq += z[i] * z[i];
    return t_sq <= mu * mu * z[0] * z[0];
  }
};

// One parallel sweep (Colouring): the groups in order, each group's blocks over the
// threads; work.change_sq gets the blocks' sums in block order.
template <int D, class Op>
void coloured_sweep(Colouring& c, NsgsWork<D, Op>& work, double* r, bool skipping, int skip_after, int threads) {
  const int groups = c.groups();
  const int* order = c.order.data();
  const int* block_begin = c.block_begin.data();
  const int* group_start = c.group_start.data();
  double* partial = c.partial.data();
  const int nc = static_cast<int>(c.order.size());
  const int* zero_updates = work.zero_updates.data();
#pragma omp parallel num_threads(threads) if (threads > 1 && nc >= 4 * Colouring::kBlock)
  {
    for (int g = 0; g < groups; ++g) {
#pragma omp for schedule(dynamic, 1)
      for (int b = group_start[g]; b < group_start[g + 1]; ++b) {
        double sum = 0.0;
        for (int j = block_begin[b]; j < block_begin[b + 1]; ++j) {
          const int a = order[j];
          if (skipping && zero_updates[a] >= skip_after) continue;
          work.update_counting(a, r, sum);
        }
        partial[b] = sum;
      }
    }
  }
  const int blocks = c.blocks();
  for (int b = 0; b < blocks; ++b) work.change_sq += partial[b];
}

// `given`: the colouring of a problem already renumbered in colour order (solve_dimension),
// or nullptr (coloured here when the sweep is coloured).
template <int D, class Op>
Vector solve_fixed(const LocalProblem& problem, const SolverOptions& options, const Vector& warm_start, Op& op,
                   SolveMonitor& monitor, SolverReport& report, const Colouring* given = nullptr) {
  const int nc = problem.contacts();
  const int m = problem.size();
  std::vector<int> zero_updates(nc, 0);
  std::vector<double> rho;
  if (options.nsgs.step_rule != NsgsStepRule::exact) {
    rho.assign(static_cast<std::size_t>(m), 0.0);
    for (int a = 0; a < nc; ++a)
      if (const double* A = op.diagonal_block(a)) contact_step_lengths<D>(A, options.nsgs.step_rule, rho.data() + a * D);
  }
  std::vector<LocalSolve2dFactors> local2d;
  if (D == 2 && options.nsgs.step_rule == NsgsStepRule::exact) {
    local2d.resize(nc);
    for (int a = 0; a < nc; ++a)
      if (const double* A = op.diagonal_block(a)) local2d[a] = local_solve_2d_factors(A, problem.mu[a]);
  }
  NsgsWork<D, Op> work{op, problem.q.data(), problem.mu.data(), options.nsgs.relaxation,
                       options.nsgs.local_max_iterations, options.nsgs.step_rule, options.nsgs.projection_steps,
                       rho.data(), local2d.data(), options.nsgs.skip_after, options.nsgs.revisit_every, zero_updates};

  // Near-coincident pairs (nsgs.pair_correlation, 2D), from the operator the sweep uses.
  ContactPairs pairs;
  if constexpr (D == 2) {
    if (options.nsgs.pair_correlation > 0.0) {
      if constexpr (std::is_same_v<Op, BlockRows<D>>)
        pairs = ContactPairs::of_blocks(op.W, op, options.nsgs.pair_correlation);
      else
        pairs = ContactPairs::of_factors(problem.factors, op, nc, options.nsgs.pair_correlation);
      work.pair_role = pairs.role.data();
      work.pairs = pairs.pairs.data();
      // The second contact of a pair is never gathered by the skipping sweep.
      for (int a = 0; a < nc; ++a)
        if (pairs.role[a] == -2) zero_updates[a] = std::numeric_limits<int>::max();
    }
  }

  Vector r = warm_start.size() == m ? warm_start : Vector::Zero(m);
  for (int a = 0; a < nc; ++a) friction_cone_projection<D>(r.data() + a * D, problem.mu[a]);
  Vector u(m), best_r = r;
  double best_error = std::numeric_limits<double>::infinity();
  std::vector<int> order(nc), active(nc);
  std::iota(order.begin(), order.end(), 0);
  std::mt19937_64 rng(options.nsgs.seed);
  const int threads = thread_count(options.threads);
  Colouring colouring;
  if (given != nullptr)
    colouring = *given;
  else if (options.nsgs.sweep == SweepOrder::coloured || options.nsgs.sweep == SweepOrder::domains) {
    Colouring::Conflicts conflicts;
    if constexpr (std::is_same_v<Op, BlockRows<D>>)
      conflicts = Colouring::blocks_of(op.W);
    else
      conflicts = Colouring::dofs_of(problem.factors, D, nc);
    colouring = options.nsgs.sweep == SweepOrder::coloured ? Colouring::coloured(conflicts)
                                                            : Colouring::domains(conflicts, options.nsgs.domains);
  }

  // The predicted checks (nsgs.predict_check): scale = max(||q||, ||r||, ||u||) and
  // kappa = err / estimate at the last evaluation.
  const double q_norm = problem.q.norm();
  double scale = q_norm, kappa = 1.0, last_estimate = 0.0, evaluated_estimate = 0.0;
  int evaluated_iteration = 0;
  std::unique_ptr<Anderson<D>> anderson;
  Vector r_before;
  if (options.nsgs.anderson_memory > 0) {
    Vector weight(m);
    for (int a = 0; a < nc; ++a) {
      const double* A = op.diagonal_block(a);
      for (int i = 0; i < D; ++i) weight[a * D + i] = A ? std::abs(A[i * D + i]) : 0.0;
    }
    const Vector* v = op.velocity();
    anderson = std::make_unique<Anderson<D>>(options.nsgs.anderson_memory, options.nsgs.anderson_restart_growth,
                                             std::move(weight), v ? v->size() : 0);
  }

  int best_iteration = 0;        // the sweep of the best error
  // Error at r, keeping the best iterate; returns err.
  auto evaluate = [&](int iteration) {
    op.velocities(r.data(), problem.q, u, threads);
    const double e = local_error(problem, r, u, options.threads).error;
    scale = std::max({q_norm, r.norm(), u.norm()});
    if (last_estimate > 0.0 && std::isfinite(e)) kappa = std::max(e / last_estimate, 1e-3);
    evaluated_estimate = last_estimate;
    evaluated_iteration = iteration;
    if (e < best_error || !std::isfinite(best_error)) {
      best_error = e;
      best_r = r;
      best_iteration = iteration;
    }
    // Anderson's safeguard against stagnation: no new best error for as many sweeps as
    // it took to reach the best one (and at least 100) turns the mixing off for the rest
    // of the solve (plain sweeps converge where it stalls).
    if (anderson && iteration - best_iteration > std::max(100, best_iteration)) anderson.reset();
    return monitor.record(iteration, e, r);
  };

  bool stopped = evaluate(0);
  int iteration = 0;
  while (!stopped && iteration < options.max_iterations) {
    work.change_sq = 0.0;
    if (anderson) r_before = r;
    const bool revisit = iteration % options.nsgs.revisit_every == 0;
    const bool skipping = options.nsgs.skip_after > 0 && !revisit;
    // A sweep over `count` contacts in the order given by at(k). With skipping, the
    // contacts to update are gathered first, branch-free: a contact's skip counter
    // changes only at its own update, so the set is the one the visits would find
    // (the same iterates), and the updates run without a mispredicted branch per
    // skipped contact (half of a packing's contacts are open and skipped).
    auto sweep = [&](int count, auto at) {
      if (!skipping) {
        for (int k = 0; k < count; ++k) work.update_counting(at(k), r.data(), work.change_sq);
        return;
      }
      int n = 0;
      for (int k = 0; k < count; ++k) {
        const int a = at(k);
        active[n] = a;
        n += zero_updates[a] < options.nsgs.skip_after;
      }
      for (int k = 0; k < n; ++k) {
        if (k + 6 < n) work.op.prefetch(active[k + 6]);  // the gathered set is not sequential
        work.update_counting(active[k], r.data(), work.change_sq);
      }
    };
    switch (options.nsgs.sweep) {
      case SweepOrder::forward:
        sweep(nc, [](int k) { return k; });
        break;
      case SweepOrder::backward:
        sweep(nc, [nc](int k) { return nc - 1 - k; });
        break;
      case SweepOrder::symmetric:
        sweep(nc, [](int k) { return k; });
        sweep(nc, [nc](int k) { return nc - 1 - k; });
        break;
      case SweepOrder::shuffled:
        std::shuffle(order.begin(), order.end(), rng);
        sweep(nc, [&order](int k) { return order[k]; });
        break;
      case SweepOrder::coloured:
      case SweepOrder::domains:
        coloured_sweep(colouring, work, r.data(), skipping, options.nsgs.skip_after, threads);
        break;
    }
    ++iteration;
    last_estimate = scale > 0.0 ? std::sqrt(work.change_sq) / scale : 0.0;
    // Evaluate when the prediction reaches the tolerance, and to recalibrate kappa after
    // the first sweep and whenever the estimate has fallen a decade since the last one.
    // A stall of the error that the estimate does not follow is caught by evaluating
    // again after 25 % more sweeps (and at least 5).
    const bool predicted = options.nsgs.predict_check &&
                           (kappa * last_estimate <= options.tolerance || evaluated_estimate == 0.0 ||
                            last_estimate <= 0.1 * evaluated_estimate ||
                            (4 * iteration >= 5 * evaluated_iteration && iteration - evaluated_iteration >= 5));
    if (iteration % options.check_every == 0 || iteration == options.max_iterations || predicted ||
        monitor.seconds() >= options.time_limit)
      stopped = evaluate(iteration);
    // Mixing comes after the evaluation: every evaluated (and returned) iterate is a
    // sweep's output, so each contact holds its exact local solution as of its update.
    if (anderson && !stopped) anderson->step(r_before, r, problem.mu, op);
  }
  report.iterations = iteration;
  if (!stopped) monitor.hit_max_iterations();
  return best_r;
}

// The packed record sizes: two bodies' DOFs without and with rotations.
template <int D>
constexpr int small_record() { return D == 3 ? 6 : 4; }
template <int D>
constexpr int large_record() { return D == 3 ? 12 : 6; }

template <int D, int K>
Vector solve_packed(const PackedFactors<D, K>& packed, const LocalProblem& problem, const SolverOptions& options,
                    const Vector& warm_start, SolveMonitor& monitor, SolverReport& report, const Colouring* given) {
  if (packed.diagonal_mass) {
    Packed<D, K, true> op(packed);
    return solve_fixed<D>(problem, options, warm_start, op, monitor, report, given);
  }
  Packed<D, K, false> op(packed);
  return solve_fixed<D>(problem, options, warm_start, op, monitor, report, given);
}

// The columns of A (d per contact) in the contact order `order`: column d j + i of the
// result is column d order[j] + i of A.
SparseMatrix renumbered_columns(const SparseMatrix& A, const std::vector<int>& order, int d) {
  SparseMatrix B(A.rows(), A.cols());
  B.resizeNonZeros(A.nonZeros());
  int* outer = B.outerIndexPtr();
  int* inner = B.innerIndexPtr();
  double* values = B.valuePtr();
  int k = 0;
  outer[0] = 0;
  for (std::size_t j = 0; j < order.size(); ++j)
    for (int i = 0; i < d; ++i) {
      for (SparseMatrix::InnerIterator it(A, d * order[j] + i); it; ++it) {
        inner[k] = static_cast<int>(it.row());
        values[k++] = it.value();
      }
      outer[d * j + i + 1] = k;
    }
  return B;
}

// Per-contact entries (d each) of x in the contact order `order` (forward), or back.
Vector renumbered(const Vector& x, const std::vector<int>& order, int d, bool forward) {
  Vector y(x.size());
  for (std::size_t j = 0; j < order.size(); ++j)
    for (int i = 0; i < d; ++i) {
      if (forward)
        y[d * j + i] = x[d * order[j] + i];
      else
        y[d * order[j] + i] = x[d * j + i];
    }
  return y;
}

// Sweeps on the factors of W when the problem has them and nsgs.use_factors, else on W.
// `given`: the colouring of a problem renumbered in colour order (below), else nullptr.
template <int D>
Vector solve_dimension(const LocalProblem& problem, const SolverOptions& options, const Vector& warm_start,
                       SolveMonitor& monitor, SolverReport& report, const Colouring* given = nullptr) {
  const bool assembled = problem.W.rows() == problem.size();
  if (!assembled && !options.nsgs.use_factors) {
    report.status = SolverStatus::invalid_input;
    report.message = "nsgs.use_factors is off but W is not assembled (the problem carries only its factors)";
    return {};
  }
  if ((options.nsgs.use_factors || !assembled) && !problem.factors.empty()) {
    if ((options.nsgs.sweep == SweepOrder::coloured || options.nsgs.sweep == SweepOrder::domains) &&
        given == nullptr) {
      // The coloured sweep on the factors: the problem renumbered in colour order (its
      // contact j is contact order[j]), so that a thread's block of a colour streams its
      // records, impulses and velocities; the best iterate is numbered back. The same
      // updates as without renumbering (only the order of the blocked sums differs).
      const Colouring::Conflicts conflicts = Colouring::dofs_of(problem.factors, D, problem.contacts());
      Colouring colouring = options.nsgs.sweep == SweepOrder::coloured
                                ? Colouring::coloured(conflicts)
                                : Colouring::domains(conflicts, options.nsgs.domains);
      const std::vector<int> order = std::move(colouring.order);
      LocalProblem renumbered_problem;
      renumbered_problem.dimension = D;
      renumbered_problem.q = renumbered(problem.q, order, D, true);
      renumbered_problem.mu = renumbered(problem.mu, order, 1, true);
      renumbered_problem.factors.H = renumbered_columns(problem.factors.H, order, D);
      renumbered_problem.factors.G = renumbered_columns(problem.factors.G, order, D);
      const Vector renumbered_warm_start =
          warm_start.size() == problem.size() ? renumbered(warm_start, order, D, true) : Vector();
      colouring.order.resize(order.size());
      std::iota(colouring.order.begin(), colouring.order.end(), 0);
      const Vector best_r =
          solve_dimension<D>(renumbered_problem, options, renumbered_warm_start, monitor, report, &colouring);
      if (best_r.size() != problem.size()) return best_r;
      return renumbered(best_r, order, D, false);
    }
    // Rigid bodies: two bodies' DOFs per contact, packed in records of K slots: 4 (2D
    // without rotations) or 6 (with), 6 or 12 in 3D; more DOFs per contact: CSC.
    if (options.nsgs.pack_factors) {
      const PackedFactors<D, large_record<D>()> packed(problem.factors, problem.contacts());
      if (packed.ok && packed.most_dofs <= small_record<D>()) {
        const PackedFactors<D, small_record<D>()> small(problem.factors, problem.contacts());
        return solve_packed(small, problem, options, warm_start, monitor, report, given);
      }
      if (packed.ok) return solve_packed(packed, problem, options, warm_start, monitor, report, given);
    }
    Factored<D> op(problem.factors, problem.contacts());
    return solve_fixed<D>(problem, options, warm_start, op, monitor, report, given);
  }
  BlockRows<D> op{BlockSparseMatrix::from_sparse(problem.W, D)};
  return solve_fixed<D>(problem, options, warm_start, op, monitor, report);
}

Vector NsgsSolver::iterate(const LocalProblem& problem, const SolverOptions& options, const Vector& warm_start,
                           SolveMonitor& monitor, SolverReport& report) {
  if (options.nsgs.pair_correlation > 0.0 && problem.dimension != 2) {
    report.status = SolverStatus::invalid_input;
    report.message = "nsgs.pair_correlation applies to 2D problems only (this one has d = " +
                     std::to_string(problem.dimension) + ")";
    return {};
  }
  if (problem.dimension == 1) return solve_dimension<1>(problem, options, warm_start, monitor, report);
  if (problem.dimension == 2) return solve_dimension<2>(problem, options, warm_start, monitor, report);
  return solve_dimension<3>(problem, options, warm_start, monitor, report);
}

}  // namespace

const char* step_rule_name(NsgsStepRule rule) {
  switch (rule) {
    case NsgsStepRule::exact: return "exact";
    case NsgsStepRule::spectral: return "spectral";
    case NsgsStepRule::trace: return "trace";
    case NsgsStepRule::normal: return "normal";
  }
  return "?";
}

const char* sweep_order_name(SweepOrder order) {
  switch (order) {
    case SweepOrder::forward: return "forward";
    case SweepOrder::backward: return "backward";
    case SweepOrder::symmetric: return "symmetric";
    case SweepOrder::shuffled: return "shuffled";
    case SweepOrder::coloured: return "coloured";
    case SweepOrder::domains: return "domains";
  }
  return "?";
}

bool parse_sweep_order(const std::string& text, SweepOrder& order) {
  for (SweepOrder o : {SweepOrder::forward, SweepOrder::backward, SweepOrder::symmetric, SweepOrder::shuffled,
                       SweepOrder::coloured, SweepOrder::domains})
    if (text == sweep_order_name(o)) {
      order = o;
      return true;
    }
  return false;
}

bool parse_step_rule(const std::string& text, NsgsStepRule& rule) {
  for (NsgsStepRule r : {NsgsStepRule::exact, NsgsStepRule::spectral, NsgsStepRule::trace, NsgsStepRule::normal})
    if (text == step_rule_name(r)) {
      rule = r;
      return true;
    }
  return false;
}

std::string NsgsOptions::validate() const {
  const NsgsOptions& nsgs = *this;  // the messages name the options as SolverOptions holds them
  std::ostringstream msg;
  if (!(nsgs.relaxation > 0.0 && nsgs.relaxation < 2.0))
    msg << "nsgs.relaxation must be in (0, 2) (got " << nsgs.relaxation << ")";
  else if (nsgs.domains < 1)
    msg << "nsgs.domains must be >= 1 (got " << nsgs.domains << ")";
  else if (nsgs.anderson_memory < 0 || nsgs.anderson_memory > 16)
    msg << "nsgs.anderson_memory must be in [0, 16] (got " << nsgs.anderson_memory << ")";
  else if (!(nsgs.anderson_restart_growth >= 1.0))
    msg << "nsgs.anderson_restart_growth must be >= 1 (got " << nsgs.anderson_restart_growth << ")";
  else if (nsgs.local_max_iterations < 1)
    msg << "nsgs.local_max_iterations must be >= 1 (got " << nsgs.local_max_iterations << ")";
  else if (nsgs.skip_after < 0 || nsgs.revisit_every < 1)
    msg << "nsgs.skip_after must be >= 0 and nsgs.revisit_every >= 1 (got " << nsgs.skip_after << ", "
        << nsgs.revisit_every << ")";
  else if (nsgs.projection_steps < 1)
    msg << "nsgs.projection_steps must be >= 1 (got " << nsgs.projection_steps << ")";
  else if (!(nsgs.pair_correlation >= 0.0 && nsgs.pair_correlation < 1.0))
    msg << "nsgs.pair_correlation must be in [0, 1) (got " << nsgs.pair_correlation << ")";
  else if (nsgs.pair_correlation > 0.0 && (nsgs.sweep == SweepOrder::coloured || nsgs.sweep == SweepOrder::domains))
    msg << "nsgs.pair_correlation needs a sequential sweep (forward, backward, symmetric or shuffled), not "
        << sweep_order_name(nsgs.sweep) << " (a pair's joint update would cross the parallel blocks)";
  else if (nsgs.pair_correlation > 0.0 && nsgs.step_rule != NsgsStepRule::exact)
    msg << "nsgs.pair_correlation needs nsgs.step_rule = exact (the pair update is the exact 2-contact solve)";
  return msg.str();
}

const SolverEntry& nsgs_entry() {
  static const SolverEntry entry{
      .name = "nsgs",
      .description = "nonlinear Gauss-Seidel over contacts with exact local solves (2D closed form, 3D slip-angle Newton)",
      .make = [] { return std::make_unique<NsgsSolver>(); },
      .supports_1d = true,
      .uses_factors = true,
      .reads_factors = [](const SolverOptions& options) { return options.nsgs.use_factors; },
      .validate_options = [](const SolverOptions& options) { return options.nsgs.validate(); },
  };
  return entry;
}

}  // namespace nscd
