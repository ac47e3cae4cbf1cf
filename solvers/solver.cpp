#include "solvers/solver.hpp"

#include "formulation/delassus.hpp"
#include "formulation/error.hpp"
#include "solvers/monitor.hpp"

#include <cstdio>

#include <chrono>
#include <sstream>

namespace nscd {

const char* to_string(SolverStatus status) {
  switch (status) {
    case SolverStatus::converged: return "converged";
    case SolverStatus::max_iterations: return "max_iterations";
    case SolverStatus::time_limit: return "time_limit";
    case SolverStatus::diverged: return "diverged";
    case SolverStatus::linear_solve_failed: return "linear_solve_failed";
    case SolverStatus::invalid_input: return "invalid_input";
    case SolverStatus::stopped: return "stopped";
  }
  return "unknown";
}

// Each backend's entry, defined in its own file (solvers/<backend>.cpp).
const SolverEntry& nsgs_entry();
const SolverEntry& fb_newton_entry();
const SolverEntry& lemke_entry();
const SolverEntry& pg_entry();
const SolverEntry& ipm_entry();

}  // namespace nscd

// The nlopt backend is its own library (nscd::nlopt, solvers/nlopt_tresca.cpp), so that
// nscd::core never needs NLopt: its entry is a weak reference here, null unless a program
// links that library (whose target adds -Wl,--undefined=nscd_nlopt_solver_entry, which
// pulls the definition out of a static archive; a shared one defines it when loaded).
extern "C" __attribute__((weak, visibility("default"))) const nscd::SolverEntry* nscd_nlopt_solver_entry();

namespace nscd {

// The registry: one line per backend, in the order that --help and `nscd solvers` print.
const std::vector<SolverEntry>& solver_registry() {
  static const std::vector<SolverEntry> entries = [] {
    std::vector<SolverEntry> v = {nsgs_entry(), fb_newton_entry(), lemke_entry()};
    if (nscd_nlopt_solver_entry != nullptr) v.push_back(*nscd_nlopt_solver_entry());  // nscd::nlopt linked
    v.push_back(pg_entry());
    v.push_back(ipm_entry());
    return v;
  }();
  return entries;
}

const SolverEntry* find_solver(const std::string& name) {
  for (const auto& e : solver_registry())
    if (e.name == name) return &e;
  return nullptr;
}

std::string unsupported_reason(const SolverEntry& entry, int dimension, int contacts) {
  if (dimension == 1 && !entry.supports_1d) return entry.name + " does not support normal-only (d = 1) problems";
  if (dimension == 2 && !entry.supports_2d) return entry.name + " does not support 2D problems";
  if (dimension == 3 && !entry.supports_3d) return entry.name + " does not support 3D problems";
  if (contacts > entry.max_contacts)
    return entry.name + " is limited to " + std::to_string(entry.max_contacts) + " contacts (the problem has " +
           std::to_string(contacts) + ")";
  return {};
}

std::string solver_names() {
  std::string out;
  for (const auto& e : solver_registry()) {
    if (!out.empty()) out += ", ";
    out += e.name;
  }
  return out;
}

bool check_inputs(const LocalProblem& p, const SolverOptions& options, const Vector& warm_start,
                  SolverReport& report) {
  std::ostringstream msg;
  const int m = p.size();
  if (p.dimension < 1 || p.dimension > 3)
    msg << "contact dimension must be 1 (normal only), 2 or 3 (got " << p.dimension << ")";
  else if ((p.W.rows() != m || p.W.cols() != m) && !(p.W.size() == 0 && !p.factors.empty()))
    msg << "W is " << p.W.rows() << " x " << p.W.cols() << ", expected " << m << " x " << m;
  else if (p.q.size() != m)
    msg << "q has " << p.q.size() << " entries, expected " << m;
  else if (!p.q.allFinite() || !p.mu.allFinite())
    msg << "q or mu contains a non-finite value";
  else if (p.mu.size() > 0 && p.mu.minCoeff() < 0.0)
    msg << "mu must be >= 0";
  else {
    for (int k = 0; k < p.W.nonZeros(); ++k)
      if (!std::isfinite(p.W.valuePtr()[k])) {
        msg << "W contains a non-finite value";
        break;
      }
  }
  if (msg.tellp() == 0 && !p.factors.empty()) {
    const SparseMatrix& H = p.factors.H;
    const SparseMatrix& G = p.factors.G;
    if (H.cols() != m || G.cols() != m || G.rows() != H.rows())
      msg << "the factors of W are H " << H.rows() << " x " << H.cols() << " and G " << G.rows() << " x " << G.cols()
          << ", expected two ndof x " << m << " matrices";
    else if (!Eigen::Map<const Vector>(H.valuePtr(), H.nonZeros()).allFinite() ||
             !Eigen::Map<const Vector>(G.valuePtr(), G.nonZeros()).allFinite())
      msg << "the factors of W contain a non-finite value";
  }
  std::string text = msg.str();
  if (text.empty()) text = options.validate();
  if (text.empty() && warm_start.size() != 0) {
    if (warm_start.size() != m)
      text = "warm_start has " + std::to_string(warm_start.size()) + " entries, the problem has " + std::to_string(m);
    else if (!warm_start.allFinite())
      text = "warm_start contains a non-finite value";
  }
  if (text.empty() && !report.solver.empty())
    if (const SolverEntry* entry = find_solver(report.solver)) {
      text = unsupported_reason(*entry, p.dimension, p.contacts());
      if (text.empty() && m > 0 && p.W.size() == 0 && !entry->uses_factors)
        text = entry->name + " needs W assembled (the problem carries only its factors H^T G)";
    }
  if (text.empty()) return true;
  report.status = SolverStatus::invalid_input;
  report.message = text;
  return false;
}

void finish_local_solve(const LocalProblem& problem, const SolverOptions& options, const Vector& best_r,
                        Solution& solution, SolverReport& report) {
  solution.r = best_r;
  solution.u = local_velocities(problem, best_r);
  const ErrorMeasure e = local_error(problem, solution.r, solution.u, options.threads);
  report.error = e.error;
  report.max_contact_error = e.max_contact;
  if (!solution.r.allFinite() || !solution.u.allFinite()) {
    report.status = SolverStatus::diverged;
    report.message = "non-finite impulses";
  } else if (report.status == SolverStatus::converged && !(e.error <= options.tolerance)) {
    report.status = SolverStatus::max_iterations;
    report.message = "stopped with an error above the tolerance";
  }
}

// The wrapper around every backend's iteration (solver.hpp): checks, monitor, honest ending.
SolverReport Solver::solve(const LocalProblem& problem, const SolverOptions& options, const Vector& warm_start,
                           Solution& solution) {
  SolverReport report;
  report.solver = name();
  if (!check_inputs(problem, options, warm_start, report)) return report;
  SolveMonitor monitor(options, report);
  const Vector best_r = iterate(problem, options, warm_start, monitor, report);
  if (report.status == SolverStatus::invalid_input) return report;
  finish_local_solve(problem, options, best_r, solution, report);
  if (options.verbosity >= 1)
    std::fprintf(stderr, "[%s] %s: %d iterations, err %.3e\n", report.solver.c_str(), to_string(report.status),
                 report.iterations, report.error);
  monitor.finish();
  return report;
}

SolverReport Solver::solve(const LocalProblem& problem, const SolverOptions& options, Solution& solution) {
  return solve(problem, options, Vector(), solution);
}

SolverReport Solver::solve_global(const GlobalProblem& problem, const SolverOptions& options, Solution& solution) {
  return solve_global(problem, options, Vector(), solution);
}

// Global problems through the Delassus operator: W = H^T M^-1 H, q = H^T M^-1 f + w,
// solve locally, then v = M^-1 (H r + f), u = H^T v + w (formulation.md §2).
SolverReport Solver::solve_global(const GlobalProblem& problem, const SolverOptions& options,
                                  const Vector& warm_start, Solution& solution) {
  const auto start = std::chrono::steady_clock::now();
  SolverReport report;
  report.solver = name();
  DelassusAssembler assembler;
  assembler.set_triangular_mass_reading(options.triangular_mass);
  LocalProblem local;
  if (!assembler.reduce(problem, local)) {
    report.status = SolverStatus::linear_solve_failed;
    report.message = "Delassus assembly failed: " + assembler.message();
    solution = Solution{};  // no iterate: nothing was solved
    report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return report;
  }
  const double assembly_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  Solution reduced;
  report = solve(local, options, warm_start, reduced);
  for (auto& h : report.history) h.seconds += assembly_seconds;
  solution.r = reduced.r;
  if (solution.r.size() != problem.size()) solution.r = Vector::Zero(problem.size());
  solution.v = assembler.velocity(problem.H, problem.f, solution.r);
  solution.u = problem.H.transpose() * solution.v + problem.w;
  // The error and the equation residual of the problem as read: with a one-triangle M
  // read as half of a symmetric matrix, that matrix.
  GlobalProblem mirrored;
  const bool is_mirrored = mirror_mass_triangle(problem.M, options.triangular_mass, mirrored.M);
  if (is_mirrored) {
    mirrored.dimension = problem.dimension;
    mirrored.H = problem.H;
    mirrored.f = problem.f;
    mirrored.w = problem.w;
    mirrored.mu = problem.mu;
  }
  const ErrorMeasure e = global_error(is_mirrored ? mirrored : problem, local.q, solution.r, solution.v);
  report.error = e.error;
  report.max_contact_error = e.max_contact;
  report.equation_residual = e.equation_residual;
  if (report.status == SolverStatus::converged && !(e.error <= options.tolerance)) {
    report.status = SolverStatus::max_iterations;
    report.message = "local problem converged but the global error is above the tolerance";
  }
  if (report.status != SolverStatus::invalid_input)
    report.message += (report.message.empty() ? "" : "; ") + assembler.mass_reading();
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace nscd
