// The drop scene (drop.hpp).

#include "experiments/granular/drop.hpp"

#include "contact/stepper.hpp"
#include "experiments/granular/deposition.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

namespace nscd {

namespace {

constexpr double kPi = 3.14159265358979323846;

}  // namespace

DropScene build_drop_scene(const DropParameters& p) {
  if (p.particles < 1) throw std::invalid_argument("particles must be >= 1");
  if (!(p.eta >= 0.0 && p.eta < 1.0)) throw std::invalid_argument("eta must be in [0, 1)");
  if (!(p.r_min > 0.0) || !(p.r_max_ratio >= 1.0) || !(p.density > 0.0))
    throw std::invalid_argument("r_min and density must be > 0 and r_max_ratio >= 1");
  const double r_min = p.r_min, r_max = p.r_min * p.r_max_ratio;
  const std::vector<double> radii = polydisperse_radii(p.particles, r_min, r_max, p.seed);

  // Box width: the settled pile about 0.8 times as high as wide at solid fraction 0.8.
  double area = 0.0;
  for (double R : radii) {
    const double rc = rcr_cap_radius(R, p.eta), hl = rcr_half_length(R, p.eta);
    area += kPi * rc * rc + 4.0 * rc * hl;
  }
  const double width = std::max(std::sqrt(area / (0.8 * 0.8)), 2.0 * r_max + 2.0 * r_min);

  // Rows of circumscribed circles, bottom up: a random gap in [0.1, 0.8] r_min before each
  // circle, a random vertical offset inside the row's band of height 2 r_max; rows
  // 0.4 r_min apart. No circle overlaps another or a wall.
  std::mt19937_64 rng(p.seed * 6364136223846793005ULL + 1442695040888963407ULL);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double pitch = 2.0 * r_max + 0.4 * r_min;
  DropScene scene;
  Bodies& b = scene.bodies;
  double row_base = 0.5 * r_min, cursor = 0.0, top = 0.0;
  for (double R : radii) {
    double gap = r_min * (0.1 + 0.7 * unit(rng));
    if (cursor + gap + 2.0 * R + 0.1 * r_min > width) {
      row_base += pitch;
      cursor = 0.0;
      gap = r_min * (0.1 + 0.7 * unit(rng));
    }
    const double x = cursor + gap + R;
    const double y = row_base + r_max + (2.0 * unit(rng) - 1.0) * 0.95 * (r_max - R);
    cursor = x + R;
    top = std::max(top, y + R);
    const double theta = kPi * unit(rng);
    if (p.eta > 0.0)
      b.add_rcr(x, y, theta, rcr_cap_radius(R, p.eta), rcr_half_length(R, p.eta), p.density, 0);
    else
      b.add_disk(x, y, R, p.density, 0);
  }
  const double t = 2.0 * r_min;  // wall thickness
  scene.width = width;
  scene.wall_height = top + 2.0 * r_max;
  scene.floor = b.add_wall(-t, -0.5 * t, width + t, -0.5 * t, t, 1.0, 1);
  scene.left = b.add_wall(-0.5 * t, -t, -0.5 * t, scene.wall_height, t, 1.0, 1);
  scene.right = b.add_wall(width + 0.5 * t, -t, width + 0.5 * t, scene.wall_height, t, 1.0, 1);
  return scene;
}

StepOptions drop_step_options(const DropParameters& p) {
  StepOptions o;
  o.time_step = p.time_step;
  o.theta = 0.5;
  o.gravity = {0.0, -kDropGravity};
  o.gravity_on = true;
  o.detection.alert_distance = p.alert_fraction * p.r_min;
  o.detection.verlet_skin = p.verlet_skin_fraction * p.r_min;
  o.overlap_correction = p.overlap_correction;
  o.solver = p.solver;
  o.solver_options.tolerance = p.tolerance;
  o.solver_options.max_iterations = p.max_iterations;
  // check_every and nsgs.skip_after: the engine's (time_stepping_solver_options).
  o.friction.set(0, 0, p.mu);
  o.friction.set(0, 1, p.wall_mu);
  o.friction.set(1, 1, 0.0);
  return o;
}

}  // namespace nscd
