#include "solvers/options.hpp"

#include "formulation/parallel.hpp"

#include <cmath>
#include <sstream>

namespace nscd {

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

int resolved_threads(int threads) { return thread_count(threads); }

bool parse_step_rule(const std::string& text, NsgsStepRule& rule) {
  for (NsgsStepRule r : {NsgsStepRule::exact, NsgsStepRule::spectral, NsgsStepRule::trace, NsgsStepRule::normal})
    if (text == step_rule_name(r)) {
      rule = r;
      return true;
    }
  return false;
}

std::string SolverOptions::validate() const {
  std::ostringstream msg;
  if (!(tolerance > 0.0) || !std::isfinite(tolerance))
    msg << "tolerance must be a finite number > 0 (got " << tolerance << ")";
  else if (max_iterations < 1)
    msg << "max_iterations must be >= 1 (got " << max_iterations << ")";
  else if (!(time_limit > 0.0))
    msg << "time_limit must be > 0 seconds (got " << time_limit << ")";
  else if (check_every < 1)
    msg << "check_every must be >= 1 (got " << check_every << ")";
  else if (threads < 0)
    msg << "threads must be >= 0 (0: OMP_NUM_THREADS if set, else 1; got " << threads << ")";
  else if (!(nsgs.relaxation > 0.0 && nsgs.relaxation < 2.0))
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
  else if (!(ipm.step_fraction > 0.0 && ipm.step_fraction < 1.0))
    msg << "ipm.step_fraction must be in (0, 1) (got " << ipm.step_fraction << ")";
  else if (!(ipm.initial_slack > 0.0) || !(ipm.warm_start_shift > 0.0) || !(ipm.damping >= 0.0) ||
           !(ipm.smoothing >= 0.0))
    msg << "ipm.initial_slack and ipm.warm_start_shift must be > 0, ipm.damping and ipm.smoothing >= 0";
  else if (ipm.stall_iterations < 1)
    msg << "ipm.stall_iterations must be >= 1 (got " << ipm.stall_iterations << ")";
  else if (nsgs.projection_steps < 1)
    msg << "nsgs.projection_steps must be >= 1 (got " << nsgs.projection_steps << ")";
  else if (!(lemke.zero_tolerance > 0.0 && lemke.zero_tolerance <= 1e-3))
    msg << "lemke.zero_tolerance must be in (0, 1e-3] (got " << lemke.zero_tolerance << ")";
  else if (!(nlopt.xtol_rel >= 0.0) || !(nlopt.ftol_rel >= 0.0))
    msg << "nlopt.xtol_rel and nlopt.ftol_rel must be >= 0 (got " << nlopt.xtol_rel << ", "
        << nlopt.ftol_rel << ")";
  else if (nlopt.max_evaluations < 1)
    msg << "nlopt.max_evaluations must be >= 1 (got " << nlopt.max_evaluations << ")";
  else if (nlopt.vector_storage < 1)
    msg << "nlopt.vector_storage must be >= 1 (got " << nlopt.vector_storage << ")";
  else if (!(nlopt.subproblem_tolerance > 0.0) || !std::isfinite(nlopt.subproblem_tolerance))
    msg << "nlopt.subproblem_tolerance must be a finite number > 0 (got " << nlopt.subproblem_tolerance << ")";
  else if (!(nlopt.proximal >= 0.0) || !std::isfinite(nlopt.proximal))
    msg << "nlopt.proximal must be a finite number >= 0 (got " << nlopt.proximal << ")";
  else if (pg.power_iterations < 1)
    msg << "pg.power_iterations must be >= 1 (got " << pg.power_iterations << ")";
  else if (!(pg.lipschitz_decrease > 0.0 && pg.lipschitz_decrease <= 1.0))
    msg << "pg.lipschitz_decrease must be in (0, 1] (got " << pg.lipschitz_decrease << ")";
  else if (!(pg.outer_ratio > 0.0) || !std::isfinite(pg.outer_ratio))
    msg << "pg.outer_ratio must be a finite number > 0 (got " << pg.outer_ratio << ")";
  else if (fb_newton.warmup_sweeps < 0)
    msg << "fb_newton.warmup_sweeps must be >= 0 (got " << fb_newton.warmup_sweeps << ")";
  else if (!(fb_newton.regularization >= 0.0) || !std::isfinite(fb_newton.regularization))
    msg << "fb_newton.regularization must be a finite number >= 0 (got " << fb_newton.regularization << ")";
  else if (!(fb_newton.max_regularization >= fb_newton.regularization) || !std::isfinite(fb_newton.max_regularization))
    msg << "fb_newton.max_regularization must be a finite number >= fb_newton.regularization (got "
        << fb_newton.max_regularization << ")";
  else if (fb_newton.regularization_increases < 0)
    msg << "fb_newton.regularization_increases must be >= 0 (got " << fb_newton.regularization_increases << ")";
  else if (fb_newton.max_line_search < 1)
    msg << "fb_newton.max_line_search must be >= 1 (got " << fb_newton.max_line_search << ")";
  else if (!(fb_newton.armijo > 0.0 && fb_newton.armijo < 1.0))
    msg << "fb_newton.armijo must be in (0, 1) (got " << fb_newton.armijo << ")";
  else if (fb_newton.fallback_sweeps < 1)
    msg << "fb_newton.fallback_sweeps must be >= 1 (got " << fb_newton.fallback_sweeps << ")";
  else if (!warm_start.allFinite())
    msg << "warm_start contains a non-finite value";
  return msg.str();
}

std::string SolverOptions::validate(int problem_size) const {
  std::string base = validate();
  if (!base.empty()) return base;
  if (warm_start.size() != 0 && warm_start.size() != problem_size) {
    std::ostringstream msg;
    msg << "warm_start has " << warm_start.size() << " entries, the problem has " << problem_size;
    return msg.str();
  }
  return {};
}

}  // namespace nscd
