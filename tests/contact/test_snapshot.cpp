// Snapshots: the whole state round-trips, a run continues bit for bit after save and
// load, and bad files are refused with one line naming the file.
#include <catch2/catch.hpp>

#include "contact/snapshot.hpp"
#include "support.hpp"

#include <hdf5.h>

#include <filesystem>
#include <fstream>

using namespace nscd;

namespace {

// Disks and RCRs with friction settling in a box (d = 2 steps, ss contacts, warm starts).
Bodies mixed_packing() {
  const double R = 0.01, t = 0.002, spacing = 2.6 * R;
  Bodies bodies;
  bodies.add_wall(-t, -0.5 * t, 6 * spacing + t, -0.5 * t, t);
  bodies.add_wall(-0.5 * t, -t, -0.5 * t, 6 * spacing, t);
  bodies.add_wall(6 * spacing + 0.5 * t, -t, 6 * spacing + 0.5 * t, 6 * spacing, t);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 6; ++c) {
      const double x = (c + 0.5 + 0.05 * r) * spacing, y = (r + 0.6) * spacing;
      if ((r + c) % 2 == 0)
        bodies.add_rcr(x, y, 0.4 * c, 0.5 * R, 0.6 * R, 1000.0);
      else
        bodies.add_disk(x, y, R * (0.85 + 0.05 * c), 1000.0);
    }
  return bodies;
}

StepOptions mixed_options() {
  StepOptions options;
  options.detection.alert_distance = 0.002;
  options.friction.set(0, 1, 0.3);
  return options;
}

void check_same_state(const Simulation& a, const Simulation& b) {
  const Bodies &p = a.bodies(), &q = b.bodies();
  REQUIRE(p.size() == q.size());
  for (int k = 0; k < p.size(); ++k) {
    REQUIRE(p.x[k] == q.x[k]);
    REQUIRE(p.y[k] == q.y[k]);
    REQUIRE(p.theta[k] == q.theta[k]);
    REQUIRE(p.vx[k] == q.vx[k]);
    REQUIRE(p.vy[k] == q.vy[k]);
    REQUIRE(p.omega[k] == q.omega[k]);
  }
  REQUIRE(a.contacts().key == b.contacts().key);
  REQUIRE(a.contacts().rn == b.contacts().rn);
  REQUIRE(a.contacts().rt == b.contacts().rt);
  REQUIRE(a.time() == b.time());
  REQUIRE(a.step_index() == b.step_index());
}

// Opens a snapshot for editing with the HDF5 C API.
struct EditFile {
  hid_t file;
  explicit EditFile(const std::string& path) : file(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT)) {
    REQUIRE(file >= 0);
  }
  ~EditFile() { H5Fclose(file); }
  void remove(const char* name) const { REQUIRE(H5Ldelete(file, name, H5P_DEFAULT) >= 0); }
  void replace_ints(const char* name, const std::vector<int>& values, std::vector<hsize_t> dims) const {
    remove(name);
    const hid_t space = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
    const hid_t set = H5Dcreate2(file, name, H5T_STD_I32LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dwrite(set, H5T_NATIVE_INT, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
    H5Dclose(set);
    H5Sclose(space);
  }
  void replace_double(const char* name, double value) const {
    remove(name);
    const hsize_t one = 1;
    const hid_t space = H5Screate_simple(1, &one, nullptr);
    const hid_t set = H5Dcreate2(file, name, H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dwrite(set, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, &value);
    H5Dclose(set);
    H5Sclose(space);
  }
};

}  // namespace

TEST_CASE("a snapshot keeps the overlap removal",
          "[snapshot]") {
  StepOptions options = mixed_options();
  options.overlap_correction = 0.2;
  options.overlap_removal = OverlapRemoval::projection;
  Simulation sim(mixed_packing(), options);
  for (int n = 0; n < 20; ++n) sim.step();
  test::TempDir dir;
  const std::string path = dir.file("state.h5");
  write_snapshot(path, sim, {});
  {
    const Snapshot snapshot = read_snapshot(path);
    CHECK(snapshot.simulation.options().overlap_removal == OverlapRemoval::projection);
    CHECK(snapshot.simulation.options().overlap_correction == 0.2);
  }
  options.overlap_removal = OverlapRemoval::velocity;
  Simulation plain(mixed_packing(), options);
  write_snapshot(path, plain, {});
  CHECK(read_snapshot(path).simulation.options().overlap_removal == OverlapRemoval::velocity);
  CHECK(read_snapshot(path).simulation.options().fallback_solver.empty());  // no hybrid policy: none
}

TEST_CASE("a snapshot round-trips state, contacts, options, history and metadata", "[snapshot]") {
  StepOptions options = mixed_options();
  options.theta = 0.6;
  options.gravity = {0.5, -9.0};
  options.gap_term = GapTerm::signed_gap;
  options.solver_options.tolerance = 1e-7;
  options.solver_options.nsgs.sweep = SweepOrder::symmetric;
  options.solver_options.nsgs.anderson_memory = 4;
  options.solver_options.nsgs.anderson_restart_growth = 1.5;
  options.solver_options.nsgs.pair_correlation = 0.99;
  options.solver_options.nsgs.use_factors = false;
  options.solver_options.nsgs.pack_factors = false;
  options.assemble_delassus = true;
  options.fallback_solver = "pg";
  options.fallback_after = 40;
  options.fallback_max_iterations = 7;
  options.fallback_try_iterations = 3;
  options.friction.set(2, 2, 0.7);
  Bodies bodies = mixed_packing();
  bodies.control[1][0] = DofControl::free;
  bodies.dof_value[1] = {-2.0, 0.1, 0.0};
  bodies.damping[1] = {3.5, 0.0, 0.25};
  bodies.material[5] = 2;
  Simulation sim(bodies, options);
  for (int n = 0; n < 600; ++n) sim.step();

  test::TempDir dir;
  const std::string path = dir.file("state.h5");
  const Metadata metadata = {{"box", "0.156 x 0.156"}, {"driver", "biaxial, phase 2"}, {"", "empty key"}};
  write_snapshot(path, sim, metadata);
  for (const auto& entry : std::filesystem::directory_iterator(dir.path))
    CHECK(entry.path().filename() == "state.h5");  // no temporary file left
  const Snapshot snapshot = read_snapshot(path);
  const Simulation& back = snapshot.simulation;
  CHECK(snapshot.metadata == metadata);
  check_same_state(sim, back);

  const Bodies &p = sim.bodies(), &q = back.bodies();
  CHECK(p.shape == q.shape);
  CHECK(p.radius == q.radius);
  CHECK(p.half_length == q.half_length);
  CHECK(p.mass == q.mass);
  CHECK(p.inertia == q.inertia);
  CHECK(p.material == q.material);
  CHECK(p.control == q.control);
  CHECK(p.dof_value == q.dof_value);
  CHECK(p.damping == q.damping);
  const Contacts &c = sim.contacts(), &d = back.contacts();
  REQUIRE(c.size() > 10);
  CHECK(c.body_i == d.body_i);
  CHECK(c.body_j == d.body_j);
  CHECK(c.px == d.px);
  CHECK(c.py == d.py);
  CHECK(c.nx == d.nx);
  CHECK(c.ny == d.ny);
  CHECK(c.gap == d.gap);
  CHECK(c.type == d.type);
  CHECK(c.group == d.group);

  const StepOptions& o = back.options();
  CHECK(o.time_step == options.time_step);
  CHECK(o.theta == options.theta);
  CHECK(o.gravity == options.gravity);
  CHECK(o.gravity_on == options.gravity_on);
  CHECK(o.gap_term == options.gap_term);
  CHECK(o.shortcuts == options.shortcuts);
  CHECK(o.detection.alert_distance == options.detection.alert_distance);
  CHECK(o.solver == options.solver);
  CHECK(o.solver_options.tolerance == options.solver_options.tolerance);
  CHECK(o.solver_options.max_iterations == options.solver_options.max_iterations);
  CHECK(o.solver_options.nsgs.sweep == SweepOrder::symmetric);
  CHECK(o.solver_options.nsgs.anderson_memory == 4);
  CHECK(o.solver_options.nsgs.anderson_restart_growth == 1.5);
  CHECK(o.solver_options.nsgs.pair_correlation == 0.99);
  CHECK(!o.solver_options.nsgs.pack_factors);
  CHECK(o.solver_options.nsgs.use_factors == false);
  CHECK(o.assemble_delassus == true);
  CHECK(o.fallback_solver == "pg");
  CHECK(o.fallback_after == 40);
  CHECK(o.fallback_max_iterations == 7);
  CHECK(o.fallback_try_iterations == 3);
  CHECK(o.solver_options.record_history == false);
  CHECK(o.friction.groups == 3);
  CHECK(o.friction.mu == options.friction.mu);

  const StepHistory &h = sim.history(), &g = back.history();
  CHECK(g.size() == 600);
  CHECK(h.iterations == g.iterations);
  CHECK(h.error == g.error);
  CHECK(h.seconds == g.seconds);
  CHECK(h.solve_seconds == g.solve_seconds);
  CHECK(h.contacts == g.contacts);
  CHECK(h.status == g.status);
}

TEST_CASE("a run continues bit for bit after save and load", "[snapshot]") {
  const int N = 300;
  Simulation straight(mixed_packing(), mixed_options());
  Simulation first_half(mixed_packing(), mixed_options());
  for (int n = 0; n < N; ++n) {
    straight.step();
    first_half.step();
  }
  test::TempDir dir;
  write_snapshot(dir.file("half.h5"), first_half);
  Snapshot resumed = read_snapshot(dir.file("half.h5"));
  int iterations = 0;
  for (int n = 0; n < N; ++n) {
    const StepReport a = straight.step(), b = resumed.simulation.step();
    REQUIRE(a.solver.iterations == b.solver.iterations);
    REQUIRE(a.solver.error == b.solver.error);
    iterations += a.solver.iterations;
  }
  CHECK(iterations > N);  // the steps really solved something
  check_same_state(straight, resumed.simulation);
  CHECK(resumed.simulation.history().size() == 2 * N);
}

TEST_CASE("bad snapshot files are refused with one line naming the file", "[snapshot]") {
  test::TempDir dir;
  const std::string good = dir.file("good.h5"), path = dir.file("bad.h5");
  Simulation sim(mixed_packing(), mixed_options());
  for (int n = 0; n < 20; ++n) sim.step();
  write_snapshot(good, sim);
  const auto copy = [&] {
    std::filesystem::copy_file(good, path, std::filesystem::copy_options::overwrite_existing);
  };
  const auto refused = [&](const std::string& what) {
    try {
      read_snapshot(path);
    } catch (const SnapshotError& e) {
      const std::string message = e.what();
      CHECK(message.rfind(path + ": ", 0) == 0);
      CHECK(message.find('\n') == std::string::npos);
      CHECK_THAT(message, Catch::Contains(what));
      return;
    }
    FAIL("read_snapshot accepted a bad file: expected '" << what << "'");
  };

  SECTION("no such file") { refused("no such file"); }
  SECTION("not HDF5") {
    std::ofstream(path) << "x, y\n1, 2\n";
    refused("not an HDF5 file");
  }
  SECTION("another HDF5 file") {
    std::filesystem::copy_file(test::shared_problem("Capsules-i125-1213.hdf5"), path);
    refused("/format: missing dataset");
  }
  SECTION("a missing dataset") {
    copy();
    EditFile(path).remove("/bodies/mass");
    refused("/bodies/mass: missing dataset");
  }
  SECTION("a wrong shape") {
    copy();
    EditFile(path).replace_ints("/bodies/control", std::vector<int>(3 * sim.bodies().size(), 0),
                                {static_cast<hsize_t>(3 * sim.bodies().size())});
    refused("/bodies/control: shape differs");
  }
  SECTION("an unknown shape code") {
    copy();
    std::vector<int> shapes(sim.bodies().size(), 0);
    shapes[4] = 7;
    EditFile(path).replace_ints("/bodies/shape", shapes, {shapes.size()});
    refused("/bodies/shape: entry 4 is 7");
  }
  SECTION("a contact naming a missing body") {
    copy();
    std::vector<int> bodies(sim.contacts().body_i.begin(), sim.contacts().body_i.end());
    bodies[0] = 999;
    EditFile(path).replace_ints("/contacts/body_i", bodies, {bodies.size()});
    refused("/contacts/body_i: entry 0 is 999");
  }
  SECTION("invalid options") {
    copy();
    EditFile(path).replace_double("/options/theta", 2.0);
    refused("step options: theta must be in [0.5, 1]");
  }
  SECTION("a newer version") {
    copy();
    EditFile(path).replace_ints("/version", {2}, {1});
    refused("/version: version 2");
  }
}

TEST_CASE("writing a snapshot into a missing folder fails with the path", "[snapshot]") {
  Simulation sim(mixed_packing(), mixed_options());
  test::TempDir dir;
  const std::string path = dir.file("missing/state.h5");
  CHECK_THROWS_AS(write_snapshot(path, sim), SnapshotError);
  CHECK_THROWS_WITH(write_snapshot(path, sim), Catch::StartsWith(path + ": cannot create the temporary file"));
}
