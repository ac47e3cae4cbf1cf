#pragma once
// The drop scene: rounded-cap rectangles dropped into an open box (floor and two side
// walls, fixed) under gravity, stepped with the Moreau-Jean scheme until they settle
// into a pile (the command: experiments/cli/drop_command.hpp).
//
// Sample: N circumscribed radii R in [r_min, r_max_ratio r_min] with equal area per
// size class (polydisperse_radii, as the biaxial test), each particle the RCR inscribed
// in its circle (R' = (1 - eta) R, L/2 = eta R) with a random orientation, placed in
// rows above the floor with random gaps and vertical offsets: the circles do not
// overlap each other or the walls. Box width: a settled pile about 0.8 times as high
// as wide (solid fraction 0.8 assumed). All random draws come from the seed.


#include "contact/bodies.hpp"

#include <cstdint>
#include <string>

namespace nscd {

struct StepOptions;

// The scene's gravity (m/s^2, downward).
inline constexpr double kDropGravity = 9.81;

struct DropParameters {
  int particles = 300;
  double eta = 0.4;                // elongation of the RCR, in [0, 1)
  double mu = 0.5;                 // particle-particle friction
  double wall_mu = 0.5;            // particle-wall friction
  std::uint64_t seed = 1;
  double r_min = 1e-3;             // smallest circumscribed radius (m)
  double r_max_ratio = 3.0;        // R_max / R_min
  double density = 2600.0;         // kg/m^2 (2D)
  double time = 0.6;               // simulated time (s): 300 particles settle in about 0.3 s
  double time_step = 2e-4;         // s
  int snapshot_every = 100;        // steps between snapshots
  std::string solver = "nsgs";
  // err of formulation.md §4 per step. At 1e-4 the overlap correction turns the solver's
  // error into a chatter of the resting pile (the walls' load swings by +-10 % of the
  // weight from step to step); at 1e-5 it stays within 1.5 %.
  double tolerance = 1e-5;
  int max_iterations = 2000;       // per step
  double alert_fraction = 0.2;     // alert distance / r_min (as the biaxial driver)
  double verlet_skin_fraction = 0.5;  // Verlet skin / r_min (as the biaxial driver; the same contacts)
  // Fraction of an overlap removed per step (StepOptions::overlap_correction; the biaxial
  // driver's 5 %): with the positive gap term alone, the overlap of an impact (about
  // h v at theta 0.5) would stay in the resting pile.
  double overlap_correction = 0.05;
};

struct DropScene {
  Bodies bodies;                   // particles first, then the floor, left and right walls
  int floor = -1, left = -1, right = -1;
  double width = 0.0;              // inner faces: x = 0, x = width, floor y = 0 (m)
  double wall_height = 0.0;        // top of the side walls (m)
};

// The scene (deterministic given the parameters). Throws std::invalid_argument on
// parameters it cannot build (particles < 1, eta outside [0, 1), r_min <= 0, ...).
DropScene build_drop_scene(const DropParameters& parameters);
// Moreau-Jean with theta 0.5, gravity (0, -9.81) m/s^2, the friction table (particles
// group 0, walls group 1), the alert distance and the solver settings.
StepOptions drop_step_options(const DropParameters& parameters);

}  // namespace nscd
