#pragma once
// Contact detection between disks, rounded-cap rectangles and walls (formulation.md
// §6, paper section II.B). Broad phase: a uniform cell grid sized by the largest
// particle (walls are tested against every particle, they are few), O(N) per call.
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
};

struct DetectionStats {
  long long candidate_pairs = 0;  // pairs the broad phase hands to the narrow phase
  int cells_x = 0, cells_y = 0;   // grid size used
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
  // Buffers kept between calls (no allocation in steady state).
  std::vector<int> cell_start_, cell_items_, body_cell_;  // grid: cell c holds cell_items_[cell_start_[c] ..]
  std::vector<int> particles_, walls_;                     // body indices by kind
  std::vector<int> partners_;                              // bodies j tested against the current i
  std::vector<double> axis_x_, axis_y_;                    // each body's unit core axis
  std::vector<Contacts> chunk_contacts_;                   // parallel detection: each chunk's contacts,
  std::vector<std::vector<int>> chunk_partners_;           // partners
  std::vector<long long> chunk_pairs_;                     // and candidate pairs
};

// Reference: every pair by brute force, same narrow phase. For tests.
void detect_contacts_brute_force(const Bodies& bodies, const DetectionOptions& options, Contacts& out);

}  // namespace nscd
#pragma GCC visibility pop
