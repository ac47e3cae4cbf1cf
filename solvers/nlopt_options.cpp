// The nlopt backend's options: part of nscd::core with the other backends' options
// (SolverOptions::nlopt), checked here without NLopt; the backend itself is the
// nscd::nlopt library (solvers/nlopt_tresca.cpp).
#include "solvers/nlopt_options.hpp"

#include <cmath>
#include <sstream>

namespace nscd {

std::string NloptOptions::validate() const {
  const NloptOptions& nlopt = *this;  // the messages name the options as SolverOptions holds them
  std::ostringstream msg;
  if (!(nlopt.xtol_rel >= 0.0) || !(nlopt.ftol_rel >= 0.0))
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
  return msg.str();
}

}  // namespace nscd
