#pragma once
// The best iterate and the stall rule shared by ipm's two paths (solvers/ipm.cpp, 2D and
// d = 1; solvers/ipm_soc.cpp, 3D): IpmOptions::stall_iterations.

#include "solvers/report.hpp"

#include <limits>
#include <string>

namespace nscd {

struct IpmProgress {
  double best_error = std::numeric_limits<double>::infinity();
  int since_best = 0;  // iterations since the best error last improved

  // True when `error` is a new best (the caller keeps that iterate).
  bool improves(double error) {
    if (error < best_error) {
      best_error = error;
      since_best = 0;
      return true;
    }
    ++since_best;
    return false;
  }
  // True, with the report's status and message set, when the best error has not improved
  // for more than `stall_iterations` iterations.
  bool stalled(int stall_iterations, SolverReport& report) const {
    if (since_best <= stall_iterations) return false;
    report.status = SolverStatus::max_iterations;
    report.message =
        "stalled: no progress in " + std::to_string(stall_iterations) + " interior-point iterations";
    return true;
  }
};

// Sets the status of a failed factorisation or Newton solve; returns false (for the caller's return).
inline bool ipm_linear_solve_failed(SolverReport& report, const char* what, int iteration) {
  report.status = SolverStatus::linear_solve_failed;
  report.message = std::string(what) + " at iteration " + std::to_string(iteration);
  return false;
}

}  // namespace nscd
