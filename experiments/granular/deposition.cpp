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

// The pile as it grows: the disks, a grid over them, the surface profile (highest top
// y + R of the disks over x bins of width R_min: a disk whose top lies far below the
// profile at its x is buried and supports nothing new) and the surface disks (those that
// may still support a new one).
class Pile {
 public:
  Pile(double width, double r_min, double r_max, int particles)
      : width_(width), r_max_(r_max), eps_(1e-12 * r_max), bins_(std::max(1, static_cast<int>(std::ceil(width / r_min)))),
        profile_(bins_, 0.0) {
    grid_.cell = 2.0 * r_max;
    grid_.width = width;
    grid_.nx = std::max(1, static_cast<int>(std::ceil(width / grid_.cell)));
    disks_.reserve(particles);
  }

  // The lowest position where a disk of radius R rests: on the floor (against a side
  // wall, touching a surface disk, or alone), against a side wall on a surface disk, or
  // on two surface disks; ties keep the first found.
  void resting_position(double R, double& best_x, double& best_y) const {
    best_x = 0.0;
    best_y = std::numeric_limits<double>::infinity();
    auto consider = [&](double x, double y, int s1, int s2) {
      if (y < best_y && fits(x, y, R, s1, s2)) {
        best_x = x;
        best_y = y;
      }
    };
    consider(R, R, -1, -1);
    consider(width_ - R, R, -1, -1);
    for (int i : surface_) {
      const DepositedDisk& a = disks_[i];
      // Against a side wall, resting on disk a.
      for (double x : {R, width_ - R}) {
        const double dx = x - a.x, s = R + a.radius;
        if (std::abs(dx) < s) consider(x, a.y + std::sqrt(s * s - dx * dx), i, -1);
      }
      // On the floor, touching disk a from either side.
      const double s = R + a.radius, dy = R - a.y;
      if (std::abs(dy) < s)
        for (double side : {-1.0, 1.0}) consider(a.x + side * std::sqrt(s * s - dy * dy), R, i, -1);
    }
    for (std::size_t p = 0; p < surface_.size(); ++p)
      for (std::size_t q = p + 1; q < surface_.size(); ++q) {
        double x = 0.0, y = 0.0;
        if (on_two(disks_[surface_[p]], disks_[surface_[q]], R, x, y)) consider(x, y, surface_[p], surface_[q]);
      }
  }

  // Adds disk n and drops the buried ones from the surface: their top is more than
  // 2 R_max below the surface profile over them.
  void add(int n, double x, double y, double R) {
    disks_.push_back({x, y, R});
    grid_.insert(n, x, y);
    for (int b = bin_of(x - R); b <= bin_of(x + R); ++b) profile_[b] = std::max(profile_[b], y + R);
    surface_.push_back(n);
    surface_.erase(std::remove_if(surface_.begin(), surface_.end(),
                                  [&](int k) {
                                    return disks_[k].y + disks_[k].radius <
                                           profile_at(disks_[k].x, disks_[k].radius) - 4.0 * r_max_;
                                  }),
                   surface_.end());
  }

  std::vector<DepositedDisk>& disks() { return disks_; }

 private:
  // Resting on disks a and b: the upper intersection of the circles of radii R + R_a and
  // R + R_b about their centres, stable only above and between its two supports (the
  // weight lies in the cone of the two contact normals; otherwise it would roll off).
  static bool on_two(const DepositedDisk& a, const DepositedDisk& b, double R, double& x, double& y) {
    const double dx = b.x - a.x, dy = b.y - a.y, d2 = dx * dx + dy * dy;
    const double ra = R + a.radius, rb = R + b.radius;
    if (d2 >= (ra + rb) * (ra + rb) || d2 <= (ra - rb) * (ra - rb)) return false;
    const double d = std::sqrt(d2);
    const double along = (ra * ra - rb * rb + d2) / (2.0 * d);
    const double h = std::sqrt(std::max(0.0, ra * ra - along * along));
    const double mx = a.x + along * dx / d, my = a.y + along * dy / d;
    // The two intersections; the upper one (larger y) is the resting position.
    const double x1 = mx - h * dy / d, y1 = my + h * dx / d;
    const double x2 = mx + h * dy / d, y2 = my - h * dx / d;
    x = y1 >= y2 ? x1 : x2;
    y = y1 >= y2 ? y1 : y2;
    return !(x < std::min(a.x, b.x) || x > std::max(a.x, b.x) || y <= a.y || y <= b.y);
  }

  bool fits(double x, double y, double R, int skip1, int skip2) const {
    if (x < R - eps_ || x > width_ - R + eps_ || y < R - eps_) return false;
    bool ok = true;
    grid_.around(x, y, [&](int k) {
      if (!ok || k == skip1 || k == skip2) return;
      const double dx = x - disks_[k].x, dy = y - disks_[k].y, s = R + disks_[k].radius - eps_;
      if (dx * dx + dy * dy < s * s) ok = false;
    });
    return ok;
  }

  int bin_of(double x) const { return std::clamp(static_cast<int>(x / width_ * bins_), 0, bins_ - 1); }
  double profile_at(double x, double half) const {
    double h = 0.0;
    for (int b = bin_of(x - half); b <= bin_of(x + half); ++b) h = std::max(h, profile_[b]);
    return h;
  }

  double width_, r_max_, eps_;
  int bins_;
  std::vector<double> profile_;
  Grid grid_;
  std::vector<DepositedDisk> disks_;
  std::vector<int> surface_;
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

  Pile pile(width, o.r_min, r_max, o.particles);
  for (int n = 0; n < o.particles; ++n) {
    double x = 0.0, y = 0.0;
    pile.resting_position(radii[n], x, y);
    if (!std::isfinite(y)) throw std::logic_error("deposition: no free position found");
    pile.add(n, x, y, radii[n]);
  }
  return std::move(pile.disks());
}

}  // namespace nscd
