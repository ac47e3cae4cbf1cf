// Snapshots (HDF5 C API): layout in snapshot.hpp. Reading checks every dataset's type
// and shape before reading it, every enumeration and index, then the scene through
// Simulation's own checks; any failure is one SnapshotError line naming the file.

#include "contact/snapshot.hpp"

#include "formulation/hdf5_support.hpp"
#include "formulation/temporary_file.hpp"

#include <fcntl.h>
#include <hdf5.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <type_traits>
#include <utility>
#include <vector>

namespace nscd {
namespace {

constexpr int kVersion = 1;
constexpr const char* kFormat = "nscd-snapshot";
constexpr hsize_t kLengthLimit = 1'000'000'000;  // longer datasets are treated as corrupt
constexpr long long kLargestInt = std::numeric_limits<int>::max();

using hdf5::Handle;
using hdf5::QuietHdf5Errors;

// HDF5's innermost error description, on one line (clears the stack).
std::string hdf5_reason() {
  const std::string message = hdf5::hdf5_error_message();
  return message.empty() ? message : " (HDF5: " + message + ")";
}

// File and memory types of the numbers stored.
template <class T>
struct NumberType;
template <>
struct NumberType<double> {
  static hid_t file() { return H5T_IEEE_F64LE; }
  static hid_t memory() { return H5T_NATIVE_DOUBLE; }
  static constexpr H5T_class_t kind = H5T_FLOAT;
};
template <>
struct NumberType<int> {
  static hid_t file() { return H5T_STD_I32LE; }
  static hid_t memory() { return H5T_NATIVE_INT; }
  static constexpr H5T_class_t kind = H5T_INTEGER;
};
template <>
struct NumberType<long long> {
  static hid_t file() { return H5T_STD_I64LE; }
  static hid_t memory() { return H5T_NATIVE_LLONG; }
  static constexpr H5T_class_t kind = H5T_INTEGER;
};
template <>
struct NumberType<std::uint64_t> {
  static hid_t file() { return H5T_STD_U64LE; }
  static hid_t memory() { return H5T_NATIVE_UINT64; }
  static constexpr H5T_class_t kind = H5T_INTEGER;
};

// A variable-length UTF-8 string type.
Handle string_type() {
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
  if (type.valid()) {
    H5Tset_size(type.get(), H5T_VARIABLE);
    H5Tset_cset(type.get(), H5T_CSET_UTF8);
  }
  return type;
}

// ------------------------------------------------------------------- writing

class Writer {
 public:
  Writer(const std::string& path, hid_t file) : path_(path), file_(file) {}

  [[noreturn]] void fail(const std::string& object, const std::string& what) const {
    throw SnapshotError(path_ + ": " + object + ": " + what + hdf5_reason());
  }

  void group(const std::string& name) const {
    Handle group(H5Gcreate2(file_, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
    if (!group.valid() || !group.close()) fail(name, "cannot create the group");
  }

  // A dataset of the given shape (row-major), zero elements allowed.
  template <class T>
  void numbers(const std::string& name, const T* values, std::vector<hsize_t> dims) const {
    const Handle space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
    if (!space.valid()) fail(name, "cannot make the dataspace");
    hsize_t count = 1;
    for (hsize_t d : dims) count *= d;
    write(name, NumberType<T>::file(), space.get(), NumberType<T>::memory(), values, count > 0);
  }
  template <class T>
  void numbers(const std::string& name, const std::vector<T>& values) const {
    numbers(name, values.data(), {values.size()});
  }
  template <class T>
  void number(const std::string& name, T value) const {
    numbers(name, &value, {1});
  }

  // A 1-D dataset of variable-length strings.
  void strings(const std::string& name, const std::vector<std::string>& texts) const {
    std::vector<const char*> pointers;
    for (const std::string& t : texts) pointers.push_back(t.c_str());
    const hsize_t count = texts.size();
    const Handle type = string_type();
    const Handle space(H5Screate_simple(1, &count, nullptr), H5Sclose);
    if (!type.valid() || !space.valid()) fail(name, "cannot make the string type");
    write(name, type.get(), space.get(), type.get(), pointers.data(), count > 0);
  }

 private:
  void write(const std::string& name, hid_t file_type, hid_t space, hid_t memory_type, const void* values,
             bool has_data) const {
    Handle dataset(H5Dcreate2(file_, name.c_str(), file_type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                   H5Dclose);
    if (!dataset.valid()) fail(name, "cannot create the dataset");
    if (has_data && H5Dwrite(dataset.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values) < 0)
      fail(name, "cannot write the dataset");
    if (!dataset.close()) fail(name, "cannot close the dataset");
  }

  const std::string& path_;
  hid_t file_;
};


template <class T, class F>
std::vector<T> gather(std::size_t count, F&& value_of) {
  std::vector<T> out(count);
  for (std::size_t k = 0; k < count; ++k) out[k] = value_of(k);
  return out;
}

void write_contents(const Writer& out, const Simulation& simulation, const Metadata& metadata) {
  const Bodies& b = simulation.bodies();
  const Contacts& c = simulation.contacts();
  const StepOptions& o = simulation.options();
  const StepHistory& h = simulation.history();
  const std::size_t nb = static_cast<std::size_t>(b.size());

  out.strings("/format", {kFormat});
  out.number("/version", kVersion);

  out.group("/clock");
  out.number("/clock/time", simulation.time());
  out.number("/clock/step", simulation.step_index());

  out.group("/bodies");
  out.numbers("/bodies/x", b.x);
  out.numbers("/bodies/y", b.y);
  out.numbers("/bodies/theta", b.theta);
  out.numbers("/bodies/vx", b.vx);
  out.numbers("/bodies/vy", b.vy);
  out.numbers("/bodies/omega", b.omega);
  out.numbers("/bodies/radius", b.radius);
  out.numbers("/bodies/half_length", b.half_length);
  out.numbers("/bodies/mass", b.mass);
  out.numbers("/bodies/inertia", b.inertia);
  out.numbers("/bodies/shape", gather<int>(nb, [&](std::size_t k) { return static_cast<int>(b.shape[k]); }));
  out.numbers("/bodies/material", b.material);
  out.numbers("/bodies/control",
              gather<int>(3 * nb, [&](std::size_t k) { return static_cast<int>(b.control[k / 3][k % 3]); }).data(),
              {nb, 3});
  out.numbers("/bodies/dof_value", gather<double>(3 * nb, [&](std::size_t k) { return b.dof_value[k / 3][k % 3]; }).data(),
              {nb, 3});
  out.numbers("/bodies/damping", gather<double>(3 * nb, [&](std::size_t k) { return b.damping[k / 3][k % 3]; }).data(),
              {nb, 3});

  const std::size_t nc = static_cast<std::size_t>(c.size());
  out.group("/contacts");
  out.numbers("/contacts/body_i", c.body_i);
  out.numbers("/contacts/body_j", c.body_j);
  out.numbers("/contacts/type", gather<int>(nc, [&](std::size_t k) { return static_cast<int>(c.type[k]); }));
  out.numbers("/contacts/group", c.group);
  out.numbers("/contacts/px", c.px);
  out.numbers("/contacts/py", c.py);
  out.numbers("/contacts/nx", c.nx);
  out.numbers("/contacts/ny", c.ny);
  out.numbers("/contacts/gap", c.gap);
  out.numbers("/contacts/rn", c.rn);
  out.numbers("/contacts/rt", c.rt);
  out.numbers("/contacts/key", c.key);

  const SolverOptions& s = o.solver_options;
  out.group("/options");
  out.number("/options/time_step", o.time_step);
  out.number("/options/theta", o.theta);
  out.numbers("/options/gravity", o.gravity.data(), {2});
  out.number("/options/gravity_on", static_cast<int>(o.gravity_on));
  out.number("/options/shortcuts", static_cast<int>(o.shortcuts));
  out.number("/options/assemble_delassus", static_cast<int>(o.assemble_delassus));
  out.number("/options/gap_term", static_cast<int>(o.gap_term));
  out.number("/options/alert_distance", o.detection.alert_distance);
  out.number("/options/alert_velocity_factor", o.alert_velocity_factor);
  out.number("/options/overlap_correction", o.overlap_correction);
  out.number("/options/overlap_removal", static_cast<int>(o.overlap_removal));
  out.number("/options/parallel_tolerance", o.detection.parallel_tolerance);
  out.number("/options/verlet_skin", o.detection.verlet_skin);
  out.strings("/options/solver", {o.solver});
  // The hybrid policy ("none": no fallback).
  out.strings("/options/fallback_solver", {o.fallback_solver.empty() ? std::string("none") : o.fallback_solver});
  out.number("/options/fallback_after", o.fallback_after);
  out.number("/options/fallback_max_iterations", o.fallback_max_iterations);
  out.number("/options/fallback_try_iterations", o.fallback_try_iterations);
  out.number("/options/tolerance", s.tolerance);
  out.number("/options/max_iterations", s.max_iterations);
  out.number("/options/time_limit", s.time_limit);
  out.number("/options/check_every", s.check_every);
  out.number("/options/nsgs_relaxation", s.nsgs.relaxation);
  out.number("/options/nsgs_sweep", static_cast<int>(s.nsgs.sweep));
  out.number("/options/nsgs_seed", s.nsgs.seed);
  out.number("/options/nsgs_domains", s.nsgs.domains);
  out.number("/options/nsgs_local_max_iterations", s.nsgs.local_max_iterations);
  out.number("/options/nsgs_skip_after", s.nsgs.skip_after);
  out.number("/options/nsgs_revisit_every", s.nsgs.revisit_every);
  out.number("/options/nsgs_step_rule", static_cast<int>(s.nsgs.step_rule));
  out.number("/options/nsgs_projection_steps", s.nsgs.projection_steps);
  out.number("/options/nsgs_predict_check", s.nsgs.predict_check ? 1 : 0);
  out.number("/options/nsgs_use_factors", s.nsgs.use_factors ? 1 : 0);
  out.number("/options/nsgs_pack_factors", s.nsgs.pack_factors ? 1 : 0);
  out.number("/options/nsgs_anderson_memory", s.nsgs.anderson_memory);
  out.number("/options/nsgs_anderson_restart_growth", s.nsgs.anderson_restart_growth);
  out.number("/options/nsgs_pair_correlation", s.nsgs.pair_correlation);
  const hsize_t g = static_cast<hsize_t>(o.friction.groups);
  out.numbers("/options/friction", o.friction.mu.data(), {g, g});

  out.group("/history");
  out.numbers("/history/iterations", h.iterations);
  out.numbers("/history/error", h.error);
  out.numbers("/history/seconds", h.seconds);
  out.numbers("/history/solve_seconds", h.solve_seconds);
  out.numbers("/history/contacts", h.contacts);
  out.numbers("/history/status",
              gather<int>(h.status.size(), [&](std::size_t k) { return static_cast<int>(h.status[k]); }));

  std::vector<std::string> keys, values;
  for (const auto& [key, value] : metadata) {
    keys.push_back(key);
    values.push_back(value);
  }
  out.group("/metadata");
  out.strings("/metadata/keys", keys);
  out.strings("/metadata/values", values);
}

// ------------------------------------------------------------------- reading

class Reader {
 public:
  Reader(const std::string& path, hid_t file) : path_(path), file_(file) {}

  [[noreturn]] void fail(const std::string& object, const std::string& what) const {
    throw SnapshotError(path_ + ": " + object + ": " + what);
  }

  // The dimensions of a dataset of the given type class.
  std::vector<hsize_t> shape(const std::string& name, H5T_class_t kind) const {
    const Handle dataset = open(name);
    const Handle type(H5Dget_type(dataset.get()), H5Tclose);
    const Handle space(H5Dget_space(dataset.get()), H5Sclose);
    if (!type.valid() || !space.valid()) fail(name, "cannot read the type and shape" + hdf5_reason());
    if (H5Tget_class(type.get()) != kind)
      fail(name, kind == H5T_FLOAT ? "not a floating-point dataset"
                                   : kind == H5T_INTEGER ? "not an integer dataset" : "not a string dataset");
    const int rank = H5Sget_simple_extent_ndims(space.get());
    if (rank < 0 || rank > 2) fail(name, "unexpected rank " + std::to_string(rank));
    std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
    H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
    for (hsize_t d : dims)
      if (d > kLengthLimit) fail(name, "length " + std::to_string(d) + " exceeds the limit");
    return dims;
  }

  // Length of a 1-D dataset.
  std::size_t length(const std::string& name, H5T_class_t kind) const {
    const std::vector<hsize_t> dims = shape(name, kind);
    if (dims.size() != 1) fail(name, "expected a 1-D dataset");
    return static_cast<std::size_t>(dims[0]);
  }

  // A numeric dataset of exactly these dimensions (row-major), converted to T.
  template <class T>
  std::vector<T> numbers(const std::string& name, const std::vector<hsize_t>& dims) const {
    if (shape(name, NumberType<T>::kind) != dims) {
      std::string expected;
      for (hsize_t d : dims) expected += (expected.empty() ? "" : " x ") + std::to_string(d);
      fail(name, "shape differs from the expected " + expected);
    }
    std::size_t count = 1;
    for (hsize_t d : dims) count *= d;
    std::vector<T> values(count);
    const Handle dataset = open(name);
    if (count > 0 && H5Dread(dataset.get(), NumberType<T>::memory(), H5S_ALL, H5S_ALL, H5P_DEFAULT,
                             values.data()) < 0)
      fail(name, "cannot read the data" + hdf5_reason());
    if constexpr (std::is_floating_point_v<T>)
      for (std::size_t k = 0; k < count; ++k)
        if (std::isnan(values[k])) fail(name, "entry " + std::to_string(k) + " is NaN");
    return values;
  }
  template <class T>
  std::vector<T> numbers(const std::string& name, std::size_t count) const {
    return numbers<T>(name, std::vector<hsize_t>{count});
  }
  template <class T>
  T number(const std::string& name) const {
    return numbers<T>(name, 1).front();
  }
  // An integer dataset of one value in [low, high].
  long long integer(const std::string& name, long long low, long long high) const {
    const long long value = number<long long>(name);
    if (value < low || value > high)
      fail(name, "value " + std::to_string(value) + " outside [" + std::to_string(low) + ", " +
                     std::to_string(high) + "]");
    return value;
  }
  // Integers in [low, high], one per entry.
  std::vector<int> codes(const std::string& name, const std::vector<hsize_t>& dims, long long low,
                         long long high) const {
    const std::vector<long long> values = numbers<long long>(name, dims);
    std::vector<int> out(values.size());
    for (std::size_t k = 0; k < values.size(); ++k) {
      if (values[k] < low || values[k] > high)
        fail(name, "entry " + std::to_string(k) + " is " + std::to_string(values[k]) + ", outside [" +
                       std::to_string(low) + ", " + std::to_string(high) + "]");
      out[k] = static_cast<int>(values[k]);
    }
    return out;
  }

  // A 1-D dataset of variable-length strings.
  std::vector<std::string> strings(const std::string& name) const {
    const std::size_t count = length(name, H5T_STRING);
    const Handle dataset = open(name);
    const Handle file_type(H5Dget_type(dataset.get()), H5Tclose);
    if (H5Tis_variable_str(file_type.get()) <= 0) fail(name, "expected variable-length strings");
    std::vector<char*> pointers(count, nullptr);
    const Handle type = string_type();
    const Handle space(H5Dget_space(dataset.get()), H5Sclose);
    if (count > 0 && H5Dread(dataset.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, pointers.data()) < 0)
      fail(name, "cannot read the strings" + hdf5_reason());
    std::vector<std::string> out;
    for (char* p : pointers) out.emplace_back(p != nullptr ? p : "");
    if (count > 0) H5Dvlen_reclaim(type.get(), space.get(), H5P_DEFAULT, pointers.data());
    return out;
  }
  bool exists(const std::string& name) const {
    for (std::size_t end = name.find('/', 1);; end = name.find('/', end + 1)) {
      if (H5Lexists(file_, name.substr(0, end).c_str(), H5P_DEFAULT) <= 0) return false;
      if (end == std::string::npos) return true;
    }
  }
  std::string string(const std::string& name) const {
    const std::vector<std::string> texts = strings(name);
    if (texts.size() != 1) fail(name, "expected one string, found " + std::to_string(texts.size()));
    return texts.front();
  }

 private:
  Handle open(const std::string& name) const {
    // Each link on the way must exist (H5Lexists on a missing parent fails).
    for (std::size_t end = name.find('/', 1);; end = name.find('/', end + 1)) {
      const std::string prefix = name.substr(0, end);
      if (H5Lexists(file_, prefix.c_str(), H5P_DEFAULT) <= 0)
        fail(prefix, end == std::string::npos ? "missing dataset" : "missing group");
      if (end == std::string::npos) break;
    }
    Handle dataset(H5Dopen2(file_, name.c_str(), H5P_DEFAULT), H5Dclose);
    if (!dataset.valid()) fail(name, "not a dataset" + hdf5_reason());
    return dataset;
  }

  const std::string& path_;
  hid_t file_;
};

Bodies read_bodies(const Reader& in) {
  const std::size_t nb = in.length("/bodies/x", H5T_FLOAT);
  Bodies b;
  b.x = in.numbers<double>("/bodies/x", nb);
  b.y = in.numbers<double>("/bodies/y", nb);
  b.theta = in.numbers<double>("/bodies/theta", nb);
  b.vx = in.numbers<double>("/bodies/vx", nb);
  b.vy = in.numbers<double>("/bodies/vy", nb);
  b.omega = in.numbers<double>("/bodies/omega", nb);
  b.radius = in.numbers<double>("/bodies/radius", nb);
  b.half_length = in.numbers<double>("/bodies/half_length", nb);
  b.mass = in.numbers<double>("/bodies/mass", nb);
  b.inertia = in.numbers<double>("/bodies/inertia", nb);
  for (int code : in.codes("/bodies/shape", {nb}, 0, 2)) b.shape.push_back(static_cast<ShapeKind>(code));
  b.material = in.codes("/bodies/material", {nb}, 0, 1 << 20);
  const std::vector<int> control = in.codes("/bodies/control", {nb, 3}, 0, 1);
  const std::vector<double> value = in.numbers<double>("/bodies/dof_value", {nb, 3});
  b.control.resize(nb);
  b.dof_value.resize(nb);
  // Snapshots written before damping existed have none.
  const std::vector<double> damping =
      in.exists("/bodies/damping") ? in.numbers<double>("/bodies/damping", {nb, 3}) : std::vector<double>(3 * nb, 0.0);
  b.damping.resize(nb);
  for (std::size_t k = 0; k < nb; ++k)
    for (int d = 0; d < 3; ++d) {
      b.control[k][d] = static_cast<DofControl>(control[3 * k + d]);
      b.dof_value[k][d] = value[3 * k + d];
      b.damping[k][d] = damping[3 * k + d];
    }
  return b;
}

Contacts read_contacts(const Reader& in, int bodies) {
  const std::size_t nc = in.length("/contacts/body_i", H5T_INTEGER);
  Contacts c;
  c.body_i = in.codes("/contacts/body_i", {nc}, 0, bodies - 1);
  c.body_j = in.codes("/contacts/body_j", {nc}, 0, bodies - 1);
  for (int code : in.codes("/contacts/type", {nc}, 0, 2)) c.type.push_back(static_cast<ContactType>(code));
  c.group = in.codes("/contacts/group", {nc}, 0, static_cast<long long>(nc) - 1);
  c.px = in.numbers<double>("/contacts/px", nc);
  c.py = in.numbers<double>("/contacts/py", nc);
  c.nx = in.numbers<double>("/contacts/nx", nc);
  c.ny = in.numbers<double>("/contacts/ny", nc);
  c.gap = in.numbers<double>("/contacts/gap", nc);
  c.rn = in.numbers<double>("/contacts/rn", nc);
  c.rt = in.numbers<double>("/contacts/rt", nc);
  c.key = in.numbers<std::uint64_t>("/contacts/key", nc);
  return c;
}

StepOptions read_options(const Reader& in) {
  StepOptions o;
  o.time_step = in.number<double>("/options/time_step");
  o.theta = in.number<double>("/options/theta");
  const std::vector<double> gravity = in.numbers<double>("/options/gravity", 2);
  o.gravity = {gravity[0], gravity[1]};
  o.gravity_on = in.integer("/options/gravity_on", 0, 1) != 0;
  o.shortcuts = in.integer("/options/shortcuts", 0, 1) != 0;
  o.assemble_delassus = in.exists("/options/assemble_delassus") && in.integer("/options/assemble_delassus", 0, 1) != 0;
  o.gap_term = static_cast<GapTerm>(in.integer("/options/gap_term", 0, 1));
  o.detection.alert_distance = in.number<double>("/options/alert_distance");
  o.alert_velocity_factor = in.number<double>("/options/alert_velocity_factor");
  o.overlap_correction = in.number<double>("/options/overlap_correction");
  // Absent in snapshots written before the projection existed: the velocity term.
  if (in.exists("/options/overlap_removal"))
    o.overlap_removal = static_cast<OverlapRemoval>(in.integer("/options/overlap_removal", 0, 1));
  o.detection.parallel_tolerance = in.number<double>("/options/parallel_tolerance");
  // Absent in snapshots written before the Verlet list: the grid every step (the same contacts).
  if (in.exists("/options/verlet_skin")) o.detection.verlet_skin = in.number<double>("/options/verlet_skin");
  o.solver = in.string("/options/solver");
  // Absent in snapshots written before the snapshot kept the hybrid policy: none.
  if (in.exists("/options/fallback_solver")) {
    const std::string fallback = in.string("/options/fallback_solver");
    o.fallback_solver = fallback == "none" ? std::string() : fallback;
    o.fallback_after = static_cast<int>(in.integer("/options/fallback_after", 0, kLargestInt));
    o.fallback_max_iterations = static_cast<int>(in.integer("/options/fallback_max_iterations", 1, kLargestInt));
    if (in.exists("/options/fallback_try_iterations"))
      o.fallback_try_iterations = static_cast<int>(in.integer("/options/fallback_try_iterations", 1, kLargestInt));
  }
  SolverOptions& s = o.solver_options;
  s.tolerance = in.number<double>("/options/tolerance");
  s.max_iterations = static_cast<int>(in.integer("/options/max_iterations", 1, kLargestInt));
  s.time_limit = in.number<double>("/options/time_limit");
  s.check_every = static_cast<int>(in.integer("/options/check_every", 1, kLargestInt));
  s.nsgs.relaxation = in.number<double>("/options/nsgs_relaxation");
  s.nsgs.sweep = static_cast<SweepOrder>(in.integer("/options/nsgs_sweep", 0, 5));
  s.nsgs.seed = in.number<std::uint64_t>("/options/nsgs_seed");
  // Absent in snapshots written before the domain sweep: its default.
  if (in.exists("/options/nsgs_domains"))
    s.nsgs.domains = static_cast<int>(in.integer("/options/nsgs_domains", 1, kLargestInt));
  s.nsgs.local_max_iterations = static_cast<int>(in.integer("/options/nsgs_local_max_iterations", 1, kLargestInt));
  s.nsgs.skip_after = static_cast<int>(in.integer("/options/nsgs_skip_after", 0, kLargestInt));
  s.nsgs.revisit_every = static_cast<int>(in.integer("/options/nsgs_revisit_every", 1, kLargestInt));
  // Absent in snapshots written before the step rules existed: the exact update.
  if (in.exists("/options/nsgs_step_rule")) {
    s.nsgs.step_rule = static_cast<NsgsStepRule>(in.integer("/options/nsgs_step_rule", 0, 3));
    s.nsgs.projection_steps = static_cast<int>(in.integer("/options/nsgs_projection_steps", 1, kLargestInt));
  }
  // Absent in snapshots written before the predicted checks existed: none.
  s.nsgs.predict_check = in.exists("/options/nsgs_predict_check") && in.integer("/options/nsgs_predict_check", 0, 1) != 0;
  s.nsgs.use_factors = in.exists("/options/nsgs_use_factors") && in.integer("/options/nsgs_use_factors", 0, 1) != 0;
  // Snapshots written before the packed layout swept on the CSC factors.
  s.nsgs.pack_factors = in.exists("/options/nsgs_pack_factors") && in.integer("/options/nsgs_pack_factors", 0, 1) != 0;
  // Snapshots written before Anderson acceleration ran plain Gauss-Seidel.
  s.nsgs.anderson_memory =
      in.exists("/options/nsgs_anderson_memory") ? static_cast<int>(in.integer("/options/nsgs_anderson_memory", 0, 1000)) : 0;
  if (in.exists("/options/nsgs_anderson_restart_growth"))
    s.nsgs.anderson_restart_growth = in.number<double>("/options/nsgs_anderson_restart_growth");
  // Snapshots written before the pair updates: point updates only.
  if (in.exists("/options/nsgs_pair_correlation"))
    s.nsgs.pair_correlation = in.number<double>("/options/nsgs_pair_correlation");
  const std::vector<hsize_t> dims = in.shape("/options/friction", H5T_FLOAT);
  if (dims.size() != 2 || dims[0] != dims[1] || dims[0] < 1)
    in.fail("/options/friction", "expected a square groups x groups table");
  o.friction.groups = static_cast<int>(dims[0]);
  o.friction.mu = in.numbers<double>("/options/friction", dims);
  return o;
}

StepHistory read_history(const Reader& in) {
  const std::size_t steps = in.length("/history/iterations", H5T_INTEGER);
  StepHistory h;
  h.iterations = in.codes("/history/iterations", {steps}, 0, kLargestInt);
  h.error = in.numbers<double>("/history/error", steps);
  h.seconds = in.numbers<double>("/history/seconds", steps);
  h.solve_seconds = in.numbers<double>("/history/solve_seconds", steps);
  h.contacts = in.codes("/history/contacts", {steps}, 0, kLargestInt);
  for (int code : in.codes("/history/status", {steps}, 0, static_cast<int>(SolverStatus::invalid_input)))
    h.status.push_back(static_cast<SolverStatus>(code));
  return h;
}

Metadata read_metadata(const Reader& in) {
  const std::vector<std::string> keys = in.strings("/metadata/keys");
  const std::vector<std::string> values = in.strings("/metadata/values");
  if (keys.size() != values.size())
    in.fail("/metadata", std::to_string(keys.size()) + " keys but " + std::to_string(values.size()) + " values");
  Metadata metadata;
  for (std::size_t k = 0; k < keys.size(); ++k)
    if (!metadata.emplace(keys[k], values[k]).second) in.fail("/metadata/keys", "duplicate key '" + keys[k] + "'");
  return metadata;
}

}  // namespace

void write_snapshot(const std::string& path, const Simulation& simulation, const Metadata& metadata) {
  const QuietHdf5Errors quiet;
  TemporaryFile<SnapshotError> temporary(path);
  Handle file(H5Fcreate(temporary.name().c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  if (!file.valid()) throw SnapshotError(path + ": cannot create the HDF5 file" + hdf5_reason());
  write_contents(Writer(path, file.get()), simulation, metadata);
  if (!file.close()) throw SnapshotError(path + ": cannot close the HDF5 file" + hdf5_reason());
  temporary.commit();
}

Snapshot read_snapshot(const std::string& path) {
  const QuietHdf5Errors quiet;
  std::error_code error;
  if (!std::filesystem::exists(path, error)) throw SnapshotError(path + ": no such file");
  if (!std::filesystem::is_regular_file(path, error)) throw SnapshotError(path + ": not a regular file");
  if (H5Fis_hdf5(path.c_str()) <= 0) throw SnapshotError(path + ": not an HDF5 file");
  const Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file.valid()) throw SnapshotError(path + ": cannot open the HDF5 file (truncated or corrupt?)" + hdf5_reason());
  const Reader in(path, file.get());

  if (in.string("/format") != kFormat) in.fail("/format", "not an nscd snapshot");
  const long long version = in.number<long long>("/version");
  if (version != kVersion)
    in.fail("/version", "version " + std::to_string(version) + ", this build reads version " + std::to_string(kVersion));
  const double time = in.number<double>("/clock/time");
  const long long step = in.integer("/clock/step", 0, 1LL << 62);
  Bodies bodies = read_bodies(in);
  Contacts contacts = read_contacts(in, bodies.size());
  StepOptions options = read_options(in);
  StepHistory history = read_history(in);
  Metadata metadata = read_metadata(in);
  try {
    return Snapshot{Simulation(std::move(bodies), std::move(options), std::move(contacts), time, step,
                               std::move(history)),
                    std::move(metadata)};
  } catch (const std::invalid_argument& e) {
    throw SnapshotError(path + ": " + e.what());
  }
}

}  // namespace nscd
