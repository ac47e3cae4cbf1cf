#pragma once
// `nscd drop`: rounded-cap rectangles dropped into an open box (floor and two side
// walls, fixed) under gravity, stepped with the Moreau-Jean scheme until they settle
// into a pile. The run folder:
//
//   series.csv            one row per step: step, time (s), kinetic_energy (J),
//                         contacts (point contacts), iterations, error (of the step's
//                         solve), max_penetration (m, the largest overlap detected at the
//                         start of the step), support_over_weight (vertical contact force
//                         of the walls on the particles / total weight; 1 at rest)
//   snapshots/            step_XXXXXX.h5 (contact/snapshot.hpp) every K steps, the
//                         initial state (step 0) and the last step
//   packing.png           the last snapshot drawn by scripts/plot_packing.py
//
// The scene and its parameters: experiments/granular/drop.hpp.

namespace nscd {

int drop_command(int argc, char** argv);

}  // namespace nscd
