// The granular-like lattice problems of the zoo (zoo.hpp).

#include "formulation/delassus.hpp"
#include "formulation/zoo/zoo.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace nscd::zoo {

namespace {

// The lattice of granular_lattice with body forces force_scale U(-1, 1) per DOF and
// w_N = -closing_speed at every contact.
LocalProblem lattice(int bodies, std::uint64_t seed, double force_scale, double closing_speed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.02, 0.02), U(-1.0, 1.0);
  const int nx = std::max(2, static_cast<int>(std::sqrt(bodies)));
  std::vector<double> x, y;
  for (int k = 0; k < bodies; ++k) {
    const int i = k % nx, j = k / nx;
    x.push_back(i + 0.5 * (j % 2) + jitter(rng));
    y.push_back(j * 0.8660254 + jitter(rng));
  }
  std::vector<Eigen::Triplet<double>> h;
  int nc = 0;
  auto add_contact = [&](int a, int b, double nxv, double nyv, double cxa, double cya, double cxb, double cyb) {
    const double tx = -nyv, ty = nxv;
    // u = H^T v with v_i = (vx, vy, omega): rows of H for body a (+) and b (-).
    auto body = [&](int body_index, double sign, double rx, double ry) {
      const int d0 = 3 * body_index;
      h.emplace_back(d0, 2 * nc, sign * nxv);
      h.emplace_back(d0 + 1, 2 * nc, sign * nyv);
      h.emplace_back(d0 + 2, 2 * nc, sign * (rx * nyv - ry * nxv));
      h.emplace_back(d0, 2 * nc + 1, sign * tx);
      h.emplace_back(d0 + 1, 2 * nc + 1, sign * ty);
      h.emplace_back(d0 + 2, 2 * nc + 1, sign * (rx * ty - ry * tx));
    };
    body(a, 1.0, cxa, cya);
    if (b >= 0) body(b, -1.0, cxb, cyb);
    ++nc;
  };
  for (int a = 0; a < bodies; ++a) {
    for (int b = std::max(0, a - 2 * nx - 2); b < a; ++b) {  // lattice neighbours only
      const double dx = x[a] - x[b], dy = y[a] - y[b], d = std::hypot(dx, dy);
      if (d < 1.05) add_contact(a, b, dx / d, dy / d, -0.5 * dx / d, -0.5 * dy / d, 0.5 * dx / d, 0.5 * dy / d);
    }
    if (y[a] < 0.5) add_contact(a, -1, 0.0, 1.0, 0.0, -0.5, 0.0, 0.0);
  }
  SparseMatrix H(3 * bodies, 2 * nc), M(3 * bodies, 3 * bodies);
  H.setFromTriplets(h.begin(), h.end());
  std::vector<Eigen::Triplet<double>> m;
  for (int a = 0; a < bodies; ++a) {
    m.emplace_back(3 * a, 3 * a, 1.0);
    m.emplace_back(3 * a + 1, 3 * a + 1, 1.0);
    m.emplace_back(3 * a + 2, 3 * a + 2, 0.125);  // disk of radius 1/2: m r^2 / 2
  }
  M.setFromTriplets(m.begin(), m.end());
  DelassusAssembler assembler;
  LocalProblem p;
  p.dimension = 2;
  p.mu = Vector::Constant(nc, 0.5);
  Vector f(3 * bodies), w = Vector::Zero(2 * nc);
  for (int k = 0; k < 3 * bodies; ++k) f[k] = force_scale * U(rng);
  if (closing_speed != 0.0)
    for (int a = 0; a < nc; ++a) w[2 * a] = -closing_speed;
  if (!assembler.factorize(M) || !assembler.assemble(H, f, w, p.W, p.q) || !assembler.factor(H, p.factors))
    throw std::runtime_error("assembly failed: " + assembler.message());
  return p;
}

}  // namespace

LocalProblem granular_lattice(int bodies, std::uint64_t seed) { return lattice(bodies, seed, 1.0, 0.0); }

LocalProblem pressed_lattice(int bodies, std::uint64_t seed) { return lattice(bodies, seed, 0.1, 1.0); }

}  // namespace nscd::zoo
