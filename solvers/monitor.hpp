#pragma once
// Wall clock, history and stopping rules shared by every backend, so that
// "iterations", "seconds" and "converged" mean the same thing for all of them.

#include "solvers/options.hpp"
#include "solvers/report.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <cmath>

namespace nscd {

class SolveMonitor {
 public:
  SolveMonitor(const SolverOptions& options, SolverReport& report)
      : options_(options), report_(report), start_(std::chrono::steady_clock::now()) {
    if (options.record_history)
      report.history.reserve(static_cast<std::size_t>(
          std::min(options.max_iterations / options.check_every + 2, 1 << 16)));
  }

  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

  // Records err after `iteration` iterations, measured at the iterate r (d * contacts).
  // Returns true when the solve must stop, with report.status set (converged, diverged,
  // time limit, or stopped by SolverOptions::on_evaluation).
  bool record(int iteration, double error, const Vector& r) {
    const double t = seconds();
    if (options_.record_history) report_.history.push_back({iteration, t, error});
    if (options_.verbosity >= 2)
      std::fprintf(stderr, "[%s] iteration %d  t %.3e s  err %.3e\n", report_.solver.c_str(),
                   iteration, t, error);
    if (!std::isfinite(error)) {
      report_.status = SolverStatus::diverged;
      report_.message = "a non-finite error appeared at iteration " + std::to_string(iteration);
      return true;
    }
    if (error <= options_.tolerance) {
      report_.status = SolverStatus::converged;
      report_.message = "converged";
      return true;
    }
    if (t >= options_.time_limit) {
      report_.status = SolverStatus::time_limit;
      report_.message = "time limit reached";
      return true;
    }
    if (options_.on_evaluation && options_.on_evaluation(iteration, error, r)) {
      report_.status = SolverStatus::stopped;
      report_.message = "stopped by on_evaluation at iteration " + std::to_string(iteration);
      return true;
    }
    return false;
  }

  // Sets the max-iterations status (call after the loop ends without another stop).
  void hit_max_iterations() {
    report_.status = SolverStatus::max_iterations;
    report_.message = "maximum number of iterations reached (" +
                      std::to_string(options_.max_iterations) + ")";
  }

  void finish() { report_.seconds = seconds(); }

 private:
  const SolverOptions& options_;
  SolverReport& report_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace nscd
