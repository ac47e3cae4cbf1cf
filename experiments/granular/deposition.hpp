#pragma once
// Sample preparation of Azema & Radjai (2010), section II.C: polydisperse disks
// placed one by one, each at the lowest free position on the surface of the pile,
// resting on two particles below (or on a particle and a side wall, or on the
// floor): a geometric, layer-by-layer deposition with no dynamics. For eta > 0 each
// disk then becomes the circumscribed circle of a rounded-cap rectangle with a
// random orientation.

#include <cstdint>
#include <vector>

namespace nscd {

struct DepositionOptions {
  int particles = 500;            // number of particles (> 0)
  double r_min = 1e-3;            // smallest circumscribed radius R (m, > 0)
  double r_max_ratio = 3.0;       // R_max / R_min (>= 1)
  double width = 0.0;             // box width l0 (m); 0 = sqrt(N) * 2 <R> (a roughly square pile)
  std::uint64_t seed = 1;         // sizes, order and orientations are deterministic given the seed
};

struct DepositedDisk {
  double x, y, radius;  // centre (m) and circumscribed radius R (m); floor at y = 0, walls at x = 0, width
};

// Circumscribed radii uniform in [r_min, r_max] by particle volume fraction: equal
// total area per size class, i.e. number density n(R) ~ R^-2 on [r_min, r_max].
// Sampled by the inverse CDF R = 1 / (1/r_min - u (1/r_min - 1/r_max)), in random order.
std::vector<double> polydisperse_radii(int count, double r_min, double r_max, std::uint64_t seed);

// The deposition. Throws std::invalid_argument on bad options.
std::vector<DepositedDisk> deposit_disks(const DepositionOptions& options, double* width_used = nullptr);

// RCR inscribed in a disk of radius R with elongation eta (formulation.md §6):
// R' = (1 - eta) R, half length L/2 = eta R.
inline double rcr_cap_radius(double R, double eta) { return (1.0 - eta) * R; }
inline double rcr_half_length(double R, double eta) { return eta * R; }

}  // namespace nscd
