// nscd stress: every registered backend on families of hard, hand-made local problems.
//
//   nscd stress [--out FILE.csv] [--tol 1e-8] [--time-limit S]
//
// Each problem is built from a small rigid-body configuration (formulation.md §1):
// 2D bodies with DOFs (vx, vy, omega), 3D point masses with DOFs (vx, vy, vz); per
// contact a between body i and body j (or a fixed obstacle), with normal n pointing
// from j to i,
//     u_a = [n t]^T (v_i + omega_i k x (c - x_i) - v_j - omega_j k x (c - x_j)),
// so that H's columns are the rows above, W = H^T M^-1 H (assembled densely, then
// made sparse) and q = H^T v_free with an approaching free velocity.
//
// The error reported is recomputed with local_error on the returned r (not the
// backend's own report). A row is `nonfinite` when r or u holds a non-finite value
// (or has the wrong size) and not `honest` when the backend reported `converged`
// with the recomputed error above the tolerance. Exit code 0 when no row is
// non-finite, dishonest or threw, else 3.

#include "experiments/stress_command.hpp"

#include "experiments/cli.hpp"
#include "formulation/error.hpp"
#include "solvers/solver.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace nscd {

namespace {

const std::vector<cli::OptionSpec>& stress_options() {
  static const std::vector<cli::OptionSpec> specs = {
      {"out", true, "write the table as CSV to this file (atomically)", "FILE.csv"},
      {"tol", true, "solver tolerance (default 1e-8)", "T"},
      {"time-limit", true, "seconds of wall time per solve (default 10)", "S"},
      {"help", false, "show this help"},
  };
  return specs;
}

using Eigen::MatrixXd;
using Eigen::Vector2d;
using Eigen::Vector3d;

struct Case {
  std::string family;
  std::string parameter;
  LocalProblem problem;
};

std::string fmt(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", x);
  return buf;
}

// ---- 2D rigid bodies ------------------------------------------------------------

struct Body2 {
  Vector2d x;
  double m = 1.0, I = 1.0;
  Vector2d v = Vector2d::Zero();  // free velocity
  double w = 0.0;                 // free angular velocity
};

struct Contact2 {
  int i = 0;    // body on the side the normal points to
  int j = -1;   // other body, -1 for a fixed obstacle
  Vector2d c;   // contact point
  Vector2d n;   // unit normal, from j to i
  double mu = 0.5;
};

// W = H^T M^-1 H (dense, then sparse) and q = H^T v_free of d-dimensional contacts
// carrying their friction coefficient `mu` (formulation.md §2).
template <class Contact>
LocalProblem dense_local_problem(int d, const MatrixXd& H, const Vector& minv, const Vector& vfree,
                                 const std::vector<Contact>& contacts, const std::string& title) {
  const MatrixXd W = H.transpose() * minv.asDiagonal() * H;
  LocalProblem p;
  p.dimension = d;
  p.W = W.sparseView();
  p.q = H.transpose() * vfree;
  p.mu.resize(static_cast<Eigen::Index>(contacts.size()));
  for (std::size_t a = 0; a < contacts.size(); ++a) p.mu[static_cast<Eigen::Index>(a)] = contacts[a].mu;
  p.info.title = title;
  return p;
}

LocalProblem build2d(const std::vector<Body2>& bodies, const std::vector<Contact2>& contacts, const std::string& title) {
  const int nb = static_cast<int>(bodies.size());
  const int nc = static_cast<int>(contacts.size());
  MatrixXd H = MatrixXd::Zero(3 * nb, 2 * nc);
  for (int a = 0; a < nc; ++a) {
    const Contact2& k = contacts[a];
    const Vector2d n = k.n.normalized();
    const Vector2d t(-n.y(), n.x());
    const Vector2d e[2] = {n, t};
    for (int side = 0; side < 2; ++side) {
      const int b = side == 0 ? k.i : k.j;
      if (b < 0) continue;
      const double s = side == 0 ? 1.0 : -1.0;
      const Vector2d r = k.c - bodies[b].x;
      for (int l = 0; l < 2; ++l) {
        H(3 * b + 0, 2 * a + l) += s * e[l].x();
        H(3 * b + 1, 2 * a + l) += s * e[l].y();
        H(3 * b + 2, 2 * a + l) += s * (r.x() * e[l].y() - r.y() * e[l].x());
      }
    }
  }
  Vector minv(3 * nb), vfree(3 * nb);
  for (int b = 0; b < nb; ++b) {
    minv.segment<3>(3 * b) << 1.0 / bodies[b].m, 1.0 / bodies[b].m, 1.0 / bodies[b].I;
    vfree.segment<3>(3 * b) << bodies[b].v.x(), bodies[b].v.y(), bodies[b].w;
  }
  return dense_local_problem(2, H, minv, vfree, contacts, title);
}

Body2 disk(double x, double y, double radius, double m) {
  Body2 b;
  b.x = Vector2d(x, y);
  b.m = m;
  b.I = 0.5 * m * radius * radius;
  return b;
}

// A light disk (mass 1, radius 0.5) on a floor between two heavy ones (mass `ratio`,
// radius 1), also on the floor and squeezing it.
LocalProblem light_between_heavy(double ratio, double mu, double vscale = 1.0) {
  const double dx = std::sqrt(2.0);
  std::vector<Body2> b = {disk(0, 0.5, 0.5, 1.0), disk(-dx, 1, 1, ratio), disk(dx, 1, 1, ratio)};
  b[0].v = Vector2d(0.0, -1.0) * vscale;
  b[1].v = Vector2d(0.2, -1.0) * vscale;
  b[2].v = Vector2d(-0.2, -1.0) * vscale;
  b[0].w = 0.3 * vscale;
  std::vector<Contact2> c;
  c.push_back({0, -1, Vector2d(0, 0), Vector2d(0, 1), mu});
  c.push_back({1, -1, Vector2d(-dx, 0), Vector2d(0, 1), mu});
  c.push_back({2, -1, Vector2d(dx, 0), Vector2d(0, 1), mu});
  for (int h = 1; h <= 2; ++h) {
    const Vector2d n = (b[0].x - b[h].x).normalized();
    c.push_back({0, h, b[h].x + 1.0 * n, n, mu});
  }
  return build2d(b, c, "light disk between heavy ones");
}

// A 3x3 square pile of disks (diameter L, mass L^2) in a box (floor, two walls):
// 21 contacts (42 unknowns) for 27 DOFs. mu_of(a) gives contact a's coefficient.
template <class MuOf>
LocalProblem pile2d(double L, double vscale, MuOf mu_of, bool zero_normal = false) {
  std::vector<Body2> b;
  const double r = 0.5 * L;
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) {
      Body2 d = disk((0.5 + i) * L, (0.5 + j) * L, r, L * L);
      const int k = 3 * j + i;
      if (zero_normal) {
        d.w = (k == 4 ? 1.0 / L : 0.0) * vscale;  // only the centre disk spins: every q_N = 0
      } else {
        d.v = Vector2d(0.1 * std::sin(1.0 + k), -1.0 - 0.05 * std::cos(2.0 * k)) * vscale;
        d.w = 0.2 * std::sin(3.0 * k) / L * vscale;
      }
      b.push_back(d);
    }
  auto id = [](int i, int j) { return 3 * j + i; };
  std::vector<Contact2> c;
  for (int i = 0; i < 3; ++i) c.push_back({id(i, 0), -1, Vector2d((0.5 + i) * L, 0), Vector2d(0, 1), 0});
  for (int j = 0; j < 3; ++j) {
    c.push_back({id(0, j), -1, Vector2d(0, (0.5 + j) * L), Vector2d(1, 0), 0});
    c.push_back({id(2, j), -1, Vector2d(3 * L, (0.5 + j) * L), Vector2d(-1, 0), 0});
  }
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 2; ++i) c.push_back({id(i + 1, j), id(i, j), Vector2d((1 + i) * L, (0.5 + j) * L), Vector2d(1, 0), 0});
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 3; ++i) c.push_back({id(i, j + 1), id(i, j), Vector2d((0.5 + i) * L, (1 + j) * L), Vector2d(0, 1), 0});
  for (std::size_t a = 0; a < c.size(); ++a) c[a].mu = mu_of(static_cast<int>(a));
  return build2d(b, c, "3x3 pile in a box");
}

// A box (width 2, height 1, mass 1) on a floor on `points` contact points along its base
// (x in [-1, 1]); `duplicate` repeats every point.
LocalProblem box_on_floor(int points, bool duplicate, double mu, double shift = 0.0) {
  Body2 box;
  box.x = Vector2d(0, 0.5);
  box.m = 1.0;
  box.I = (4.0 + 1.0) / 12.0;
  box.v = Vector2d(0.3, -1.0);
  box.w = 0.2;
  std::vector<Contact2> c;
  for (int k = 0; k < points; ++k) {
    const double x = points == 1 ? 0.0 : -1.0 + 2.0 * k / (points - 1);
    c.push_back({0, -1, Vector2d(x, 0), Vector2d(0, 1), mu});
    if (duplicate) c.push_back({0, -1, Vector2d(x + shift, 0), Vector2d(0, 1), mu});
  }
  return build2d({box}, c, "box on a floor");
}

// A row of n disks (diameter 1) on a floor, pushed against a wall at x = 0: n collinear
// disk-disk/wall contacts plus n floor contacts.
LocalProblem row_on_wall(int n, double mu) {
  std::vector<Body2> b;
  for (int k = 0; k < n; ++k) {
    Body2 d = disk(0.5 + k, 0.5, 0.5, 1.0);
    d.v = Vector2d(-1.0 - 0.1 * k, -0.5);
    b.push_back(d);
  }
  std::vector<Contact2> c;
  c.push_back({0, -1, Vector2d(0, 0.5), Vector2d(1, 0), mu});
  for (int k = 1; k < n; ++k) c.push_back({k, k - 1, Vector2d(k, 0.5), Vector2d(1, 0), mu});
  for (int k = 0; k < n; ++k) c.push_back({k, -1, Vector2d(0.5 + k, 0), Vector2d(0, 1), mu});
  return build2d(b, c, "row of disks on a wall");
}

// A disk (radius 0.5) in the corner of a floor and a wall, pushed into it and spinning.
LocalProblem disk_in_corner(double mu) {
  Body2 d = disk(0.5, 0.5, 0.5, 1.0);
  d.v = Vector2d(-1.0, -1.0);
  d.w = 2.0;
  std::vector<Contact2> c = {{0, -1, Vector2d(0.5, 0), Vector2d(0, 1), mu}, {0, -1, Vector2d(0, 0.5), Vector2d(1, 0), mu}};
  return build2d({d}, c, "disk in a corner");
}

// A disk (radius 0.5) pushed down into a V groove whose walls are `angle_deg` from the vertical.
LocalProblem disk_in_wedge(double angle_deg, double mu) {
  const double a = angle_deg * M_PI / 180.0;
  Body2 d = disk(0, 0, 0.5, 1.0);
  d.v = Vector2d(0.1, -1.0);
  d.w = 0.5;
  const Vector2d n1(std::cos(a), std::sin(a)), n2(-std::cos(a), std::sin(a));
  std::vector<Contact2> c = {{0, -1, -0.5 * n1, n1, mu}, {0, -1, -0.5 * n2, n2, mu}};
  return build2d({d}, c, "disk wedged in a V groove");
}

// One disk on a floor through `copies` identical contacts.
LocalProblem disk_on_floor(int copies, Vector2d v, double w, double mu) {
  Body2 d = disk(0, 0.5, 0.5, 1.0);
  d.v = v;
  d.w = w;
  std::vector<Contact2> c;
  for (int k = 0; k < copies; ++k) c.push_back({0, -1, Vector2d(0, 0), Vector2d(0, 1), mu});
  return build2d({d}, c, "disk on a floor");
}

// ---- 3D point masses ------------------------------------------------------------

struct Body3 {
  Vector3d x;
  double m = 1.0;
  Vector3d v = Vector3d::Zero();
};

struct Contact3 {
  int i = 0, j = -1;
  Vector3d n;
  double mu = 0.5;
};

LocalProblem build3d(const std::vector<Body3>& bodies, const std::vector<Contact3>& contacts, const std::string& title) {
  const int nb = static_cast<int>(bodies.size());
  const int nc = static_cast<int>(contacts.size());
  MatrixXd H = MatrixXd::Zero(3 * nb, 3 * nc);
  for (int a = 0; a < nc; ++a) {
    const Vector3d n = contacts[a].n.normalized();
    const Vector3d e0 = std::abs(n.x()) < 0.9 ? Vector3d(1, 0, 0) : Vector3d(0, 1, 0);
    const Vector3d t1 = (e0 - e0.dot(n) * n).normalized();
    const Vector3d t2 = n.cross(t1);
    const Vector3d e[3] = {n, t1, t2};
    for (int side = 0; side < 2; ++side) {
      const int b = side == 0 ? contacts[a].i : contacts[a].j;
      if (b < 0) continue;
      const double s = side == 0 ? 1.0 : -1.0;
      for (int l = 0; l < 3; ++l) H.block<3, 1>(3 * b, 3 * a + l) += s * e[l];
    }
  }
  Vector minv(3 * nb), vfree(3 * nb);
  for (int b = 0; b < nb; ++b) {
    minv.segment<3>(3 * b).setConstant(1.0 / bodies[b].m);
    vfree.segment<3>(3 * b) = bodies[b].v;
  }
  return dense_local_problem(3, H, minv, vfree, contacts, title);
}

// Tetrahedral pile: three spheres (diameter 2L, mass base_mass) touching on a floor and
// one (mass 1) on top: 9 contacts (27 unknowns) for 12 DOFs.
template <class MuOf>
LocalProblem tetra3d(double base_mass, double L, double vscale, MuOf mu_of) {
  std::vector<Body3> b;
  const double R = 2.0 / std::sqrt(3.0);  // circumradius of the base triangle (side 2)
  for (int k = 0; k < 3; ++k) {
    const double th = 2.0 * M_PI * k / 3.0;
    Body3 s;
    s.x = Vector3d(R * std::cos(th), R * std::sin(th), 1.0) * L;
    s.m = base_mass;
    s.v = Vector3d(-0.2 * std::cos(th), -0.2 * std::sin(th) + 0.1, -1.0) * vscale;  // squeezing inward
    b.push_back(s);
  }
  Body3 top;
  top.x = Vector3d(0, 0, 1.0 + std::sqrt(4.0 - R * R)) * L;
  top.m = 1.0;
  top.v = Vector3d(0.3, -0.1, -1.0) * vscale;
  b.push_back(top);
  std::vector<Contact3> c;
  for (int k = 0; k < 3; ++k) c.push_back({k, -1, Vector3d(0, 0, 1), 0});
  for (int k = 0; k < 3; ++k) {
    const int l = (k + 1) % 3;
    c.push_back({k, l, (b[k].x - b[l].x).normalized(), 0});
  }
  for (int k = 0; k < 3; ++k) c.push_back({3, k, (b[3].x - b[k].x).normalized(), 0});
  for (std::size_t a = 0; a < c.size(); ++a) c[a].mu = mu_of(static_cast<int>(a));
  return build3d(b, c, "tetrahedral pile of point masses");
}

// One point mass on a floor through `copies` identical contacts.
LocalProblem point_on_floor(int copies, Vector3d v, double mu) {
  Body3 s;
  s.x = Vector3d(0, 0, 1);
  s.v = v;
  std::vector<Contact3> c;
  for (int k = 0; k < copies; ++k) c.push_back({0, -1, Vector3d(0, 0, 1), mu});
  return build3d({s}, c, "point mass on a floor");
}

// A point mass in a corner of three orthogonal planes, plus a duplicate of each plane
// tilted by `tilt` (near-parallel normals).
LocalProblem point_in_corner(double tilt, double mu) {
  Body3 s;
  s.x = Vector3d(1, 1, 1);
  s.v = Vector3d(-1.0, -0.7, -1.3);
  std::vector<Contact3> c = {{0, -1, Vector3d(1, 0, 0), mu}, {0, -1, Vector3d(0, 1, 0), mu}, {0, -1, Vector3d(0, 0, 1), mu}};
  if (tilt >= 0) {
    c.push_back({0, -1, Vector3d(1, tilt, 0), mu});
    c.push_back({0, -1, Vector3d(0, 1, tilt), mu});
    c.push_back({0, -1, Vector3d(tilt, 0, 1), mu});
  }
  return build3d({s}, c, "point mass in a corner");
}

// ---- the families ---------------------------------------------------------------

std::vector<Case> build_cases() {
  std::vector<Case> cases;
  auto add = [&](const std::string& family, const std::string& parameter, LocalProblem p) {
    cases.push_back({family, parameter, std::move(p)});
  };
  auto constant = [](double mu) { return [mu](int) { return mu; }; };
  const double mus[] = {0.0, 1e-3, 0.5, 1.0, 10.0};
  auto mixed = [&](int a) { return mus[a % 5]; };

  for (double ratio : {1.0, 1e2, 1e4, 1e6}) add("mass-ratio", "ratio=" + fmt(ratio), light_between_heavy(ratio, 0.5));
  for (double ratio : {1.0, 1e2, 1e4, 1e6})
    add("mass-ratio-3d", "ratio=" + fmt(ratio), tetra3d(ratio, 1.0, 1.0, constant(0.5)));

  for (double mu : mus) add("friction", "mu=" + fmt(mu), pile2d(1.0, 1.0, constant(mu)));
  add("friction", "mu=mixed", pile2d(1.0, 1.0, mixed));
  for (double mu : mus) add("friction", "wedge,mu=" + fmt(mu), disk_in_wedge(20.0, mu));
  for (double mu : mus) add("friction-3d", "mu=" + fmt(mu), tetra3d(1.0, 1.0, 1.0, constant(mu)));
  add("friction-3d", "mu=mixed", tetra3d(1.0, 1.0, 1.0, mixed));

  add("redundant", "box,2 points", box_on_floor(2, false, 0.5));
  add("redundant", "row of 8 on wall", row_on_wall(8, 0.5));
  add("redundant", "disk in corner", disk_in_corner(0.5));
  add("redundant", "disk in V wedge 20deg", disk_in_wedge(20.0, 0.5));
  add("redundant", "3x3 pile (21 contacts,27 dofs)", pile2d(1.0, 1.0, constant(0.5)));
  add("redundant-3d", "tetra pile (9 contacts,12 dofs)", tetra3d(1.0, 1.0, 1.0, constant(0.5)));
  add("redundant-3d", "point in corner", point_in_corner(-1.0, 0.5));

  for (double L : {1e-6, 1e-3, 1.0, 1e3}) add("scale", "size=" + fmt(L), pile2d(L, 1.0 / L, constant(0.5)));
  for (double s : {1e-3, 1.0, 1e3, 1e6, 1e9}) add("scale", "stress=" + fmt(s), pile2d(1.0, s, constant(0.5)));
  add("scale", "size=1e-6,stress=1e9", pile2d(1e-6, 1e9 / 1e-6, constant(0.5)));
  add("scale", "size=1e3,stress=1e-3", pile2d(1e3, 1e-3 / 1e3, constant(0.5)));
  for (double L : {1e-6, 1.0, 1e3}) add("scale-3d", "size=" + fmt(L), tetra3d(1.0, L, 1.0 / L, constant(0.5)));
  for (double s : {1e-3, 1e9}) add("scale-3d", "stress=" + fmt(s), tetra3d(1.0, 1.0, s, constant(0.5)));

  add("degenerate", "duplicate contact x2", disk_on_floor(2, Vector2d(0.5, -1.0), 0.0, 0.5));
  add("degenerate", "duplicate contact x5", disk_on_floor(5, Vector2d(0.5, -1.0), 0.0, 0.5));
  add("degenerate", "box,duplicate corners", box_on_floor(2, true, 0.5));
  add("degenerate", "box,corners 1e-12 apart", box_on_floor(2, true, 0.5, 1e-12));
  add("degenerate", "zero gap,sliding disk", disk_on_floor(1, Vector2d(1.0, 0.0), 0.0, 0.5));
  add("degenerate", "zero gap,pile spin only", pile2d(1.0, 1.0, constant(0.5), true));
  add("degenerate", "q=0", disk_on_floor(2, Vector2d(0.0, 0.0), 0.0, 0.5));
  add("degenerate", "parallel normals,box 4 points", box_on_floor(4, false, 0.5));
  add("degenerate", "parallel normals,box 9 points", box_on_floor(9, false, 0.5));
  add("degenerate-3d", "duplicate contact x3", point_on_floor(3, Vector3d(0.5, 0.2, -1.0), 0.5));
  add("degenerate-3d", "zero gap,sliding", point_on_floor(1, Vector3d(1.0, 0.5, 0.0), 0.5));
  add("degenerate-3d", "q=0", point_on_floor(2, Vector3d(0.0, 0.0, 0.0), 0.5));
  add("degenerate-3d", "corner,parallel duplicates", point_in_corner(0.0, 0.5));
  add("degenerate-3d", "corner,tilt 1e-8", point_in_corner(1e-8, 0.5));

  for (double V : {1e3, 1e6, 1e9, 1e12}) add("large-q", "pile,v=" + fmt(V), pile2d(1.0, V, constant(0.5)));
  add("large-q", "ratio=1e6,v=1e9", light_between_heavy(1e6, 0.5, 1e9));
  for (double V : {1e6, 1e12}) add("large-q-3d", "tetra,v=" + fmt(V), tetra3d(1.0, 1.0, V, constant(0.5)));
  return cases;
}

struct Row {
  std::string family, parameter, backend, status;
  int d = 0, contacts = 0, iterations = 0;
  double error = std::numeric_limits<double>::quiet_NaN();
  double seconds = 0.0;
  bool supported = true, nonfinite = false, honest = true, reported_converged = false, reached = false, threw = false;
};

bool all_finite(const Vector& x) { return x.allFinite(); }

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

}  // namespace

int stress_command(int argc, char** argv) {
  cli::Arguments args(argc, argv, 2, stress_options());
  if (args.has("help")) {
    std::cout << "usage: nscd stress [options]\n\nRuns every registered backend on families of hard hand-made local "
                 "problems (mass ratios,\nfriction, redundant contacts, scales, degeneracies, huge q) and checks that "
                 "none returns a\nnon-finite r or u or reports converged above the tolerance (exit code 3 if one "
                 "does).\n\noptions:\n"
              << cli::help_text(stress_options());
    return 0;
  }
  if (!args.positional().empty()) throw cli::UsageError("unexpected argument '" + args.positional().front() + "'");
  const double tol = args.positive("tol", 1e-8);
  const double time_limit = args.positive("time-limit", 10.0);
  const std::string out = args.text("out", "");
  if (!out.empty()) cli::check_writable(out, "out");

  SolverOptions options;
  options.tolerance = tol;
  options.max_iterations = 20000;
  options.time_limit = time_limit;
  options.record_history = false;
  if (const std::string why = options.validate(); !why.empty()) throw cli::UsageError(why);

  const std::vector<Case> cases = build_cases();
  const auto& registry = solver_registry();
  std::vector<Row> rows;
  const auto start = std::chrono::steady_clock::now();

  std::printf("nscd stress: %zu problems x %zu backends, tolerance %g, max_iterations %d, time limit %g s\n\n",
              cases.size(), registry.size(), tol, options.max_iterations, time_limit);
  std::printf("%-14s %-32s %2s %4s %-10s %-20s %7s %11s %9s %9s %6s\n", "family", "parameter", "d", "nc", "backend",
              "status", "iter", "error", "seconds", "nonfinite", "honest");
  for (const Case& c : cases) {
    const LocalProblem& p = c.problem;
    for (const SolverEntry& e : registry) {
      Row row;
      row.family = c.family;
      row.parameter = c.parameter;
      row.backend = e.name;
      row.d = p.dimension;
      row.contacts = p.contacts();
      const std::string why = unsupported_reason(e, p.dimension, p.contacts());
      if (!why.empty()) {
        row.supported = false;
        row.status = "unsupported";
      } else {
        Solution sol;
        SolverReport report;
        const auto t0 = std::chrono::steady_clock::now();
        try {
          auto solver = e.make();
          report = solver->solve(p, options, sol);
          row.status = to_string(report.status);
        } catch (const std::exception& ex) {
          row.threw = true;
          row.status = std::string("exception: ") + ex.what();
        }
        row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        row.iterations = report.iterations;
        row.reported_converged = !row.threw && report.converged();
        const bool sizes_ok = sol.r.size() == p.size() && sol.u.size() == p.size();
        row.nonfinite = !row.threw && (!sizes_ok || !all_finite(sol.r) || !all_finite(sol.u));
        if (!row.threw && !sizes_ok) row.status += " (wrong r/u size)";
        if (sol.r.size() == p.size() && all_finite(sol.r)) row.error = local_error(p, sol.r).error;
        row.reached = row.error <= tol;
        row.honest = !(row.reported_converged && !row.reached);
      }
      std::printf("%-14s %-32s %2d %4d %-10s %-20s %7d %11.3e %9.2e %9s %6s\n", row.family.c_str(),
                  row.parameter.c_str(), row.d, row.contacts, row.backend.c_str(), row.status.c_str(), row.iterations,
                  row.error, row.seconds, row.supported ? (row.nonfinite ? "yes" : "no") : "-",
                  row.supported ? (row.honest ? "yes" : "no") : "-");
      std::fflush(stdout);
      rows.push_back(row);
    }
  }

  if (!out.empty()) {
    std::ostringstream csv;
    csv << "family,parameter,d,contacts,backend,status,iterations,error,seconds,nonfinite,honest\n";
    csv.precision(6);
    for (const Row& r : rows)
      csv << csv_field(r.family) << ',' << csv_field(r.parameter) << ',' << r.d << ',' << r.contacts << ','
          << csv_field(r.backend) << ',' << csv_field(r.status) << ',' << r.iterations << ',' << std::scientific
          << r.error << ',' << r.seconds << std::defaultfloat << ',' << (r.supported ? (r.nonfinite ? "yes" : "no") : "")
          << ',' << (r.supported ? (r.honest ? "yes" : "no") : "") << '\n';
    cli::write_text_atomically(out, csv.str());
  }

  // Per backend.
  std::printf("\nPer backend (converged: reported; reached: recomputed error <= %g)\n", tol);
  std::printf("%-10s %6s %11s %9s %7s %9s %9s %10s %9s\n", "backend", "cases", "unsupported", "converged", "reached",
              "nonfinite", "dishonest", "exceptions", "seconds");
  int bad = 0;
  for (const SolverEntry& e : registry) {
    int n = 0, unsupported = 0, conv = 0, reached = 0, nonfinite = 0, dishonest = 0, threw = 0;
    double seconds = 0.0;
    for (const Row& r : rows) {
      if (r.backend != e.name) continue;
      if (!r.supported) {
        ++unsupported;
        continue;
      }
      ++n;
      conv += r.reported_converged;
      reached += r.reached;
      nonfinite += r.nonfinite;
      dishonest += !r.honest;
      threw += r.threw;
      seconds += r.seconds;
    }
    bad += nonfinite + dishonest + threw;
    std::printf("%-10s %6d %11d %9d %7d %9d %9d %10d %9.2f\n", e.name.c_str(), n, unsupported, conv, reached, nonfinite,
                dishonest, threw, seconds);
  }

  // Per family: does at least one backend reach tol on every problem of the family?
  std::printf("\nPer family (a problem is covered when at least one backend reached %g on it)\n", tol);
  std::vector<std::string> families;
  for (const Case& c : cases)
    if (std::find(families.begin(), families.end(), c.family) == families.end()) families.push_back(c.family);
  bool all_covered = true;
  for (const std::string& f : families) {
    int problems = 0, covered = 0;
    std::map<std::string, int> reached_by;
    std::map<std::string, double> seconds_by;
    std::vector<std::string> uncovered;
    for (const Case& c : cases) {
      if (c.family != f) continue;
      ++problems;
      bool any = false;
      double best = std::numeric_limits<double>::infinity();
      std::string best_backend;
      for (const Row& r : rows) {
        if (r.family != f || r.parameter != c.parameter || !r.supported) continue;
        if (r.reached) {
          any = true;
          ++reached_by[r.backend];
        }
        seconds_by[r.backend] += r.seconds;
        if (r.error < best) {
          best = r.error;
          best_backend = r.backend;
        }
      }
      if (any) {
        ++covered;
      } else {
        char buf[256];
        std::snprintf(buf, sizeof buf, "%s (best %s %.2e)", c.parameter.c_str(), best_backend.c_str(), best);
        uncovered.push_back(buf);
      }
    }
    std::string best;
    int best_count = -1;
    for (const SolverEntry& e : registry) {
      const int k = reached_by.count(e.name) ? reached_by[e.name] : 0;
      if (!seconds_by.count(e.name)) continue;
      if (k > best_count || (k == best_count && seconds_by[e.name] < seconds_by[best])) {
        best = e.name;
        best_count = k;
      }
    }
    // Does a single backend reach tol on every problem of the family?
    std::string every;
    for (const auto& [name, k] : reached_by)
      if (k == problems) every += (every.empty() ? "" : ",") + name;
    all_covered = all_covered && covered == problems;
    std::printf("  %-14s %2d problems, covered %2d; best %s (%d/%d); reaching tol on all: %s\n", f.c_str(), problems,
                covered, best.c_str(), best_count, problems, every.empty() ? "none" : every.c_str());
    for (const auto& u : uncovered) std::printf("      not reached by any backend: %s\n", u.c_str());
  }
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("\nAt least one backend reached %g on every problem of every family: %s\n", tol, all_covered ? "yes" : "NO");
  std::printf("Non-finite, dishonest or throwing results: %d  (%.1f s in all)\n", bad, total);
  if (!out.empty()) std::printf("CSV written to %s\n", out.c_str());
  return bad == 0 ? 0 : 3;
}

}  // namespace nscd
