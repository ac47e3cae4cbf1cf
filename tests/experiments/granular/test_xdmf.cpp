// XDMF descriptions of a packing (experiments/granular/xdmf.hpp): the arrays by hand on a small
// scene, the XML checked by scripts/check_xdmf.py (well-formed, every referenced HDF5
// dataset present with the stated dimensions), and a broken file caught by the checker.
#include <catch2/catch.hpp>

#include "contact/snapshot.hpp"
#include "experiments/granular/xdmf.hpp"
#include "support.hpp"

#include <hdf5.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

using namespace nscd;
using namespace nscd::test;
namespace fs = std::filesystem;

namespace {

constexpr double h = 2e-4;

std::vector<float> read_floats(const std::string& file, const std::string& dataset) {
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  REQUIRE(f >= 0);
  const hid_t d = H5Dopen2(f, dataset.c_str(), H5P_DEFAULT);
  REQUIRE(d >= 0);
  const hid_t space = H5Dget_space(d);
  std::vector<float> out(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
  REQUIRE(H5Dread(d, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) >= 0);
  H5Sclose(space);
  H5Dclose(d);
  H5Fclose(f);
  return out;
}

bool have_h5py() { return run_command("/usr/bin/python3 -c 'import h5py, numpy'").exit_code == 0; }

std::string checker() { return "/usr/bin/python3 " + source_dir() + "/scripts/check_xdmf.py "; }

// A disk and an RCR on a floor: the disk on the RCR's side (cs), the RCR flat on the
// floor (an ss pair of two points), and a zero-force contact between the disk and the floor.
struct Scene {
  Bodies bodies;
  Contacts contacts;
  Scene() {
    const int floor = bodies.add_wall(-1.0, -0.05, 1.0, -0.05, 0.1);
    const int rod = bodies.add_rcr(0.0, 0.1, 0.0, 0.1, 0.3, 1.0);
    const int disk = bodies.add_disk(0.0, 0.3, 0.1, 1.0);
    bodies.vx[disk] = 0.5;
    bodies.omega[rod] = 2.0;
    const int a = contacts.add(rod, floor, -0.3, 0.0, 0.0, 1.0, 0.0, ContactType::ss, 0, contact_key(rod, floor, 8));
    contacts.add(rod, floor, 0.3, 0.0, 0.0, 1.0, 0.0, ContactType::ss, a, contact_key(rod, floor, 9));
    contacts.rn[0] = 1.0 * h;
    contacts.rn[1] = 2.0 * h;
    contacts.rt[1] = -0.5 * h;
    const int b = contacts.add(disk, rod, 0.0, 0.2, 0.0, 1.0, 0.0, ContactType::cs, 2, contact_key(disk, rod, 1));
    contacts.rn[b] = 1.5 * h;
    contacts.rt[b] = 0.25 * h;
    contacts.add(disk, floor, 0.5, 0.0, 0.0, 1.0, 0.2, ContactType::cs, 3, contact_key(disk, floor, 1));
  }
};

}  // namespace

TEST_CASE("xdmf: the arrays of a small scene by hand", "[xdmf]") {
  TempDir tmp;
  const Scene scene;
  const std::string snapshot = tmp.file("snapshots/state.h5");
  fs::create_directories(tmp.file("snapshots"));
  write_xdmf(snapshot, scene.bodies, scene.contacts, h, 1.25);
  const XdmfPaths paths = xdmf_paths(snapshot);
  CHECK(paths.xml == tmp.file("snapshots/state.xdmf"));
  CHECK(paths.data == tmp.file("snapshots/xdmf/state.h5"));
  CHECK(paths.data_reference == "xdmf/state.h5");
  REQUIRE(fs::exists(paths.xml));
  REQUIRE(fs::exists(paths.data));
  for (const auto& entry : fs::directory_iterator(tmp.file("snapshots")))
    CHECK(entry.path().string().find(".tmp.") == std::string::npos);  // nothing temporary left

  // Particles: the RCR (body 1) and the disk (body 2); walls are a grid of their own.
  CHECK(read_floats(paths.data, "/particles/points") == std::vector<float>{0.0f, 0.1f, 0.0f, 0.0f, 0.3f, 0.0f});
  CHECK(read_floats(paths.data, "/particles/velocity") == std::vector<float>{0, 0, 0, 0.5f, 0, 0});
  CHECK(read_floats(paths.data, "/particles/angular_velocity") == std::vector<float>{2.0f, 0.0f});
  CHECK(read_floats(paths.data, "/particles/circumscribed_radius") == std::vector<float>{0.4f, 0.1f});
  const auto eta = read_floats(paths.data, "/particles/eta");
  CHECK(eta[0] == Approx(0.75));  // (L/2) / R = 0.3 / 0.4
  CHECK(eta[1] == 0.0f);
  CHECK(read_floats(paths.data, "/walls/points") == std::vector<float>{-1.0f, -0.05f, 0.0f, 1.0f, -0.05f, 0.0f});
  // Contacts: the ss pair once (its resultant), the cs contact, the contact at rest.
  const auto fn = read_floats(paths.data, "/contacts/normal_force");
  const auto ft = read_floats(paths.data, "/contacts/tangential_force");
  REQUIRE(fn.size() == 3);
  CHECK(fn[0] == Approx(3.0));
  CHECK(ft[0] == Approx(-0.5));
  CHECK(fn[1] == Approx(1.5));
  CHECK(ft[1] == Approx(0.25));
  CHECK(fn[2] == 0.0f);
  // t = (-n_y, n_x) = (-1, 0) for n = (0, 1): F = f_n n + f_t t.
  const auto force = read_floats(paths.data, "/contacts/force");
  CHECK(force[0] == Approx(0.5));
  CHECK(force[1] == Approx(3.0));
  // The RCR-floor segment ends at the wall's contact point (the mean of the pair's points).
  const auto ends = read_floats(paths.data, "/contacts/points");
  CHECK(std::vector<float>(ends.begin(), ends.begin() + 6) == std::vector<float>{0.0f, 0.1f, 0.0f, 0.0f, 0.0f, 0.0f});
  CHECK(std::vector<float>(ends.begin() + 6, ends.begin() + 12) ==
        std::vector<float>{0.0f, 0.3f, 0.0f, 0.0f, 0.1f, 0.0f});
  const std::string xml = read_file(paths.xml);
  CHECK_THAT(xml, Catch::Matchers::Contains("<Time Value=\"1.25\"/>"));
  CHECK_THAT(xml, Catch::Matchers::Contains("xdmf/state.h5:/contacts/normal_force"));

  if (!have_h5py()) {
    WARN("/usr/bin/python3 lacks h5py or numpy: the XML checks are skipped");
    return;
  }
  const auto ok = run_command(checker() + paths.xml);
  INFO(ok.output);
  CHECK(ok.exit_code == 0);
  CHECK_THAT(ok.output, Catch::Matchers::Contains("particles (Polyvertex, 2 points, 2 elements"));
  CHECK_THAT(ok.output, Catch::Matchers::Contains("contacts (Polyline, 6 points, 3 elements"));

  // The checker catches a wrong dimension, a missing dataset and broken XML.
  auto broken = [&](const std::string& from, const std::string& to) {
    std::string text = xml;
    const auto at = text.find(from);
    REQUIRE(at != std::string::npos);
    text.replace(at, from.size(), to);
    std::ofstream(tmp.file("snapshots/broken.xdmf")) << text;
    return run_command(checker() + tmp.file("snapshots/broken.xdmf"));
  };
  const auto dims = broken("Dimensions=\"3 3\"", "Dimensions=\"4 3\"");
  CHECK(dims.exit_code == 1);
  CHECK_THAT(dims.output, Catch::Matchers::Contains("Dimensions say (4, 3)"));
  const auto missing = broken("/contacts/normal_force", "/contacts/no_such_force");
  CHECK(missing.exit_code == 1);
  CHECK_THAT(missing.output, Catch::Matchers::Contains("has no dataset /contacts/no_such_force"));
  const auto unclosed = broken("</Domain>", "");
  CHECK(unclosed.exit_code == 1);
  CHECK_THAT(unclosed.output, Catch::Matchers::Contains("not well-formed XML"));
  CHECK(run_command(checker() + tmp.file("none.xdmf")).exit_code == 2);
}

TEST_CASE("xdmf: a biaxial run writes one beside every snapshot, each well-formed", "[xdmf][biaxial]") {
  TempDir tmp;
  const std::string out = tmp.file("run");
  const auto r = run_command(nscd_binary() +
                             " biaxial --preset quick --eta 0.3 --set particles=40,eps_q_max=0.02,series_every=10"
                             " --quiet --no-plots --out " + out);
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  std::vector<std::string> xmls;
  for (const auto& entry : fs::directory_iterator(out + "/snapshots")) {
    if (entry.path().extension() != ".h5") continue;
    const XdmfPaths paths = xdmf_paths(entry.path().string());
    CHECK(fs::exists(paths.xml));
    CHECK(fs::exists(paths.data));
    xmls.push_back(paths.xml);
  }
  CHECK(xmls.size() >= 3);  // compacted.h5, eps_q_0.0100.h5, eps_q_0.0200.h5
  // The summary reads the snapshots only, not the XDMF files beside them.
  CHECK(fs::exists(out + "/summary.toml"));
  if (!have_h5py()) {
    WARN("/usr/bin/python3 lacks h5py or numpy: the XML checks are skipped");
    return;
  }
  std::string all;
  for (const auto& x : xmls) all += x + " ";
  const auto check = run_command(checker() + all);
  INFO(check.output);
  CHECK(check.exit_code == 0);
  // xdmf = 0: none.
  const std::string bare = tmp.file("bare");
  REQUIRE(run_command(nscd_binary() + " biaxial --preset quick --eta 0.3 --set particles=40,eps_q_max=0,xdmf=0"
                      " --quiet --no-plots --out " + bare).exit_code == 0);
  CHECK(!fs::exists(bare + "/snapshots/compacted.xdmf"));
  CHECK(!fs::exists(bare + "/snapshots/xdmf"));
}
