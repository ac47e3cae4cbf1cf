#pragma once
// The problem zoo: synthetic local problems built from formulation/ types only, shared
// by `nscd stress`, the kernel benchmark (nscd_bench_kernel) and the tests. Not part of
// the installed library (CMake target nscd_problem_zoo).
//
// Conventions of docs/formulation.md: per contact the normal component first, then the
// tangential ones; u = W r + q.

#include "formulation/problem.hpp"

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace nscd::zoo {

// ---- granular-like problems (the kernel benchmark) ---------------------------------

// A granular-like 2D local problem: `bodies` disks (diameter 1, unit mass) on a jittered
// triangular lattice, a contact between each pair of neighbours closer than 1.05
// diameters, plus contacts with a floor. W = H^T M^-1 H through the Delassus assembly
// (with its factors H and G = M^-1 H), q = H^T M^-1 f for a random f; mu = 0.5.
// Throws std::runtime_error if the assembly fails (it does not for bodies >= 1).
LocalProblem granular_lattice(int bodies, std::uint64_t seed);

// The same lattice pressed: every contact approaching at unit normal speed (w_N = -1, as
// under an isotropic compaction) and body forces a tenth of granular_lattice's, so that
// nearly every contact sticks (granular_lattice's random loads leave open, sticking and
// sliding contacts mixed at random, so that neighbouring contacts take different cases
// of the local solve).
LocalProblem pressed_lattice(int bodies, std::uint64_t seed);

// ---- small random problems (the solver tests) ---------------------------------------

// A random dense 2D problem: W = B B^T / m + I (SPD) plus `skew` times a random
// antisymmetric matrix C - C^T scaled by 1/sqrt(m) (drawn only when skew != 0),
// q_T ~ N(0, 1) and q_N ~ N(-1, 1) (most contacts closing).
LocalProblem random_dense(int contacts, double mu, double skew, std::mt19937& rng);

// One 2D contact whose solution r_N = 1e600 no double holds (W = 1e-300, q_N = -1e300):
// a backend must answer with a status and finite impulses.
LocalProblem overflowing();

// ---- hard hand-made problems (nscd stress) ------------------------------------------

// One problem of a family: e.g. family "mass-ratio", parameter "ratio=1e+06".
struct HardCase {
  std::string family;
  std::string parameter;
  LocalProblem problem;
};

// Families of hard local problems, each built from a small rigid-body configuration
// (docs/formulation.md §1): 2D bodies with DOFs (vx, vy, omega), 3D point masses with
// DOFs (vx, vy, vz); per contact a between body i and body j (or a fixed obstacle), with
// normal n pointing from j to i,
//     u_a = [n t]^T (v_i + omega_i k x (c - x_i) - v_j - omega_j k x (c - x_j)),
// so that H's columns are the rows above, W = H^T M^-1 H (assembled densely, then made
// sparse) and q = H^T v_free with an approaching free velocity. The families: mass
// ratios, friction, redundant contacts, scales, degeneracies, large q (2D and 3D).
std::vector<HardCase> hard_cases();

}  // namespace nscd::zoo
