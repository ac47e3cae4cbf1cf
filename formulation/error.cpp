#include "formulation/error.hpp"

#include "formulation/cone.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace nscd {

namespace {

template <int D>
NaturalMap natural_map_fixed(const Vector& mu, const Vector& r, const Vector& u) {
  NaturalMap out;
  const int nc = static_cast<int>(mu.size());
  for (int a = 0; a < nc; ++a) {
    const double* ra = r.data() + D * a;
    const double* ua = u.data() + D * a;
    double ut = (D == 1) ? 0.0 : (D == 2) ? std::abs(ua[1]) : std::hypot(ua[1], ua[D - 1]);
    // z = r - (u + s), s = (mu ||u_T||, 0, ...)
    double z[D];
    z[0] = ra[0] - (ua[0] + mu[a] * ut);
    for (int k = 1; k < D; ++k) z[k] = ra[k] - ua[k];
    friction_cone_projection<D>(z, mu[a]);
    double sq = 0.0;
    for (int k = 0; k < D; ++k) {
      const double fk = ra[k] - z[k];
      sq += fk * fk;
    }
    out.squared_norm += sq;
    out.max_contact = std::max(out.max_contact, std::sqrt(sq));
  }
  return out;
}

double normalise(double norm_f, double denominator) {
  return denominator < std::numeric_limits<double>::epsilon() ? norm_f : norm_f / denominator;
}

}  // namespace

NaturalMap natural_map_residual(int d, const Vector& mu, const Vector& r, const Vector& u) {
  if (d == 1) return natural_map_fixed<1>(mu, r, u);
  return d == 2 ? natural_map_fixed<2>(mu, r, u) : natural_map_fixed<3>(mu, r, u);
}

Vector local_velocities(const LocalProblem& problem, const Vector& r) {
  if (problem.W.rows() == 0 && !problem.factors.empty()) {
    const Vector v = problem.factors.G * r;
    return problem.factors.H.transpose() * v + problem.q;
  }
  return problem.W * r + problem.q;
}

ErrorMeasure local_error(const LocalProblem& problem, const Vector& r) {
  const Vector u = local_velocities(problem, r);
  return local_error(problem, r, u);
}

ErrorMeasure local_error(const LocalProblem& problem, const Vector& r, const Vector& u) {
  const NaturalMap f = natural_map_residual(problem.dimension, problem.mu, r, u);
  ErrorMeasure out;
  const double denominator = std::max({problem.q.norm(), r.norm(), u.norm()});
  out.error = normalise(std::sqrt(f.squared_norm), denominator);
  out.max_contact = f.max_contact;
  return out;
}

ErrorMeasure global_error(const GlobalProblem& problem, const Vector& q_reduced,
                          const Vector& r, const Vector& v) {
  const Vector u = problem.H.transpose() * v + problem.w;
  const NaturalMap f = natural_map_residual(problem.dimension, problem.mu, r, u);
  ErrorMeasure out;
  const double denominator = std::max({q_reduced.norm(), r.norm(), u.norm()});
  out.error = normalise(std::sqrt(f.squared_norm), denominator);
  out.max_contact = f.max_contact;
  const Vector equation = problem.M * v - problem.H * r - problem.f;
  out.equation_residual = normalise(equation.norm(), problem.f.norm());
  return out;
}

}  // namespace nscd
