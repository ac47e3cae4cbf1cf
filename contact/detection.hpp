#pragma once
// Contact detection between disks, rounded-cap rectangles and walls (formulation.md
// §6, paper section II.B). Broad phase: a uniform cell grid sized by the largest
// particle (walls are tested against every particle, they are few), O(N) per call.
// With a Verlet skin (DetectionOptions::verlet_skin > 0) the broad phase is not redone
// every call: it lists the pairs whose core gap is below alert + skin, and later calls
// test only those pairs while the list provably holds every pair that can be in contact
// (see ContactDetector::detect). The contacts are the same, bit for bit, with or without.
// Narrow phase on core segments: closest points between two segments, gap =
// distance - R'_i - R'_j; side-side pairs (parallel within `parallel_tolerance` with
// overlapping projections) give two point contacts at the ends of the overlap,
// grouped as one (Contacts::group).
//
// Conventions of the contacts found:
//   body order   two particles: i < j (n points from the higher index to the lower);
//                particle and wall: i = the particle, j = the wall (n points from the
//                wall into the particle). Output sorted by (i, j, feature).
//   feature      (contact_key(i, j, feature)); "end" 0 is the core end at -half_length
//                along the axis, 1 the end at +half_length; a disk's point is end 0.
//                  0..3  cc: 2 end_i + end_j (disk-disk: 0)
//                  4..5  cs: 4 + end_i, a cap of i on a side of j
//                  6..7  cs: 6 + end_j, a cap of j on a side of i
//                  8, 9  ss: the overlap end at the lower / higher abscissa along j's axis
//                  10    cs: the two cores cross (overlap deeper than a cap radius)
//   normal       from j's closest core point to i's; when that is undefined (the cores
//                touch or cross) the perpendicular of j's axis, on the side of i's
//                centre (+ on a tie). Side-side: the perpendicular of j's axis, on the
//                side where i's core lies (mean offset; + on a tie).
//   point        halfway across the gap: p_j + n (R'_j + gap / 2).
//   side-side    both cores of positive length, the angle between their axes (modulo
//                pi) at most parallel_tolerance, and i's core projected on j's axis
//                overlapping j's core over more than 1e-12 of their summed half lengths.
//                Each of the two points has its own gap, measured along n at its
//                abscissa on j's axis. A pair is kept (both points) when its closest
//                distance gap is below the alert distance.

#include "contact/bodies.hpp"
#include "contact/contacts.hpp"

#include <vector>

#pragma GCC visibility push(default)  // the public API (built with -fvisibility=hidden)
namespace nscd {

struct DetectionOptions {
  double alert_distance = 0.0;        // m: pairs whose gap is below this become contacts (>= 0)
  double parallel_tolerance = 1e-3;   // rad, in [0, pi/2): sides at most this far from parallel are side-side
  // m, >= 0: the Verlet list's margin. 0: the grid every call. A larger skin lists more
  // pairs (more narrow-phase tests per call) and lasts more calls before a rebuild.
  double verlet_skin = 0.0;
};

struct DetectionStats {
  long long candidate_pairs = 0;  // pairs the broad phase hands to the narrow phase
  int cells_x = 0, cells_y = 0;   // grid size used (by the last rebuild of the Verlet list)
  bool list_rebuilt = false;      // this call ran the grid (always when verlet_skin is 0)
  long long listed_pairs = 0;     // pairs on the Verlet list (0 without one)
  long long rebuilds = 0;         // grid passes over the detector's life (every call without a list)
};

class ContactDetector {
 public:
  // Finds every contact of `bodies` (gap < alert distance) into `out` (cleared first;
  // impulses zero). Body pairs of two walls, or of two bodies with all DOFs imposed,
  // are skipped. Contacts are ordered by (body_i, body_j, feature); i > j is not implied.
  // threads: the narrow phase in parallel over chunks of particles (0 = OMP_NUM_THREADS if set, else 1); the
  // contacts are the same, in the same order, for any thread count.
  void detect(const Bodies& bodies, const DetectionOptions& options, Contacts& out, int threads = 1);
  const DetectionStats& stats() const { return stats_; }

 private:
  DetectionStats stats_;
  // The grid pass: the candidate partners of every particle (cells around it, walls),
  // tested at once (skin 0) or filtered into the Verlet list.
  void grid_pass(const Bodies& bodies, const DetectionOptions& options, Contacts& out, int threads);
  // True when the list still holds every pair that can be within the alert distance.
  bool list_holds(const Bodies& bodies, const DetectionOptions& options) const;
  // The listed pairs through the narrow phase.
  void test_listed(const Bodies& bodies, const DetectionOptions& options, Contacts& out, int threads);

  // Buffers kept between calls (no allocation in steady state).
  std::vector<int> cell_start_, cell_items_, body_cell_;  // grid: cell c holds cell_items_[cell_start_[c] ..]
  std::vector<int> particles_, walls_;                     // body indices by kind
  std::vector<double> axis_x_, axis_y_;                    // each body's unit core axis
  std::vector<Contacts> chunk_contacts_;                   // parallel detection: each chunk's contacts,
  std::vector<std::vector<int>> chunk_partners_;           // partners (bodies j tested against the current i)
  std::vector<long long> chunk_pairs_;                     // and candidate pairs
  // The Verlet list: particle particles_[p] is tested against near_items_[near_start_[p] ..
  // near_start_[p + 1]) (increasing body index), the pairs whose core gap was below
  // list_reach_ = alert distance + skin at the positions list_x_, list_y_, list_theta_.
  bool list_valid_ = false;
  double list_reach_ = 0.0, list_skin_ = 0.0;              // m
  std::vector<int> near_start_, near_items_, near_count_;  // np + 1, listed pairs, np
  std::vector<std::vector<int>> chunk_near_;               // the build: each chunk's listed partners
  std::vector<double> list_x_, list_y_, list_theta_;       // positions at the build (m, rad), per body
  std::vector<double> list_radius_, list_half_length_;     // shapes at the build: a change rebuilds
  std::vector<ShapeKind> list_shape_;
};

// Reference: every pair by brute force, same narrow phase. For tests.
void detect_contacts_brute_force(const Bodies& bodies, const DetectionOptions& options, Contacts& out);

}  // namespace nscd
#pragma GCC visibility pop
