#pragma once
// One Report per solve, shared by every backend (Ceres' Solver::Summary style).
// Solver failure is a status, never an exception.

#include <string>
#include <vector>

#pragma GCC visibility push(default)  // the public API (built with -fvisibility=hidden)
namespace nscd {

enum class SolverStatus {
  converged,            // err <= tolerance
  max_iterations,       // stopped at Options::max_iterations
  time_limit,           // stopped at Options::time_limit
  diverged,             // a non-finite number appeared, or the iteration blew up
  linear_solve_failed,  // a factorisation or linear solve failed
  invalid_input,        // the problem or options were rejected (see message)
  stopped,              // SolverOptions::on_evaluation asked to stop
};

const char* to_string(SolverStatus status);

struct HistoryEntry {
  int iteration = 0;     // iteration count at which err was measured
  double seconds = 0.0;  // wall time since the solve started
  double error = 0.0;    // err (formulation.md §4)
};

struct SolverReport {
  SolverStatus status = SolverStatus::invalid_input;
  std::string message;            // one line: why it stopped
  std::string solver;             // backend name
  int iterations = 0;             // outer iterations performed
  double error = 0.0;             // final err of the returned solution
  double max_contact_error = 0.0; // max_a ||F_a||, unnormalised
  double equation_residual = 0.0; // global problems: ||M v - H r - f|| / ||f||
  double seconds = 0.0;           // wall time of the whole solve (assembly included)
  std::vector<HistoryEntry> history;

  bool converged() const { return status == SolverStatus::converged; }
};

}  // namespace nscd
#pragma GCC visibility pop
