#pragma once
// Rigid bodies of a 2D scene as flat arrays (MuJoCo mjdata style): body b's data
// is entry b of every array. Hot state (positions, velocities) apart from cold
// data (shape, mass, controls). Units: SI (m, kg, s, rad) or any consistent set.
//
// Shapes (formulation.md §6):
//   disk   radius R'                                     (half_length = 0)
//   rcr    rounded-cap rectangle: core segment of length L = 2 half_length along the
//          body's axis (cos theta, sin theta), swept by a disk of radius R'
//   wall   a straight segment of length 2 half_length with thickness 2 radius (an rcr
//          with flat ends in spirit; contacts see a segment swept by `radius`)

#include <array>
#include <cstdint>
#include <vector>

#pragma GCC visibility push(default)  // the public API (built with -fvisibility=hidden)
namespace nscd {

enum class ShapeKind : std::uint8_t { disk, rcr, wall };

// Boundary condition of one degree of freedom (x, y or theta) of a body.
enum class DofControl : std::uint8_t {
  free,      // unknown of the dynamics; `dof_value` is an external force added to it (N, or N m)
  velocity,  // imposed velocity `dof_value` (m/s or rad/s); fixed = velocity 0. Not an unknown.
};

struct Bodies {
  // --- hot state, one entry per body ---
  std::vector<double> x, y;        // centre of mass position (m)
  std::vector<double> theta;       // orientation (rad): core axis along (cos theta, sin theta)
  std::vector<double> vx, vy;      // velocity of the centre of mass (m/s)
  std::vector<double> omega;       // angular velocity (rad/s)

  // --- cold data ---
  std::vector<ShapeKind> shape;
  std::vector<double> radius;       // R': disk radius, RCR cap radius, wall half thickness (m)
  std::vector<double> half_length;  // L/2: half length of the core segment (m); 0 for disks
  std::vector<double> mass;         // kg (> 0 for bodies with a free DOF)
  std::vector<double> inertia;      // moment of inertia about the centre of mass (kg m^2)
  std::vector<int> material;        // material group, indexes the friction table
  std::vector<std::array<DofControl, 3>> control;  // per DOF (x, y, theta)
  std::vector<std::array<double, 3>> dof_value;    // imposed velocity, or external force on a free DOF
  // Viscous damping c >= 0 of a free DOF (N s/m, or N m s for theta; 0: none): the force
  // -c v joins dof_value, implicit in the step (formulation.md §1, "a damped DOF"). A
  // dashpot towards a velocity v_ref is c with dof_value += c v_ref.
  std::vector<std::array<double, 3>> damping;

  int size() const { return static_cast<int>(x.size()); }

  // Appends a body; returns its index. Mass and inertia from `density` (kg/m^2) and the
  // exact area / polar moment of the shape (see shape_mass_properties).
  int add_disk(double x, double y, double radius, double density, int material = 0);
  int add_rcr(double x, double y, double theta, double cap_radius, double half_length, double density,
              int material = 0);
  // A wall from (x0, y0) to (x1, y1) with the given thickness; all DOFs fixed (velocity 0).
  // Its mass (kg) matters only if a DOF is later made free (a wall pushed by a force).
  int add_wall(double x0, double y0, double x1, double y1, double thickness, double mass = 1.0,
               int material = 1);
};

// Area (m^2) and polar moment of inertia per unit density (m^4) about the centroid
// of a rounded-cap rectangle with cap radius r and core length L = 2 half_length:
// rectangle L x 2r plus two half-disks (formulation.md §6), parallel-axis terms exact.
// half_length = 0 gives the disk (pi r^2, pi r^4 / 2).
struct MassProperties {
  double area;
  double polar_moment;  // integral of |x - c|^2 dA
};
MassProperties shape_mass_properties(double cap_radius, double half_length);

// Kinetic energy (J) of the bodies other than walls: sum of m |v|^2 / 2 + I omega^2 / 2.
double kinetic_energy(const Bodies& bodies);

}  // namespace nscd
#pragma GCC visibility pop
