#include "experiments/granular/deposition.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

namespace nscd {

std::vector<double> polydisperse_radii(int count, double r_min, double r_max, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<double> radii(count);
  const double a = 1.0 / r_min, b = 1.0 / r_max;
  for (double& r : radii) r = 1.0 / (a - U(rng) * (a - b));
  return radii;
}

namespace {

// Uniform grid over the pile for overlap queries (cell = 2 R_max).
struct Grid {
  double cell = 1.0, width = 1.0;
  int nx = 1;
  std::vector<std::vector<int>> rows;  // rows[iy * nx + ix]: disks whose centre is in the cell
  void insert(int k, double x, double y) {
    const int ix = std::clamp(static_cast<int>(x / cell), 0, nx - 1);
    const int iy = std::max(0, static_cast<int>(y / cell));
    if (static_cast<int>(rows.size()) <= (iy + 1) * nx) rows.resize((iy + 2) * nx);
    rows[iy * nx + ix].push_back(k);
  }
  template <class F>
  void around(double x, double y, F&& f) const {
    const int ix = std::clamp(static_cast<int>(x / cell), 0, nx - 1);
    const int iy = std::max(0, static_cast<int>(y / cell));
    for (int jy = std::max(0, iy - 1); jy <= iy + 1; ++jy)
      for (int jx = std::max(0, ix - 1); jx <= std::min(nx - 1, ix + 1); ++jx) {
        const std::size_t c = static_cast<std::size_t>(jy) * nx + jx;
        if (c < rows.size())
          for (int k : rows[c]) f(k);
      }
  }
};

}  // namespace

std::vector<DepositedDisk> deposit_disks(const DepositionOptions& o, double* width_used) {
  if (o.particles <= 0) throw std::invalid_argument("deposition: particles must be > 0 (got " + std::to_string(o.particles) + ")");
  if (!(o.r_min > 0.0)) throw std::invalid_argument("deposition: r_min must be > 0");
  if (!(o.r_max_ratio >= 1.0)) throw std::invalid_argument("deposition: r_max_ratio must be >= 1");
  if (!(o.width >= 0.0)) throw std::invalid_argument("deposition: width must be >= 0");
  const double r_max = o.r_min * o.r_max_ratio;
  const std::vector<double> radii = polydisperse_radii(o.particles, o.r_min, r_max, o.seed);
  double mean = 0.0;
  for (double r : radii) mean += r;
  mean /= radii.size();
  const double width = o.width > 0.0 ? o.width : std::max(2.0 * r_max * 1.0001, std::sqrt(double(o.particles)) * 2.0 * mean);
  if (width < 2.0 * r_max) throw std::invalid_argument("deposition: width is smaller than the largest particle");
  if (width_used) *width_used = width;

  Grid grid;
  grid.cell = 2.0 * r_max;
  grid.width = width;
  grid.nx = std::max(1, static_cast<int>(std::ceil(width / grid.cell)));
  // Surface profile: highest top (y + R) of the disks over x bins of width R_min. A disk
  // whose top lies far below the profile at its x is buried and supports nothing new.
  const int bins = std::max(1, static_cast<int>(std::ceil(width / o.r_min)));
  std::vector<double> profile(bins, 0.0);
  auto bin_of = [&](double x) { return std::clamp(static_cast<int>(x / width * bins), 0, bins - 1); };
  auto profile_at = [&](double x, double half) {
    double h = 0.0;
    for (int b = bin_of(x - half); b <= bin_of(x + half); ++b) h = std::max(h, profile[b]);
    return h;
  };

  std::vector<DepositedDisk> disks;
  disks.reserve(o.particles);
  std::vector<int> surface;  // disks that may still support a new one
  const double eps = 1e-12 * r_max;

  auto fits = [&](double x, double y, double R, int skip1, int skip2) {
    if (x < R - eps || x > width - R + eps || y < R - eps) return false;
    bool ok = true;
    grid.around(x, y, [&](int k) {
      if (!ok || k == skip1 || k == skip2) return;
      const double dx = x - disks[k].x, dy = y - disks[k].y, s = R + disks[k].radius - eps;
      if (dx * dx + dy * dy < s * s) ok = false;
    });
    return ok;
  };

  for (int n = 0; n < o.particles; ++n) {
    const double R = radii[n];
    double best_x = 0.0, best_y = std::numeric_limits<double>::infinity();
    auto consider = [&](double x, double y, int s1, int s2) {
      if (y < best_y && fits(x, y, R, s1, s2)) {
        best_x = x;
        best_y = y;
      }
    };
    // On the floor: against a side wall, or touching one surface disk, or alone.
    consider(R, R, -1, -1);
    consider(width - R, R, -1, -1);
    for (int i : surface) {
      const DepositedDisk& a = disks[i];
      // Against a side wall, resting on disk a.
      for (double x : {R, width - R}) {
        const double dx = x - a.x, s = R + a.radius;
        if (std::abs(dx) < s) consider(x, a.y + std::sqrt(s * s - dx * dx), i, -1);
      }
      // On the floor, touching disk a from either side.
      const double s = R + a.radius, dy = R - a.y;
      if (std::abs(dy) < s)
        for (double side : {-1.0, 1.0}) consider(a.x + side * std::sqrt(s * s - dy * dy), R, i, -1);
    }
    // Resting on two surface disks: the upper intersection of the circles of radii
    // R + R_a and R + R_b about their centres.
    for (std::size_t p = 0; p < surface.size(); ++p) {
      const DepositedDisk& a = disks[surface[p]];
      for (std::size_t q = p + 1; q < surface.size(); ++q) {
        const DepositedDisk& b = disks[surface[q]];
        const double dx = b.x - a.x, dy = b.y - a.y, d2 = dx * dx + dy * dy;
        const double ra = R + a.radius, rb = R + b.radius;
        if (d2 >= (ra + rb) * (ra + rb) || d2 <= (ra - rb) * (ra - rb)) continue;
        const double d = std::sqrt(d2);
        const double along = (ra * ra - rb * rb + d2) / (2.0 * d);
        const double h = std::sqrt(std::max(0.0, ra * ra - along * along));
        const double mx = a.x + along * dx / d, my = a.y + along * dy / d;
        // The two intersections; the upper one (larger y) is the resting position.
        const double x1 = mx - h * dy / d, y1 = my + h * dx / d;
        const double x2 = mx + h * dy / d, y2 = my - h * dx / d;
        const double x = y1 >= y2 ? x1 : x2, y = y1 >= y2 ? y1 : y2;
        // Stable only above and between its two supports (the weight lies in the cone
        // of the two contact normals; otherwise it would roll off).
        if (x < std::min(a.x, b.x) || x > std::max(a.x, b.x) || y <= a.y || y <= b.y) continue;
        consider(x, y, surface[p], surface[q]);
      }
    }
    if (!std::isfinite(best_y)) throw std::logic_error("deposition: no free position found");
    disks.push_back({best_x, best_y, R});
    grid.insert(n, best_x, best_y);
    for (int b = bin_of(best_x - R); b <= bin_of(best_x + R); ++b) profile[b] = std::max(profile[b], best_y + R);
    surface.push_back(n);
    // Drop buried disks: their top is more than 2 R_max below the surface profile over them.
    surface.erase(std::remove_if(surface.begin(), surface.end(),
                                 [&](int k) {
                                   return disks[k].y + disks[k].radius <
                                          profile_at(disks[k].x, disks[k].radius) - 4.0 * r_max;
                                 }),
                  surface.end());
  }
  return disks;
}

}  // namespace nscd
