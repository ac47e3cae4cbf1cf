// lemke: Lemke's complementary pivoting method (Lemke 1965) on the 2D LCP of
// formulation.md §3 (formulation/lcp.hpp): y = A z + c, 0 <= z _|_ y >= 0, with
// z_a = (r_N, b+, b-, lambda). With the covering vector e = (1, ..., 1) and the
// artificial variable z0 it pivots on the system
//
//   y - A z - e z0 = c ,   y, z, z0 >= 0 ,   y_i z_i = 0
//
// from the basis y (z = 0, z0 = max(-c)): z0 enters, then always the complement of the
// variable that just left, until z0 leaves (a solution) or the entering column has no
// positive entry (a secondary ray: no solution found; this can happen since A is
// copositive but not copositive-plus in general). Anti-cycling by the lexicographic
// minimum ratio test (Cottle, Pang & Stone 1992, §4.4 and §4.9): ties of the ratio
// (B^-1 c)_i / d_i are broken by the rows of B^-1 scaled the same way, which are
// linearly independent, so the choice is unique and no basis repeats.
//
// The tableau B^-1 [I  -A  -e | c] is dense, (4 nc) x (8 nc + 2): this is a reference
// method for small problems (registry limit), exact up to round-off. Its y columns
// hold B^-1, used by the lexicographic test and by one step of iterative refinement
// of the final basic solution. One iteration of the report = one pivot.

#include "formulation/cone.hpp"
#include "formulation/error.hpp"
#include "formulation/lcp.hpp"
#include "solvers/monitor.hpp"
#include "solvers/solver.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>
#include <sstream>

namespace nscd {

namespace {

constexpr int kNone = -1;

// The tableau of Lemke's method. Variables are numbered y_i = i, z_i = n + i, z0 = 2n.
class LemkeTableau {
 public:
  LemkeTableau(const Lcp& lcp, double zero_tolerance)
      : n_(static_cast<int>(lcp.c.size())),
        zero_tolerance_(zero_tolerance),
        tableau_(Eigen::MatrixXd::Zero(n_, 2 * n_ + 2)),
        basic_(n_),
        row_of_(2 * n_ + 1, kNone) {
    tableau_.leftCols(n_).setIdentity();
    tableau_.middleCols(n_, n_) = -Eigen::MatrixXd(lcp.A);
    tableau_.col(z0()).setConstant(-1.0);
    tableau_.col(values_column()) = lcp.c;
    for (int i = 0; i < n_; ++i) {
      basic_[i] = i;
      row_of_[i] = i;
    }
  }

  int z0() const { return 2 * n_; }
  int complement(int variable) const { return variable < n_ ? variable + n_ : variable - n_; }

  // True when z = 0 already solves the LCP (c >= 0).
  bool trivial() const { return n_ == 0 || tableau_.col(values_column()).minCoeff() >= 0.0; }

  // The row z0 replaces first: z0 = max_i(-c_i) makes every y_i = c_i + z0 >= 0; the
  // lexicographic minimum of the rows (c_i, e_i^T) breaks ties, so that the tableau is
  // lexicographically positive after the pivot.
  int initial_row() const {
    std::vector<int> rows(n_);
    for (int i = 0; i < n_; ++i) rows[i] = i;
    return lexicographic_minimum(std::move(rows), Vector::Ones(n_));
  }

  // Lexicographic minimum ratio test for the entering variable: the leaving row, or
  // kNone when the entering column has no positive entry (a ray).
  int leaving_row(int entering) const {
    const Vector column = tableau_.col(entering);
    const double threshold = zero_tolerance_ * column.cwiseAbs().maxCoeff();
    std::vector<int> rows;
    for (int i = 0; i < n_; ++i)
      if (column[i] > threshold) rows.push_back(i);
    if (rows.empty()) return kNone;
    return lexicographic_minimum(std::move(rows), column);
  }

  // Pivots `entering` into the basis at `row`; returns the variable that left.
  int pivot(int row, int entering) {
    const Eigen::RowVectorXd pivot_row = tableau_.row(row) / tableau_(row, entering);
    Vector multipliers = tableau_.col(entering);
    multipliers[row] = 0.0;
    // Rank-one update, column by column, skipping the zeros of the pivot row.
    for (int j = 0; j < tableau_.cols(); ++j)
      if (pivot_row[j] != 0.0) tableau_.col(j) -= pivot_row[j] * multipliers;
    tableau_.row(row) = pivot_row;
    tableau_.col(entering).setZero();
    tableau_(row, entering) = 1.0;
    const int leaving = basic_[row];
    row_of_[leaving] = kNone;
    row_of_[entering] = row;
    basic_[row] = entering;
    return leaving;
  }

  // The current z (4 nc); negative round-off of basic values is clamped to 0.
  Vector z() const {
    Vector z = Vector::Zero(n_);
    for (int i = 0; i < n_; ++i)
      if (row_of_[n_ + i] != kNone) z[i] = std::max(tableau_(row_of_[n_ + i], values_column()), 0.0);
    return z;
  }

  // One step of iterative refinement of the basic values once z0 has left: the
  // residual of  y - A z = c  at the current (y, z), mapped back with B^-1.
  void refine(const Lcp& lcp) {
    Vector y = Vector::Zero(n_), z = Vector::Zero(n_);
    for (int i = 0; i < n_; ++i) {
      const double value = tableau_(i, values_column());
      if (basic_[i] < n_) y[basic_[i]] = value;
      else if (basic_[i] < 2 * n_) z[basic_[i] - n_] = value;
    }
    const Vector residual = lcp.c - y + lcp.A * z;
    tableau_.col(values_column()) += tableau_.leftCols(n_) * residual;
  }

 private:
  int values_column() const { return 2 * n_ + 1; }

  // Among `rows`, the lexicographic minimum of (value_i, (B^-1)_i) / divisor_i. At each
  // key column the rows within the tie threshold of the minimum stay; z0's row wins a
  // tie of the values (it ends the method at once).
  int lexicographic_minimum(std::vector<int> rows, const Vector& divisor) const {
    for (int key = -1; key < n_ && rows.size() > 1; ++key) {
      const int column = key < 0 ? values_column() : key;
      double minimum = std::numeric_limits<double>::infinity();
      for (int i : rows) minimum = std::min(minimum, tableau_(i, column) / divisor[i]);
      const double tie = zero_tolerance_ * tableau_.col(column).cwiseAbs().maxCoeff();
      std::vector<int> kept;
      for (int i : rows)
        if (tableau_(i, column) - minimum * divisor[i] <= tie) kept.push_back(i);
      rows = std::move(kept);
      if (key < 0 && row_of_[z0()] != kNone &&
          std::find(rows.begin(), rows.end(), row_of_[z0()]) != rows.end())
        return row_of_[z0()];
    }
    return rows.front();
  }

  int n_;
  double zero_tolerance_;
  Eigen::MatrixXd tableau_;  // n x (2n + 2): y, z and z0 columns, then the basic values
  std::vector<int> basic_;   // the basic variable of each row
  std::vector<int> row_of_;  // the row of each variable, kNone when nonbasic
};

class LemkeSolver final : public Solver {
 public:
  std::string name() const override { return "lemke"; }

 protected:
  Vector iterate(const LocalProblem& problem, const SolverOptions& options, const Vector& warm_start,
                 SolveMonitor& monitor, SolverReport& report) override;
};

Vector LemkeSolver::iterate(const LocalProblem& problem, const SolverOptions& options, const Vector& warm_start,
                            SolveMonitor& monitor, SolverReport& report) {
  const int m = problem.size();

  // Iteration 0: the warm start (projected onto K) or r = 0. Lemke's method itself
  // always starts from z = 0; a warm start only counts when it is already a solution.
  Vector best_r = warm_start.size() == m ? warm_start : Vector::Zero(m);
  for (int a = 0; a < problem.contacts(); ++a) friction_cone_projection<2>(best_r.data() + 2 * a, problem.mu[a]);
  double best_error = local_error(problem, best_r).error;
  bool stopped = monitor.record(0, best_error, best_r);

  int pivots = 0;
  if (!stopped) {
    const Lcp lcp = lcp_from_local(problem);
    LemkeTableau tableau(lcp, options.lemke.zero_tolerance);
    Vector r, u;
    int evaluated_at = 0;  // pivot count of the last recorded error
    // Error of the current z (z0 ignored), keeping the best iterate.
    auto evaluate = [&](const Vector& z) {
      evaluated_at = pivots;
      lcp_to_local(problem, z, r, u);
      const double e = local_error(problem, r, u).error;
      if (e < best_error || !std::isfinite(best_error)) {
        best_error = e;
        best_r = r;
      }
      return monitor.record(pivots, e, r);
    };

    enum class Outcome { solution, ray, pivot_cap, monitor_stop } outcome = Outcome::solution;
    if (!tableau.trivial()) {
      int entering = tableau.z0();
      int row = tableau.initial_row();
      while (true) {
        if (pivots == options.max_iterations) {
          outcome = Outcome::pivot_cap;
          break;
        }
        const int leaving = tableau.pivot(row, entering);
        ++pivots;
        if (leaving == tableau.z0()) break;
        if (pivots % options.check_every == 0 || monitor.seconds() >= options.time_limit) {
          stopped = evaluate(tableau.z());
          if (stopped) {
            outcome = Outcome::monitor_stop;
            break;
          }
        }
        entering = tableau.complement(leaving);
        row = tableau.leaving_row(entering);
        if (row == kNone) {
          outcome = Outcome::ray;
          break;
        }
      }
    }
    if (outcome == Outcome::solution) {
      tableau.refine(lcp);
      stopped = evaluate(tableau.z());
    } else if (!stopped && evaluated_at != pivots) {
      stopped = evaluate(tableau.z());
    }
    if (!stopped) {
      if (outcome == Outcome::solution) {
        report.status = SolverStatus::linear_solve_failed;
        report.message = "Lemke: complementary basis found after " + std::to_string(pivots) +
                         " pivots, but round-off in the tableau leaves the error above the tolerance";
      } else if (outcome == Outcome::ray) {
        report.status = SolverStatus::diverged;
        report.message = "Lemke: secondary ray (no solution found; the LCP matrix is not copositive-plus)";
      } else {
        monitor.hit_max_iterations();
      }
    }
  }
  report.iterations = pivots;
  return best_r;
}

}  // namespace

std::string LemkeOptions::validate() const {
  const LemkeOptions& lemke = *this;  // the messages name the options as SolverOptions holds them
  std::ostringstream msg;
  if (!(lemke.zero_tolerance > 0.0 && lemke.zero_tolerance <= 1e-3))
    msg << "lemke.zero_tolerance must be in (0, 1e-3] (got " << lemke.zero_tolerance << ")";
  return msg.str();
}

const SolverEntry& lemke_entry() {
  static const SolverEntry entry{
      .name = "lemke",
      .description = "Lemke's complementary pivoting on the 2D LCP, lexicographic anti-cycling, dense tableau (reference, small problems)",
      .make = [] { return std::make_unique<LemkeSolver>(); },
      .supports_3d = false,
      .max_contacts = 400,
      .validate_options = [](const SolverOptions& options) { return options.lemke.validate(); },
  };
  return entry;
}

}  // namespace nscd
