// XDMF descriptions of a packing (layout in xdmf.hpp): the arrays with the HDF5 C API,
// the XML by hand (a fixed, small vocabulary: Domain, Grid, Time, Topology, Geometry,
// Attribute, DataItem).

#include "experiments/granular/xdmf.hpp"

#include "contact/snapshot.hpp"
#include "contact/stepper.hpp"
#include "formulation/hdf5_support.hpp"
#include "formulation/temporary_file.hpp"

#include <hdf5.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <vector>

namespace nscd {

namespace fs = std::filesystem;

namespace {

constexpr double pi = 3.14159265358979323846;

using hdf5::Handle;

std::string hdf5_reason() {
  const std::string message = hdf5::hdf5_error_message();
  return message.empty() ? message : " (HDF5: " + message + ")";
}

// One array of the data file: float32 or int32, rows x columns (columns 1: a vector).
struct Array {
  std::string path;  // HDF5 path, e.g. /particles/points
  bool integer = false;
  std::size_t rows = 0, columns = 1;
  std::vector<float> reals;
  std::vector<std::int32_t> integers;
};

// A grid's arrays, and the XML that describes them.
class GridWriter {
 public:
  GridWriter(std::string group, std::string reference) : group_(std::move(group)), reference_(std::move(reference)) {}

  // Adds an array and returns its <DataItem> element.
  std::string reals(const std::string& name, std::size_t columns, std::vector<float> values) {
    Array a;
    a.path = "/" + group_ + "/" + name;
    a.columns = columns;
    a.rows = values.size() / columns;
    a.reals = std::move(values);
    return add(std::move(a));
  }
  std::string integers(const std::string& name, std::size_t columns, std::vector<std::int32_t> values) {
    Array a;
    a.path = "/" + group_ + "/" + name;
    a.integer = true;
    a.columns = columns;
    a.rows = values.size() / columns;
    a.integers = std::move(values);
    return add(std::move(a));
  }
  // An <Attribute> element around `item`, the array just added: Scalar (1 column) or
  // Vector (3 columns), on nodes or cells.
  std::string attribute(const std::string& name, const std::string& center, const std::string& item) const {
    const bool vector = arrays_.back().columns == 3;
    return "      <Attribute Name=\"" + name + "\" AttributeType=\"" + (vector ? "Vector" : "Scalar") + "\" Center=\"" +
           center + "\">\n  " + item + "      </Attribute>\n";
  }

  const std::vector<Array>& arrays() const { return arrays_; }
  const std::string& group() const { return group_; }

 private:
  std::string add(Array a) {
    std::ostringstream item;
    item << "      <DataItem Dimensions=\"" << a.rows;
    if (a.columns > 1) item << ' ' << a.columns;
    item << "\" NumberType=\"" << (a.integer ? "Int" : "Float") << "\" Precision=\"4\" Format=\"HDF\">" << reference_
         << ':' << a.path << "</DataItem>\n";
    arrays_.push_back(std::move(a));
    return item.str();
  }

  std::string group_, reference_;
  std::vector<Array> arrays_;
};

std::string xml_escaped(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string grid_open(const std::string& name, double time) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", time);
  return "    <Grid Name=\"" + name + "\" GridType=\"Uniform\">\n      <Time Value=\"" + buf + "\"/>\n";
}

float f32(double v) { return static_cast<float>(v); }

void write_arrays(const std::string& target, const std::vector<const GridWriter*>& grids) {
  const hdf5::QuietHdf5Errors quiet;
  TemporaryFile<SnapshotError> temporary(target);
  Handle file(H5Fcreate(temporary.name().c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  if (!file.valid()) throw SnapshotError(target + ": cannot create the HDF5 file" + hdf5_reason());
  for (const GridWriter* grid : grids) {
    const std::string group_path = "/" + grid->group();
    Handle group(H5Gcreate2(file.get(), group_path.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
    if (!group.valid() || !group.close()) throw SnapshotError(target + ": " + group_path + ": cannot create the group" + hdf5_reason());
    for (const Array& a : grid->arrays()) {
      const hsize_t dims[2] = {a.rows, a.columns};
      Handle space(H5Screate_simple(a.columns > 1 ? 2 : 1, dims, nullptr), H5Sclose);
      const hid_t file_type = a.integer ? H5T_STD_I32LE : H5T_IEEE_F32LE;
      const hid_t memory_type = a.integer ? H5T_NATIVE_INT32 : H5T_NATIVE_FLOAT;
      Handle dataset(space.valid() ? H5Dcreate2(file.get(), a.path.c_str(), file_type, space.get(), H5P_DEFAULT,
                                                H5P_DEFAULT, H5P_DEFAULT)
                                   : H5I_INVALID_HID,
                     H5Dclose);
      const void* data = a.integer ? static_cast<const void*>(a.integers.data()) : static_cast<const void*>(a.reals.data());
      if (!dataset.valid() || H5Dwrite(dataset.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0 ||
          !dataset.close())
        throw SnapshotError(target + ": " + a.path + ": cannot write the dataset" + hdf5_reason());
    }
  }
  if (!file.close()) throw SnapshotError(target + ": cannot close the HDF5 file" + hdf5_reason());
  temporary.commit();
}

void write_text(const std::string& target, const std::string& text) {
  TemporaryFile<SnapshotError> temporary(target);
  FILE* out = std::fopen(temporary.name().c_str(), "w");
  if (!out) throw SnapshotError(target + ": cannot open " + temporary.name() + " for writing");
  const bool written = std::fwrite(text.data(), 1, text.size(), out) == text.size();
  if (std::fclose(out) != 0 || !written) throw SnapshotError(target + ": cannot write the file");
  temporary.commit();
}

// One contact of the contacts grid: a side-side pair once (its resultant).
struct GroupedContact {
  int i, j, type, points = 0;
  double fx = 0, fy = 0, nx = 0, ny = 0, px = 0, py = 0;
};

// The particles' grid (one point per centre); its arrays go to `particles`.
std::string particles_grid(const Bodies& b, const std::vector<int>& particle_bodies, double time,
                           GridWriter& particles) {
  const std::size_t n = particle_bodies.size();
  std::vector<float> points, velocity, axis, orientation, omega, cap, half, circumscribed, eta;
  std::vector<std::int32_t> vertices, shape, body;
  for (std::size_t p = 0; p < n; ++p) {
    const int k = particle_bodies[p];
    points.insert(points.end(), {f32(b.x[k]), f32(b.y[k]), 0.0f});
    velocity.insert(velocity.end(), {f32(b.vx[k]), f32(b.vy[k]), 0.0f});
    axis.insert(axis.end(), {f32(std::cos(b.theta[k])), f32(std::sin(b.theta[k])), 0.0f});
    double angle = std::fmod(b.theta[k], pi);
    if (angle < 0.0) angle += pi;
    orientation.push_back(f32(angle));
    omega.push_back(f32(b.omega[k]));
    cap.push_back(f32(b.radius[k]));
    half.push_back(f32(b.half_length[k]));
    const double R = b.radius[k] + b.half_length[k];
    circumscribed.push_back(f32(R));
    eta.push_back(f32(R > 0.0 ? b.half_length[k] / R : 0.0));
    vertices.push_back(static_cast<std::int32_t>(p));
    shape.push_back(b.shape[k] == ShapeKind::rcr ? 1 : 0);
    body.push_back(k);
  }
  const std::string count = std::to_string(n);
  std::string xml = grid_open("particles", time);
  xml += "      <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" + count + "\" NodesPerElement=\"1\">\n  " +
         particles.integers("vertices", 1, std::move(vertices)) + "      </Topology>\n";
  xml += "      <Geometry GeometryType=\"XYZ\">\n  " + particles.reals("points", 3, std::move(points)) +
         "      </Geometry>\n";
  xml += particles.attribute("velocity", "Node", particles.reals("velocity", 3, std::move(velocity)));
  xml += particles.attribute("axis", "Node", particles.reals("axis", 3, std::move(axis)));
  xml += particles.attribute("orientation", "Node", particles.reals("orientation", 1, std::move(orientation)));
  xml += particles.attribute("angular_velocity", "Node", particles.reals("angular_velocity", 1, std::move(omega)));
  xml += particles.attribute("cap_radius", "Node", particles.reals("cap_radius", 1, std::move(cap)));
  xml += particles.attribute("half_length", "Node", particles.reals("half_length", 1, std::move(half)));
  xml += particles.attribute("circumscribed_radius", "Node",
                             particles.reals("circumscribed_radius", 1, std::move(circumscribed)));
  xml += particles.attribute("eta", "Node", particles.reals("eta", 1, std::move(eta)));
  xml += particles.attribute("shape", "Node", particles.integers("shape", 1, std::move(shape)));
  xml += particles.attribute("body", "Node", particles.integers("body", 1, std::move(body)));
  xml += "    </Grid>\n";
  return xml;
}

// The walls' grid (one segment per wall); its arrays go to `walls`.
std::string walls_grid(const Bodies& b, const std::vector<int>& wall_bodies, double time, GridWriter& walls) {
  std::vector<float> points, thickness, velocity;
  std::vector<std::int32_t> segments, body;
  for (std::size_t w = 0; w < wall_bodies.size(); ++w) {
    const int k = wall_bodies[w];
    const double ex = b.half_length[k] * std::cos(b.theta[k]), ey = b.half_length[k] * std::sin(b.theta[k]);
    points.insert(points.end(), {f32(b.x[k] - ex), f32(b.y[k] - ey), 0.0f, f32(b.x[k] + ex), f32(b.y[k] + ey), 0.0f});
    segments.insert(segments.end(), {static_cast<std::int32_t>(2 * w), static_cast<std::int32_t>(2 * w + 1)});
    thickness.push_back(f32(2.0 * b.radius[k]));
    velocity.insert(velocity.end(), {f32(b.vx[k]), f32(b.vy[k]), 0.0f});
    body.push_back(k);
  }
  std::string xml = grid_open("walls", time);
  xml += "      <Topology TopologyType=\"Polyline\" NumberOfElements=\"" + std::to_string(wall_bodies.size()) +
         "\" NodesPerElement=\"2\">\n  " + walls.integers("segments", 2, std::move(segments)) + "      </Topology>\n";
  xml += "      <Geometry GeometryType=\"XYZ\">\n  " + walls.reals("points", 3, std::move(points)) + "      </Geometry>\n";
  xml += walls.attribute("thickness", "Cell", walls.reals("thickness", 1, std::move(thickness)));
  xml += walls.attribute("velocity", "Cell", walls.reals("velocity", 3, std::move(velocity)));
  xml += walls.attribute("body", "Cell", walls.integers("body", 1, std::move(body)));
  xml += "    </Grid>\n";
  return xml;
}

// The contacts grouped (a side-side pair's points summed), forces F = r / h.
std::vector<GroupedContact> grouped_contacts(const Contacts& c, double time_step) {
  const int nc = c.size();
  std::vector<int> slot(nc, -1);  // grouped index of each group leader
  std::vector<GroupedContact> grouped;
  for (int a = 0; a < nc; ++a) {
    const int leader = c.group[a] >= 0 && c.group[a] < nc ? c.group[a] : a;
    if (slot[leader] < 0) {
      slot[leader] = static_cast<int>(grouped.size());
      grouped.push_back({c.body_i[a], c.body_j[a], static_cast<int>(c.type[a])});
    }
    GroupedContact& g = grouped[slot[leader]];
    // F on i = (r_N n + r_T t) / h, t = (-n_y, n_x) (formulation.md §1).
    g.fx += (c.rn[a] * c.nx[a] - c.rt[a] * c.ny[a]) / time_step;
    g.fy += (c.rn[a] * c.ny[a] + c.rt[a] * c.nx[a]) / time_step;
    g.nx += c.nx[a];
    g.ny += c.ny[a];
    g.px += c.px[a];
    g.py += c.py[a];
    ++g.points;
  }
  return grouped;
}

// The contacts' grid (one segment per grouped contact); its arrays go to `contacts`.
std::string contacts_grid(const Bodies& b, const std::vector<GroupedContact>& grouped, double time,
                          GridWriter& contacts) {
  std::vector<float> points, normal_force, tangential_force, force, normal;
  std::vector<std::int32_t> segments, type, point_count, body_i, body_j;
  for (std::size_t k = 0; k < grouped.size(); ++k) {
    const GroupedContact& g = grouped[k];
    const double length = std::hypot(g.nx, g.ny);
    const double nx = length > 0.0 ? g.nx / length : 0.0, ny = length > 0.0 ? g.ny / length : 0.0;
    const double px = g.px / g.points, py = g.py / g.points;
    for (int end : {g.i, g.j}) {
      const bool wall = b.shape[end] == ShapeKind::wall;
      points.insert(points.end(), {f32(wall ? px : b.x[end]), f32(wall ? py : b.y[end]), 0.0f});
    }
    segments.insert(segments.end(), {static_cast<std::int32_t>(2 * k), static_cast<std::int32_t>(2 * k + 1)});
    normal_force.push_back(f32(g.fx * nx + g.fy * ny));
    tangential_force.push_back(f32(-g.fx * ny + g.fy * nx));
    force.insert(force.end(), {f32(g.fx), f32(g.fy), 0.0f});
    normal.insert(normal.end(), {f32(nx), f32(ny), 0.0f});
    type.push_back(g.type);
    point_count.push_back(g.points);
    body_i.push_back(g.i);
    body_j.push_back(g.j);
  }
  std::string xml = grid_open("contacts", time);
  xml += "      <Topology TopologyType=\"Polyline\" NumberOfElements=\"" + std::to_string(grouped.size()) +
         "\" NodesPerElement=\"2\">\n  " + contacts.integers("segments", 2, std::move(segments)) +
         "      </Topology>\n";
  xml += "      <Geometry GeometryType=\"XYZ\">\n  " + contacts.reals("points", 3, std::move(points)) +
         "      </Geometry>\n";
  xml += contacts.attribute("normal_force", "Cell", contacts.reals("normal_force", 1, std::move(normal_force)));
  xml += contacts.attribute("tangential_force", "Cell",
                            contacts.reals("tangential_force", 1, std::move(tangential_force)));
  xml += contacts.attribute("force", "Cell", contacts.reals("force", 3, std::move(force)));
  xml += contacts.attribute("normal", "Cell", contacts.reals("normal", 3, std::move(normal)));
  xml += contacts.attribute("type", "Cell", contacts.integers("type", 1, std::move(type)));
  xml += contacts.attribute("point_count", "Cell", contacts.integers("point_count", 1, std::move(point_count)));
  xml += contacts.attribute("body_i", "Cell", contacts.integers("body_i", 1, std::move(body_i)));
  xml += contacts.attribute("body_j", "Cell", contacts.integers("body_j", 1, std::move(body_j)));
  xml += "    </Grid>\n";
  return xml;
}

}  // namespace

XdmfPaths xdmf_paths(const std::string& snapshot_path) {
  const fs::path snapshot(snapshot_path);
  const std::string stem = snapshot.stem().string();
  XdmfPaths p;
  p.xml = (snapshot.parent_path() / (stem + ".xdmf")).string();
  p.data = (snapshot.parent_path() / "xdmf" / (stem + ".h5")).string();
  p.data_reference = "xdmf/" + stem + ".h5";
  return p;
}

void write_xdmf(const std::string& snapshot_path, const Bodies& b, const Contacts& c, double time_step, double time) {
  if (!(time_step > 0.0)) throw SnapshotError(snapshot_path + ": XDMF: time_step must be > 0");
  const XdmfPaths paths = xdmf_paths(snapshot_path);
  const std::string reference = xml_escaped(paths.data_reference);
  std::string xml =
      "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n<Xdmf Version=\"2.0\">\n  <Domain>\n";
  std::vector<const GridWriter*> written;
  std::vector<int> particle_bodies, wall_bodies;
  for (int k = 0; k < b.size(); ++k) (b.shape[k] == ShapeKind::wall ? wall_bodies : particle_bodies).push_back(k);
  GridWriter particles("particles", reference), walls("walls", reference), contacts("contacts", reference);
  if (!particle_bodies.empty()) {
    xml += particles_grid(b, particle_bodies, time, particles);
    written.push_back(&particles);
  }
  if (!wall_bodies.empty()) {
    xml += walls_grid(b, wall_bodies, time, walls);
    written.push_back(&walls);
  }
  const std::vector<GroupedContact> grouped = grouped_contacts(c, time_step);
  if (!grouped.empty()) {
    xml += contacts_grid(b, grouped, time, contacts);
    written.push_back(&contacts);
  }
  xml += "  </Domain>\n</Xdmf>\n";

  std::error_code error;
  fs::create_directories(fs::path(paths.data).parent_path(), error);
  if (error) throw SnapshotError(paths.data + ": cannot create its folder: " + error.message());
  write_arrays(paths.data, written);
  write_text(paths.xml, xml);
}

void write_xdmf(const std::string& snapshot_path, const Simulation& simulation) {
  write_xdmf(snapshot_path, simulation.bodies(), simulation.contacts(), simulation.options().time_step,
             simulation.time());
}

}  // namespace nscd
