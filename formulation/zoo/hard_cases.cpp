// The hard hand-made problems of the zoo (zoo.hpp): small rigid-body configurations,
// W = H^T M^-1 H assembled densely, q = H^T v_free.

#include "formulation/zoo/zoo.hpp"

#include <Eigen/Dense>

#include <cmath>
#include <cstdio>

namespace nscd::zoo {

namespace {

using Eigen::MatrixXd;
using Eigen::Vector2d;
using Eigen::Vector3d;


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
// carrying their friction coefficient `mu` (docs/formulation.md §2).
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

}  // namespace

// ---- the families ---------------------------------------------------------------

std::vector<HardCase> hard_cases() {
  std::vector<HardCase> cases;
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

}  // namespace nscd::zoo
