#include "contact/bodies.hpp"

#include <cmath>

namespace nscd {

MassProperties shape_mass_properties(double r, double half_length) {
  constexpr double pi = 3.14159265358979323846;
  const double L = 2.0 * half_length;
  // Rectangle L x 2r centred at the origin: area 2 r L, polar moment A (L^2 + (2r)^2) / 12.
  const double rect_area = 2.0 * r * L;
  const double rect_polar = rect_area * (L * L + 4.0 * r * r) / 12.0;
  // Two half-disks of radius r with their flat sides at x = +-L/2. A half-disk's centroid
  // lies 4 r / (3 pi) from its flat side; its polar moment about the centre of its flat
  // side is (pi r^2 / 2) r^2 / 2. Parallel axis to the centroid, then to the origin:
  const double half_area = 0.5 * pi * r * r;
  const double e = 4.0 * r / (3.0 * pi);
  const double half_polar_flat = half_area * r * r / 2.0;
  const double half_polar_centroid = half_polar_flat - half_area * e * e;
  const double d = half_length + e;  // centroid distance from the origin
  const double caps_polar = 2.0 * (half_polar_centroid + half_area * d * d);
  return {rect_area + 2.0 * half_area, rect_polar + caps_polar};
}

namespace {

int push_body(Bodies& b, ShapeKind shape, double x, double y, double theta, double radius, double half_length,
              double mass, double inertia, int material) {
  b.x.push_back(x);
  b.y.push_back(y);
  b.theta.push_back(theta);
  b.vx.push_back(0.0);
  b.vy.push_back(0.0);
  b.omega.push_back(0.0);
  b.shape.push_back(shape);
  b.radius.push_back(radius);
  b.half_length.push_back(half_length);
  b.mass.push_back(mass);
  b.inertia.push_back(inertia);
  b.material.push_back(material);
  b.control.push_back({DofControl::free, DofControl::free, DofControl::free});
  b.dof_value.push_back({0.0, 0.0, 0.0});
  b.damping.push_back({0.0, 0.0, 0.0});
  return b.size() - 1;
}

}  // namespace

int Bodies::add_disk(double x0, double y0, double r, double density, int mat) {
  const MassProperties m = shape_mass_properties(r, 0.0);
  return push_body(*this, ShapeKind::disk, x0, y0, 0.0, r, 0.0, density * m.area, density * m.polar_moment, mat);
}

int Bodies::add_rcr(double x0, double y0, double th, double cap_radius, double hl, double density, int mat) {
  const MassProperties m = shape_mass_properties(cap_radius, hl);
  return push_body(*this, hl > 0.0 ? ShapeKind::rcr : ShapeKind::disk, x0, y0, th, cap_radius, hl, density * m.area,
                   density * m.polar_moment, mat);
}

int Bodies::add_wall(double x0, double y0, double x1, double y1, double thickness, double wall_mass, int mat) {
  const double hl = 0.5 * std::hypot(x1 - x0, y1 - y0);
  const double th = std::atan2(y1 - y0, x1 - x0);
  // Inertia of a thin bar of that length (only used if the rotation is ever made free).
  const double inertia = wall_mass * (4.0 * hl * hl) / 12.0;
  const int k = push_body(*this, ShapeKind::wall, 0.5 * (x0 + x1), 0.5 * (y0 + y1), th, 0.5 * thickness, hl,
                          wall_mass, inertia, mat);
  control[k] = {DofControl::velocity, DofControl::velocity, DofControl::velocity};
  return k;
}

double kinetic_energy(const Bodies& b) {
  double e = 0.0;
  for (int k = 0; k < b.size(); ++k)
    if (b.shape[k] != ShapeKind::wall)
      e += 0.5 * b.mass[k] * (b.vx[k] * b.vx[k] + b.vy[k] * b.vy[k]) + 0.5 * b.inertia[k] * b.omega[k] * b.omega[k];
  return e;
}

}  // namespace nscd
