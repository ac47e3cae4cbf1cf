#include "formulation/error.hpp"

#include "formulation/cone.hpp"
#include "formulation/lanes.hpp"
#include "formulation/parallel.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

namespace nscd {

namespace {

// ||F_a||^2 of contact a (formulation.md §4).
template <int D>
double natural_map_contact(const double* ra, const double* ua, double mu) {
  double ut = (D == 1) ? 0.0 : (D == 2) ? std::abs(ua[1]) : std::hypot(ua[1], ua[D - 1]);
  // z = r - (u + s), s = (mu ||u_T||, 0, ...)
  double z[D];
  z[0] = ra[0] - (ua[0] + mu * ut);
  for (int k = 1; k < D; ++k) z[k] = ra[k] - ua[k];
  friction_cone_projection<D>(z, mu);
  double sq = 0.0;
  for (int k = 0; k < D; ++k) {
    const double fk = ra[k] - z[k];
    sq += fk * fk;
  }
  return sq;
}

// Two contacts of a 2D problem at a time, without a branch: SSE2 lanes (baseline x86-64)
// through GCC's vector extensions. Lane k holds contact a + k (normal and tangential
// parts deinterleaved), each of the projection's three cases is computed and the right
// one selected, so that a contact costs no mispredicted branch (open, sticking and
// sliding contacts alternate at random in a packing). The same operations as
// natural_map_contact<2> and friction_cone_projection<2> in every lane: the same bits.
inline Lanes abs_lanes(Lanes x) {  // clears the sign bit, as std::abs
  LaneMask bits;
  std::memcpy(&bits, &x, sizeof x);
  bits &= LaneMask{0x7fffffffffffffffLL, 0x7fffffffffffffffLL};
  std::memcpy(&x, &bits, sizeof x);
  return x;
}

// ||F_a||^2 of contacts a and a + 1 (formulation.md §4), lane by lane.
inline Lanes natural_map_pair_2d(const double* r, const double* u, const double* mu) {
  const LaneMask even = {0, 2}, odd = {1, 3};
  const Lanes r0 = load_lanes(r), r1 = load_lanes(r + 2), u0 = load_lanes(u), u1 = load_lanes(u + 2);
  const Lanes rn = __builtin_shuffle(r0, r1, even), rt = __builtin_shuffle(r0, r1, odd);
  const Lanes un = __builtin_shuffle(u0, u1, even), ut = __builtin_shuffle(u0, u1, odd);
  const Lanes m = load_lanes(mu);
  // z = r - (u + s), s = (mu |u_T|, 0)
  const Lanes zn = rn - (un + m * abs_lanes(ut));
  const Lanes zt = rt - ut;
  // Its projection on K (cone.hpp): 0 where mu t <= -z_N, z where t <= mu z_N, else
  // (a, z_T mu a / t), a = (z_N + mu t) / (1 + mu^2).
  const Lanes t = abs_lanes(zt);
  const LaneMask to_zero = m * t <= -zn;
  const LaneMask inside = t <= m * zn;
  const Lanes a = (zn + m * t) / (1.0 + m * m);
  const Lanes scale = m * a / t;  // inf or NaN where t = 0: not selected (t = 0 is a case above)
  const Lanes zero = {0.0, 0.0};
  const Lanes pn = to_zero ? zero : inside ? zn : a;
  const Lanes pt = to_zero ? zero : inside ? zt : zt * scale;
  const Lanes fn = rn - pn, ft = rt - pt;
  return fn * fn + ft * ft;
}

// Blocks of kSumBlock contacts, each summed left to right, the block sums added in
// block order (formulation/parallel.hpp): the same bits on any number of threads.
template <int D>
NaturalMap natural_map_fixed(const Vector& mu, const Vector& r, const Vector& u, int threads) {
  const int nc = static_cast<int>(mu.size());
  const int blocks = std::max(1, (nc + kSumBlock - 1) / kSumBlock);
  struct Partial {
    double squared_norm = 0.0, max_contact = 0.0;
  };
  Partial small[256];  // up to 524288 contacts without an allocation
  std::vector<Partial> large;
  Partial* partial = small;
  if (blocks > 256) {
    large.resize(blocks);
    partial = large.data();
  }
  const double* rp = r.data();
  const double* up = u.data();
  const double* mp = mu.data();
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1 && blocks > 1)
  for (int b = 0; b < blocks; ++b) {
    Partial p;
    const int end = std::min(nc, (b + 1) * kSumBlock);
    int a = b * kSumBlock;
    if constexpr (D == 2) {
      Lanes largest = {0.0, 0.0};
      for (; a + 2 <= end; a += 2) {
        const Lanes sq = natural_map_pair_2d(rp + 2 * a, up + 2 * a, mp + a);
        p.squared_norm += sq[0];  // in contact order, as below
        p.squared_norm += sq[1];
        largest = largest < sq ? sq : largest;  // std::max per lane (a NaN is skipped, as there)
      }
      p.max_contact = std::max(largest[0], largest[1]);
    }
    for (; a < end; ++a) {
      const double sq = natural_map_contact<D>(rp + D * a, up + D * a, mp[a]);
      p.squared_norm += sq;
      p.max_contact = std::max(p.max_contact, sq);  // the largest ||F_a||^2; its root below
    }
    p.max_contact = std::sqrt(p.max_contact);  // sqrt is monotone and exact: the same max as per contact
    partial[b] = p;
  }
  NaturalMap out;
  for (int b = 0; b < blocks; ++b) {
    out.squared_norm += partial[b].squared_norm;
    out.max_contact = std::max(out.max_contact, partial[b].max_contact);
  }
  return out;
}

double normalise(double norm_f, double denominator) {
  return denominator < std::numeric_limits<double>::epsilon() ? norm_f : norm_f / denominator;
}

}  // namespace

NaturalMap natural_map_residual(int d, const Vector& mu, const Vector& r, const Vector& u, int threads) {
  threads = thread_count(threads);
  if (d == 1) return natural_map_fixed<1>(mu, r, u, threads);
  return d == 2 ? natural_map_fixed<2>(mu, r, u, threads) : natural_map_fixed<3>(mu, r, u, threads);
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

ErrorMeasure local_error(const LocalProblem& problem, const Vector& r, const Vector& u, int threads) {
  const NaturalMap f = natural_map_residual(problem.dimension, problem.mu, r, u, threads);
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
