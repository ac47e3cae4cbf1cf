#pragma once
// XDMF (eXtensible Data Model and Format, version 2) descriptions of a packing, so that
// ParaView (File > Open, "Xdmf Reader") or VisIt show a snapshot: an XML file beside
// the snapshot, and its arrays in an HDF5 file of their own.
//
//   DIR/NAME.h5         the snapshot (contact/snapshot.hpp)
//   DIR/NAME.xdmf       the XML: three grids, each with its time (s)
//   DIR/xdmf/NAME.h5    the arrays it references (float32 coordinates and fields, int32
//                       indices), HDF5 paths /particles/..., /walls/..., /contacts/...
//
// Grids (N particles = the bodies that are not walls, W walls, C contacts: the point
// contacts of one Contacts::group, a side-side pair say, once, with the leader's type, as
// in experiments/granular/analysis.hpp):
//   particles  Polyvertex, one point per centre of mass (z = 0). Point data:
//              velocity (vector, m/s), axis (vector (cos, sin, 0) theta: the core's
//              direction, for glyphs), orientation (theta modulo pi, rad),
//              angular_velocity (rad/s), cap_radius R', half_length L/2, circumscribed
//              radius R = R' + L/2 (m), eta = (L/2) / R (formulation.md §6; 0 for disks),
//              shape (0 disk, 1 rcr), body (index in the snapshot's /bodies).
//   walls      Polyline, one segment per wall between its ends (its centre line).
//              Cell data: thickness (m), velocity (vector, m/s), body.
//   contacts   Polyline, one segment per contact, from body i's centre to body j's (a
//              wall's end is the contact point instead: a wall's centre is far away).
//              Cell data: normal_force f_n = F.n and tangential_force f_t = F.t (N) of the
//              resultant F = sum (r_N n + r_T t) / h on body i over the contact's points,
//              force (vector F, N), normal (vector n, from j to i), type (0 cc, 1 cs, 2 ss),
//              point_count (the group's point contacts: 2 for a side-side pair), body_i, body_j.
// A grid with no element (no contact, say) is left out: XDMF readers refuse empty arrays.

#include "contact/bodies.hpp"
#include "contact/contacts.hpp"

#include <string>

namespace nscd {

class Simulation;

struct XdmfPaths {
  std::string xml;   // DIR/NAME.xdmf
  std::string data;  // DIR/xdmf/NAME.h5
  std::string data_reference;  // xdmf/NAME.h5: the data file as the XML names it (relative)
};
// The paths for the snapshot DIR/NAME.h5 (any extension is replaced).
XdmfPaths xdmf_paths(const std::string& snapshot_path);

// Writes both files atomically (the data first), creating DIR/xdmf. Throws SnapshotError
// ("PATH: what is wrong") and leaves no partial file behind.
void write_xdmf(const std::string& snapshot_path, const Bodies& bodies, const Contacts& contacts, double time_step,
                double time);
void write_xdmf(const std::string& snapshot_path, const Simulation& simulation);

}  // namespace nscd
