#pragma once
// Snapshots of a running simulation (HDF5): everything a Simulation needs to continue
// exactly as the original would have (bit for bit), plus free-form metadata.
//
//   /format                "nscd-snapshot" (string), /version (int32[1]) = 1
//   /clock/time            float64[1] (s),  /clock/step  int64[1]
//   /bodies/               x, y, theta, vx, vy, omega, radius, half_length, mass, inertia
//                          (float64[nb]); shape (int32[nb]: 0 disk, 1 rcr, 2 wall);
//                          material (int32[nb]); control (int32[nb, 3]: 0 free,
//                          1 velocity); dof_value, damping (float64[nb, 3]; damping is
//                          optional on reading: 0 where absent)
//   /contacts/             body_i, body_j, type (0 cc, 1 cs, 2 ss), group (int32[nc]);
//                          px, py, nx, ny, gap, rn, rt (float64[nc]); key (uint64[nc])
//   /options/              time_step, theta, alert_distance, parallel_tolerance,
//                          tolerance, time_limit, nsgs_relaxation (float64[1]);
//                          gravity (float64[2]); gravity_on, shortcuts, gap_term (0 positive,
//                          1 signed), max_iterations, check_every, nsgs_sweep,
//                          nsgs_local_max_iterations (int32[1]);
//                          nsgs_seed (uint64[1]); solver (string); friction (float64[g, g])
//   /history/              iterations, contacts, status (int32[steps]); error, seconds,
//                          solve_seconds (float64[steps])
//   /metadata/             keys, values (variable-length strings [count])
//
// The warm start of the next step comes from the saved contacts (keys and impulses).
// Not saved (defaults on reading): record_history and verbosity (no effect on the
// dynamics), and the options of backends other than nsgs (a run with another backend
// continues with that backend's defaults).

#include "contact/stepper.hpp"

#include <map>
#include <stdexcept>
#include <string>

#pragma GCC visibility push(default)  // the public API (built with -fvisibility=hidden)
namespace nscd {

class SnapshotError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

using Metadata = std::map<std::string, std::string>;

// Writes atomically (a temporary file in the same folder, then rename). Throws
// SnapshotError("PATH: what is wrong"), leaving no partial file behind.
void write_snapshot(const std::string& path, const Simulation& simulation, const Metadata& metadata = {});

struct Snapshot {
  Simulation simulation;
  Metadata metadata;
};

// Reads and validates a snapshot. Throws SnapshotError("PATH: OBJECT: what is wrong").
Snapshot read_snapshot(const std::string& path);

}  // namespace nscd
#pragma GCC visibility pop
