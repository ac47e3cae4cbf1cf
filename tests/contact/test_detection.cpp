#include "contact/detection.hpp"
#include "contact/geometry.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>
#include <string>

using nscd::Bodies;
using nscd::contact_key;
using nscd::Contacts;
using nscd::ContactType;
using nscd::DetectionOptions;

namespace {

constexpr double pi = 3.14159265358979323846;

// First difference between two contact lists, or "" when they agree (keys, bodies,
// types and groups exactly; gaps, normals and points to 1e-12).
std::string difference(const Contacts& a, const Contacts& b) {
  std::ostringstream why;
  if (a.size() != b.size()) {
    why << "sizes " << a.size() << " and " << b.size();
    return why.str();
  }
  for (int k = 0; k < a.size(); ++k) {
    const bool same = a.key[k] == b.key[k] && a.body_i[k] == b.body_i[k] && a.body_j[k] == b.body_j[k] &&
                      a.type[k] == b.type[k] && a.group[k] == b.group[k] &&
                      std::abs(a.gap[k] - b.gap[k]) <= 1e-12 && std::abs(a.nx[k] - b.nx[k]) <= 1e-12 &&
                      std::abs(a.ny[k] - b.ny[k]) <= 1e-12 && std::abs(a.px[k] - b.px[k]) <= 1e-12 &&
                      std::abs(a.py[k] - b.py[k]) <= 1e-12;
    if (!same) {
      why << "contact " << k << ": (" << a.body_i[k] << ", " << a.body_j[k] << ", key " << a.key[k] << ", gap "
          << a.gap[k] << ") vs (" << b.body_i[k] << ", " << b.body_j[k] << ", key " << b.key[k] << ", gap "
          << b.gap[k] << ")";
      return why.str();
    }
  }
  return "";
}

DetectionOptions with_alert(double alert) {
  DetectionOptions o;
  o.alert_distance = alert;
  return o;
}

// Detects with a fresh grid detector and checks the brute force agrees. The default
// alert distance 0.1 keeps touching pairs (gap 0 < alert).
Contacts detect(const Bodies& bodies, const DetectionOptions& options = with_alert(0.1)) {
  Contacts grid, brute;
  nscd::ContactDetector detector;
  detector.detect(bodies, options, grid);
  nscd::detect_contacts_brute_force(bodies, options, brute);
  REQUIRE(difference(grid, brute) == "");
  return grid;
}

// Checks contact k against the expected pair, feature, type, gap, normal and point.
void check_contact(const Contacts& c, int k, int i, int j, int feature, ContactType type, double gap, double nx,
                   double ny, double px, double py, double tol = 1e-14) {
  REQUIRE(k < c.size());
  CHECK(c.body_i[k] == i);
  CHECK(c.body_j[k] == j);
  CHECK(c.key[k] == contact_key(i, j, feature));
  CHECK(c.type[k] == type);
  CHECK(c.gap[k] == Approx(gap).epsilon(0.0).margin(tol));
  CHECK(c.nx[k] == Approx(nx).epsilon(0.0).margin(tol));
  CHECK(c.ny[k] == Approx(ny).epsilon(0.0).margin(tol));
  CHECK(c.px[k] == Approx(px).epsilon(0.0).margin(tol));
  CHECK(c.py[k] == Approx(py).epsilon(0.0).margin(tol));
  CHECK(c.rn[k] == 0.0);
  CHECK(c.rt[k] == 0.0);
}

}  // namespace

// ----------------------------------------------------------------------------
// Segment closest points

TEST_CASE("closest_segment_parameters agrees with a dense search", "[detection]") {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const auto distance = [](const nscd::CoreSegment& a, const nscd::CoreSegment& b, double s, double t) {
    return std::hypot(a.cx + s * a.ux - b.cx - t * b.ux, a.cy + s * a.uy - b.cy - t * b.uy);
  };
  for (int trial = 0; trial < 2000; ++trial) {
    const double ta = pi * u(rng);
    // Every 4th pair parallel, every 5th with a point segment.
    const double tb = trial % 4 == 0 ? ta + (trial % 8 == 0 ? pi : 0.0) : pi * u(rng);
    const nscd::CoreSegment a{u(rng), u(rng), std::cos(ta), std::sin(ta), trial % 5 == 0 ? 0.0 : 1.0 + u(rng)};
    const nscd::CoreSegment b{u(rng), u(rng), std::cos(tb), std::sin(tb), 0.5 + 0.5 * u(rng)};
    const auto [s, t] = nscd::closest_segment_parameters(a, b);
    REQUIRE(std::abs(s) <= a.half_length);
    REQUIRE(std::abs(t) <= b.half_length);
    // Best t for each of many s (the distance to a segment is exact by projection).
    double best = std::numeric_limits<double>::infinity();
    for (int k = 0; k <= 4000; ++k) {
      const double sk = a.half_length * (2.0 * k / 4000.0 - 1.0);
      const double px = a.cx + sk * a.ux - b.cx, py = a.cy + sk * a.uy - b.cy;
      const double tk = std::clamp(px * b.ux + py * b.uy, -b.half_length, b.half_length);
      best = std::min(best, distance(a, b, sk, tk));
    }
    REQUIRE(distance(a, b, s, t) <= best + 1e-12);
    REQUIRE(distance(a, b, s, t) >= best - 1e-3 * a.half_length);
  }
}

// ----------------------------------------------------------------------------
// Hand-placed pairs

TEST_CASE("disk-disk: touching, overlapping, within and beyond the alert distance", "[detection]") {
  SECTION("touching: gap exactly 0, normal from j to i") {
    Bodies b;
    b.add_disk(0.0, 0.0, 1.0, 1.0);
    b.add_disk(2.0, 0.0, 1.0, 1.0);
    const Contacts c = detect(b);
    REQUIRE(c.size() == 1);
    CHECK(c.gap[0] == 0.0);
    CHECK(c.group[0] == 0);
    check_contact(c, 0, 0, 1, 0, ContactType::cc, 0.0, -1.0, 0.0, 1.0, 0.0, 0.0);
  }
  SECTION("overlapping: point halfway across the overlap") {
    Bodies b;
    b.add_disk(0.0, 0.0, 1.0, 1.0);
    b.add_disk(1.5, 0.0, 1.0, 1.0);
    const Contacts c = detect(b);
    REQUIRE(c.size() == 1);
    check_contact(c, 0, 0, 1, 0, ContactType::cc, -0.5, -1.0, 0.0, 0.75, 0.0);
  }
  SECTION("alert distance 0: touching is not a contact (gap < alert strictly), overlapping is") {
    Bodies b;
    b.add_disk(0.0, 0.0, 1.0, 1.0);
    b.add_disk(2.0, 0.0, 1.0, 1.0);
    CHECK(detect(b, with_alert(0.0)).size() == 0);
    b.x[1] = 1.999;
    CHECK(detect(b, with_alert(0.0)).size() == 1);
  }
  SECTION("separated by 1: a contact only when the alert distance exceeds the gap") {
    Bodies b;
    b.add_disk(0.0, 0.0, 2.0, 1.0);
    b.add_disk(3.0, 4.0, 2.0, 1.0);
    CHECK(detect(b, with_alert(0.0)).size() == 0);
    CHECK(detect(b, with_alert(1.0)).size() == 0);  // gap < alert, strictly
    const Contacts c = detect(b, with_alert(1.5));
    REQUIRE(c.size() == 1);
    check_contact(c, 0, 0, 1, 0, ContactType::cc, 1.0, -0.6, -0.8, 1.5, 2.0);
  }
  SECTION("coincident centres: a unit normal, never NaN") {
    Bodies b;
    b.add_disk(1.0, 1.0, 0.5, 1.0);
    b.add_disk(1.0, 1.0, 0.5, 1.0);
    const Contacts c = detect(b);
    REQUIRE(c.size() == 1);
    CHECK(c.gap[0] == -1.0);
    CHECK(std::hypot(c.nx[0], c.ny[0]) == Approx(1.0));
    CHECK(c.key[0] == contact_key(0, 1, 0));
  }
}

TEST_CASE("rcr-rcr cap-cap, end to end", "[detection]") {
  Bodies b;
  b.add_rcr(2.0, 0.0, 0.0, 0.5, 0.5, 1.0);  // core [1.5, 2.5]: end 0 at x = 1.5
  b.add_rcr(0.0, 0.0, 0.0, 0.5, 0.5, 1.0);  // core [-0.5, 0.5]: end 1 at x = 0.5
  Contacts c = detect(b);
  REQUIRE(c.size() == 1);
  check_contact(c, 0, 0, 1, 2 * 0 + 1, ContactType::cc, 0.0, 1.0, 0.0, 1.0, 0.0);
  CHECK(c.gap[0] == 0.0);

  b.theta[1] = pi;  // j's end 0 now at x = +0.5
  c = detect(b);
  REQUIRE(c.size() == 1);
  check_contact(c, 0, 0, 1, 0, ContactType::cc, 0.0, 1.0, 0.0, 1.0, 0.0);
}

TEST_CASE("cap-side: a cap against the middle of a side", "[detection]") {
  SECTION("disk i on the side of rcr j") {
    Bodies b;
    b.add_disk(0.3, 1.0, 0.5, 1.0);
    b.add_rcr(0.0, 0.0, 0.0, 0.5, 1.0, 1.0);
    const Contacts c = detect(b);
    REQUIRE(c.size() == 1);
    check_contact(c, 0, 0, 1, 4, ContactType::cs, 0.0, 0.0, 1.0, 0.3, 0.5, 0.0);
  }
  SECTION("upright rcr i standing on the side of rcr j, on either end") {
    Bodies b;
    b.add_rcr(0.3, 1.8, 0.5 * pi, 0.5, 0.8, 1.0);  // end 0 (lower) at (0.3, 1.0)
    b.add_rcr(0.0, 0.0, 0.0, 0.5, 1.0, 1.0);
    Contacts c = detect(b);
    REQUIRE(c.size() == 1);
    check_contact(c, 0, 0, 1, 4 + 0, ContactType::cs, 0.0, 0.0, 1.0, 0.3, 0.5);
    b.theta[0] = -0.5 * pi;  // end 1 now lower
    c = detect(b);
    REQUIRE(c.size() == 1);
    check_contact(c, 0, 0, 1, 4 + 1, ContactType::cs, 0.0, 0.0, 1.0, 0.3, 0.5);
  }
  SECTION("cap of j on the side of i: normal points down, into i") {
    Bodies b;
    b.add_rcr(0.0, 0.0, 0.0, 0.5, 1.0, 1.0);
    b.add_rcr(-0.4, 1.7, -0.5 * pi, 0.5, 0.8, 1.0);  // end 1 lower, at (-0.4, 0.9)
    const Contacts c = detect(b);
    // The cap of j on i's side, and i's left cap within the alert distance of j's lower
    // cap (gap sqrt(0.6^2 + 0.9^2) - 1): two points of one group, ordered by feature.
    REQUIRE(c.size() == 2);
    const double d = std::sqrt(0.36 + 0.81);
    check_contact(c, 0, 0, 1, 1, ContactType::cc, d - 1.0, -0.6 / d, -0.9 / d, -0.4 - 0.6 / d * (0.5 + 0.5 * (d - 1.0)),
                  0.9 - 0.9 / d * (0.5 + 0.5 * (d - 1.0)), 1e-12);
    check_contact(c, 1, 0, 1, 6 + 1, ContactType::cs, -0.1, 0.0, -1.0, -0.4, 0.45);
    CHECK(c.group[0] == 0);
    CHECK(c.group[1] == 0);
  }
}

TEST_CASE("side-side: exactly parallel, two grouped contacts at the overlap ends", "[detection]") {
  SECTION("partial overlap [-0.5, 1]") {
    Bodies b;
    b.add_rcr(0.5, 1.0, 0.0, 0.5, 1.0, 1.0);  // core [-0.5, 1.5] at y = 1
    b.add_rcr(0.0, 0.0, 0.0, 0.5, 1.0, 1.0);  // core [-1, 1] at y = 0
    const Contacts c = detect(b);
    REQUIRE(c.size() == 2);
    check_contact(c, 0, 0, 1, 8, ContactType::ss, 0.0, 0.0, 1.0, -0.5, 0.5, 0.0);
    check_contact(c, 1, 0, 1, 9, ContactType::ss, 0.0, 0.0, 1.0, 1.0, 0.5, 0.0);
    CHECK(c.group[0] == 0);
    CHECK(c.group[1] == 0);
  }
  SECTION("i's core inside j's, overlapping by 0.1, i turned by pi") {
    Bodies b;
    b.add_rcr(0.2, 0.9, pi, 0.5, 0.5, 1.0);  // core [-0.3, 0.7]
    b.add_rcr(0.0, 0.0, 0.0, 0.5, 1.0, 1.0);
    const Contacts c = detect(b);
    REQUIRE(c.size() == 2);
    check_contact(c, 0, 0, 1, 8, ContactType::ss, -0.1, 0.0, 1.0, -0.3, 0.45);
    check_contact(c, 1, 0, 1, 9, ContactType::ss, -0.1, 0.0, 1.0, 0.7, 0.45);
  }
  SECTION("j turned by pi: the overlap ends swap features (abscissae along j's axis)") {
    Bodies b;
    b.add_rcr(0.5, 1.0, 0.0, 0.5, 1.0, 1.0);
    b.add_rcr(0.0, 0.0, pi, 0.5, 1.0, 1.0);
    const Contacts c = detect(b);
    REQUIRE(c.size() == 2);
    check_contact(c, 0, 0, 1, 8, ContactType::ss, 0.0, 0.0, 1.0, 1.0, 0.5);
    check_contact(c, 1, 0, 1, 9, ContactType::ss, 0.0, 0.0, 1.0, -0.5, 0.5);
  }
  SECTION("i below j: the normal still points from j to i") {
    Bodies b;
    b.add_rcr(0.5, -1.0, 0.0, 0.5, 1.0, 1.0);
    b.add_rcr(0.0, 0.0, 0.0, 0.5, 1.0, 1.0);
    const Contacts c = detect(b);
    REQUIRE(c.size() == 2);
    check_contact(c, 0, 0, 1, 8, ContactType::ss, 0.0, 0.0, -1.0, -0.5, -0.5);
    check_contact(c, 1, 0, 1, 9, ContactType::ss, 0.0, 0.0, -1.0, 1.0, -0.5);
  }
  SECTION("overlap of zero length: the caps touch, cc") {
    Bodies b;
    b.add_rcr(2.0, 1.0, 0.0, 0.5, 1.0, 1.0);  // core [1, 3]
    b.add_rcr(0.0, 0.0, 0.0, 0.5, 1.0, 1.0);  // core [-1, 1]
    const Contacts c = detect(b);
    REQUIRE(c.size() == 1);
    check_contact(c, 0, 0, 1, 2 * 0 + 1, ContactType::cc, 0.0, 0.0, 1.0, 1.0, 0.5, 0.0);
  }
  SECTION("cores on one line, overlapping: deterministic normal, both contacts") {
    Bodies b;
    b.add_rcr(0.5, 0.0, 0.0, 0.5, 1.0, 1.0);
    b.add_rcr(0.0, 0.0, 0.0, 0.5, 1.0, 1.0);
    const Contacts c = detect(b);
    REQUIRE(c.size() == 2);
    check_contact(c, 0, 0, 1, 8, ContactType::ss, -1.0, 0.0, 1.0, -0.5, 0.0);
    check_contact(c, 1, 0, 1, 9, ContactType::ss, -1.0, 0.0, 1.0, 1.0, 0.0);
  }
}

TEST_CASE("side-side: near parallel inside the tolerance is ss, just outside is cs", "[detection]") {
  const DetectionOptions options = with_alert(0.1);  // parallel_tolerance: the default 1e-3
  SECTION("tilt 0.9e-3: two contacts, each with its own gap") {
    const double tilt = 0.9e-3;
    Bodies b;
    b.add_rcr(0.0, 1.0, tilt, 0.5, 1.0, 1.0);
    b.add_rcr(0.0, 0.0, 0.0, 0.5, 1.0, 1.0);
    const Contacts c = detect(b, options);
    REQUIRE(c.size() == 2);
    // i's core ends (-+cos, 1 -+ sin) project to t = -+cos on j's axis.
    const double cos_t = std::cos(tilt), sin_t = std::sin(tilt);
    check_contact(c, 0, 0, 1, 8, ContactType::ss, -sin_t, 0.0, 1.0, -cos_t, 0.5 - 0.5 * sin_t);
    check_contact(c, 1, 0, 1, 9, ContactType::ss, sin_t, 0.0, 1.0, cos_t, 0.5 + 0.5 * sin_t);
    CHECK(c.group[1] == 0);
  }
  SECTION("tilt 1.1e-3: a cap-side contact at each end of i, grouped") {
    // Outside the side-side tolerance both caps of i still get a contact (the upper one
    // within the alert distance), so neither end can sink in while the other holds.
    const double tilt = 1.1e-3;
    Bodies b;
    b.add_rcr(0.0, 1.0, tilt, 0.5, 1.0, 1.0);
    b.add_rcr(0.0, 0.0, 0.0, 0.5, 1.0, 1.0);
    const Contacts c = detect(b, options);
    REQUIRE(c.size() == 2);
    const double cos_t = std::cos(tilt), sin_t = std::sin(tilt);
    check_contact(c, 0, 0, 1, 4 + 0, ContactType::cs, -sin_t, 0.0, 1.0, -cos_t, 0.5 - 0.5 * sin_t);
    check_contact(c, 1, 0, 1, 4 + 1, ContactType::cs, sin_t, 0.0, 1.0, cos_t, 0.5 + 0.5 * sin_t);
    CHECK(c.group[1] == 0);
  }
  SECTION("parallel_tolerance 0 still catches exact parallels") {
    DetectionOptions exact = with_alert(0.1);
    exact.parallel_tolerance = 0.0;
    Bodies b;
    b.add_rcr(0.5, 1.0, 0.0, 0.5, 1.0, 1.0);
    b.add_rcr(0.0, 0.0, 0.0, 0.5, 1.0, 1.0);
    const Contacts c = detect(b, exact);
    REQUIRE(c.size() == 2);
    CHECK(c.type[0] == ContactType::ss);
  }
}

TEST_CASE("crossing cores: one deterministic contact, unit normal", "[detection]") {
  Bodies b;
  b.add_rcr(0.1, 0.2, 0.5 * pi, 0.5, 1.0, 1.0);
  b.add_rcr(0.0, 0.0, 0.0, 0.5, 1.0, 1.0);
  const Contacts c = detect(b);
  REQUIRE(c.size() == 1);
  check_contact(c, 0, 0, 1, 10, ContactType::cs, -1.0, 0.0, 1.0, 0.1, 0.0);
}

TEST_CASE("walls: the particle is i, the normal points from the wall into it", "[detection]") {
  SECTION("disk on a wall's side, and at its end") {
    Bodies b;
    b.add_wall(-5.0, 0.0, 5.0, 0.0, 0.5);  // body 0, half thickness 0.25
    b.add_disk(1.0, 0.75, 0.5, 1.0);       // body 1, touching
    b.add_disk(5.5, 0.5, 0.5, 1.0);        // body 2, over the wall's end 1
    const Contacts c = detect(b);
    REQUIRE(c.size() == 2);
    check_contact(c, 0, 1, 0, 4, ContactType::cs, 0.0, 0.0, 1.0, 1.0, 0.25, 0.0);
    const double d = std::sqrt(0.5), h = std::sqrt(0.5);
    check_contact(c, 1, 2, 0, 2 * 0 + 1, ContactType::cc, d - 0.75, h, h, 5.0 + h * (0.25 + 0.5 * (d - 0.75)),
                  h * (0.25 + 0.5 * (d - 0.75)));
  }
  SECTION("rcr lying flat on a wall: ss at the ends of its core projected on the wall") {
    Bodies b;
    b.add_rcr(1.0, 0.75, 0.0, 0.5, 0.6, 1.0);  // body 0, core [0.4, 1.6]
    b.add_wall(-5.0, 0.0, 5.0, 0.0, 0.5);      // body 1
    b.add_rcr(4.8, 0.7, pi, 0.5, 0.6, 1.0);    // body 2, core [4.2, 5.4]: past the wall's end
    const Contacts c = detect(b);
    REQUIRE(c.size() == 4);
    check_contact(c, 0, 0, 1, 8, ContactType::ss, 0.0, 0.0, 1.0, 0.4, 0.25, 0.0);
    check_contact(c, 1, 0, 1, 9, ContactType::ss, 0.0, 0.0, 1.0, 1.6, 0.25, 0.0);
    CHECK(c.group[0] == 0);
    CHECK(c.group[1] == 0);
    check_contact(c, 2, 2, 1, 8, ContactType::ss, -0.05, 0.0, 1.0, 4.2, 0.225);
    check_contact(c, 3, 2, 1, 9, ContactType::ss, -0.05, 0.0, 1.0, 5.0, 0.225);
    CHECK(c.group[2] == 2);
    CHECK(c.group[3] == 2);
  }
  SECTION("pairs of walls, and of fully imposed bodies, are skipped") {
    Bodies b;
    b.add_wall(-1.0, 0.0, 1.0, 0.0, 0.2);
    b.add_wall(0.0, -1.0, 0.0, 1.0, 0.2);  // crosses the first
    const int disk = b.add_disk(0.0, 0.3, 0.25, 1.0);
    b.control[disk] = {nscd::DofControl::velocity, nscd::DofControl::velocity, nscd::DofControl::velocity};
    CHECK(detect(b).size() == 0);
    b.control[disk][2] = nscd::DofControl::free;
    const Contacts c = detect(b);
    REQUIRE(c.size() == 2);
    CHECK(c.body_i[0] == disk);
    CHECK(c.body_j[0] == 0);
    CHECK(c.body_j[1] == 1);
  }
}

TEST_CASE("an rcr with half length 0 is detected as a disk", "[detection]") {
  Bodies disks, rcrs;
  for (Bodies* b : {&disks, &rcrs}) {
    b->add_disk(0.2, 0.55, 0.3, 1.0);  // the body under test
    b->add_rcr(0.0, 0.0, 0.3, 0.4, 1.0, 1.0);
    b->add_disk(0.7, 0.9, 0.3, 1.0);
    b->add_wall(-3.0, 0.8, 3.0, 0.8, 0.2);
  }
  rcrs.shape[0] = nscd::ShapeKind::rcr;
  rcrs.theta[0] = 1.234;
  disks.theta[0] = 1.234;
  const Contacts a = detect(disks, with_alert(0.05)), c = detect(rcrs, with_alert(0.05));
  CHECK(a.size() == 6);  // every pair of the four bodies is in contact
  CHECK(difference(a, c) == "");
}

TEST_CASE("keys follow the same feature as a contact slides", "[detection]") {
  SECTION("ss pair sliding along a side keeps features 8 and 9") {
    for (double x = -1.4; x <= 1.4; x += 0.1) {
      Bodies b;
      b.add_rcr(x, 0.99, 0.0, 0.5, 0.5, 1.0);
      b.add_rcr(0.0, 0.0, 0.0, 0.5, 1.0, 1.0);
      const Contacts c = detect(b);
      REQUIRE(c.size() == 2);
      CHECK(c.key[0] == contact_key(0, 1, 8));
      CHECK(c.key[1] == contact_key(0, 1, 9));
    }
  }
  SECTION("disk rolling over a side keeps feature 4, then cc with j's end") {
    for (double x = -0.9; x <= 0.9; x += 0.1) {
      Bodies b;
      b.add_disk(x, 0.99, 0.5, 1.0);
      b.add_rcr(0.0, 0.0, 0.0, 0.5, 1.0, 1.0);
      const Contacts c = detect(b);
      REQUIRE(c.size() == 1);
      CHECK(c.key[0] == contact_key(0, 1, 4));
    }
    Bodies b;
    b.add_disk(1.2, 0.9, 0.5, 1.0);
    b.add_rcr(0.0, 0.0, 0.0, 0.5, 1.0, 1.0);
    const Contacts c = detect(b);
    REQUIRE(c.size() == 1);
    CHECK(c.key[0] == contact_key(0, 1, 1));
  }
}

// ----------------------------------------------------------------------------
// Random packings: the grid finds exactly what the brute force finds

namespace {

enum class Mix { disks, rcr_eta02, rcr_eta07, mixed };

// n particles of circumscribed radius R in [0.4, 0.6] at random positions (overlaps
// allowed) filling the box [0, side]^2 to a solid fraction of about `fraction`; a third
// of the orientations near multiples of pi/2 (within 1e-4, so that side-side pairs
// occur), a few particles with all DOFs imposed; four walls around the box, added before
// or after the particles.
Bodies random_packing(Mix mix, int n, double fraction, bool walls_first, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double etas[4] = {0.0, 0.2, 0.4, 0.7};
  std::vector<double> radius(n), eta(n);
  double area = 0.0;
  for (int k = 0; k < n; ++k) {
    radius[k] = 0.4 + 0.2 * unit(rng);
    eta[k] = mix == Mix::disks       ? 0.0
             : mix == Mix::rcr_eta02 ? 0.2
             : mix == Mix::rcr_eta07 ? 0.7
                                     : etas[static_cast<int>(4 * unit(rng)) % 4];
    const double cap = radius[k] * (1.0 - eta[k]), half = radius[k] * eta[k];
    area += pi * cap * cap + 4.0 * cap * half;
  }
  const double side = std::sqrt(area / fraction);
  Bodies b;
  const auto add_walls = [&] {
    b.add_wall(-0.5, 0.0, side + 0.5, 0.0, 0.2);
    b.add_wall(side, -0.5, side, side + 0.5, 0.2);
    b.add_wall(side + 0.5, side, -0.5, side, 0.2);
    b.add_wall(0.0, side + 0.5, 0.0, -0.5, 0.2);
  };
  if (walls_first) add_walls();
  for (int k = 0; k < n; ++k) {
    const double x = side * unit(rng), y = side * unit(rng);
    const double theta = unit(rng) < 1.0 / 3.0 ? 0.5 * pi * static_cast<int>(4 * unit(rng)) + 1e-4 * (2 * unit(rng) - 1)
                                               : 2.0 * pi * unit(rng);
    const double cap = radius[k] * (1.0 - eta[k]), half = radius[k] * eta[k];
    const int body = eta[k] == 0.0 ? b.add_disk(x, y, cap, 1.0) : b.add_rcr(x, y, theta, cap, half, 1.0);
    b.theta[body] = theta;
    if (unit(rng) < 0.02)
      b.control[body] = {nscd::DofControl::velocity, nscd::DofControl::velocity, nscd::DofControl::velocity};
  }
  if (!walls_first) add_walls();
  return b;
}

const char* mix_name(Mix mix) {
  return mix == Mix::disks ? "disks" : mix == Mix::rcr_eta02 ? "rcr 0.2" : mix == Mix::rcr_eta07 ? "rcr 0.7" : "mixed";
}

}  // namespace

TEST_CASE("grid detection equals brute force on random packings, detector reused", "[detection]") {
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int counts[3] = {0, 0, 0};
  int call = 0;
  nscd::ContactDetector detector;  // reused across packings of different sizes and across moves
  Contacts grid, brute;
  for (const Mix mix : {Mix::disks, Mix::rcr_eta02, Mix::rcr_eta07, Mix::mixed}) {
    for (const double alert : {0.0, 0.05}) {
      const int n = 300 + static_cast<int>(700 * unit(rng));
      Bodies b = random_packing(mix, n, 0.8, call++ % 2 == 0, rng);
      const DetectionOptions options = with_alert(alert);
      for (int move = 0; move < 4; ++move) {
        INFO(mix_name(mix) << ", N = " << n << ", alert " << alert << ", move " << move);
        detector.detect(b, options, grid);
        nscd::detect_contacts_brute_force(b, options, brute);
        if (move < 3) REQUIRE(grid.size() > n / 2);  // dense until the jump
        REQUIRE(difference(grid, brute) == "");
        for (int k = 0; k < grid.size(); ++k) {
          ++counts[static_cast<int>(grid.type[k])];
          REQUIRE(std::abs(std::hypot(grid.nx[k], grid.ny[k]) - 1.0) < 1e-14);
          REQUIRE(grid.gap[k] < alert + 1e-9 + (grid.type[k] == ContactType::ss ? 1e-3 : 0.0));
          if (k > 0) REQUIRE(grid.key[k] > grid.key[k - 1]);  // ordered by (i, j, feature)
        }
        // Move the particles: small steps, then one large jump that spreads them out.
        const double step = move == 2 ? 20.0 : 0.1;
        for (int k = 0; k < b.size(); ++k) {
          if (b.shape[k] == nscd::ShapeKind::wall) continue;
          b.x[k] += step * (2 * unit(rng) - 1);
          b.y[k] += step * (2 * unit(rng) - 1);
          b.theta[k] += 0.1 * (2 * unit(rng) - 1);
        }
      }
    }
  }
  CHECK(counts[static_cast<int>(ContactType::cc)] > 100);
  CHECK(counts[static_cast<int>(ContactType::cs)] > 100);
  CHECK(counts[static_cast<int>(ContactType::ss)] > 20);
}

// Bit for bit: every field of the contacts equal, in the same order.
bool identical(const Contacts& a, const Contacts& b) {
  return a.body_i == b.body_i && a.body_j == b.body_j && a.px == b.px && a.py == b.py && a.nx == b.nx &&
         a.ny == b.ny && a.gap == b.gap && a.type == b.type && a.group == b.group && a.key == b.key;
}

TEST_CASE("a Verlet list gives the grid's contacts bit for bit and rebuilds only when it must", "[detection]") {
  const int threads = GENERATE(1, 2);
  std::mt19937_64 rng(7 + threads);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  // 1100 particles: with 2 threads the narrow phase runs in two chunks (from 1024).
  Bodies b = random_packing(Mix::mixed, 1100, 0.8, threads == 2, rng);
  nscd::ContactDetector listed, grid;
  DetectionOptions with_list = with_alert(0.05), without = with_alert(0.05);
  with_list.verlet_skin = 0.1;
  Contacts a, c, brute;
  long long reused = 0;
  for (int call = 0; call < 80; ++call) {
    INFO("call " << call << ", " << threads << " threads");
    // The alert distance changes between calls (as the stepper's velocity-dependent one).
    with_list.alert_distance = without.alert_distance = call % 7 == 3 ? 0.08 : 0.05;
    listed.detect(b, with_list, a, threads);
    grid.detect(b, without, c, threads);
    REQUIRE(a.size() > 500);
    REQUIRE(identical(a, c));
    if (!listed.stats().list_rebuilt) ++reused;
    CHECK(listed.stats().listed_pairs >= listed.stats().candidate_pairs);
    if (call % 20 == 0) {
      nscd::detect_contacts_brute_force(b, without, brute);
      REQUIRE(difference(a, brute) == "");
    }
    // Small moves (a tenth of the skin per call at most), a jump of one particle, a changed
    // radius and a rotation of a long particle, each of which must force a rebuild.
    for (int k = 0; k < b.size(); ++k) {
      if (b.shape[k] == nscd::ShapeKind::wall) continue;
      b.x[k] += 0.01 * (2 * unit(rng) - 1);
      b.y[k] += 0.01 * (2 * unit(rng) - 1);
      b.theta[k] += 0.01 * (2 * unit(rng) - 1);
    }
    const int k = 4 + static_cast<int>(unit(rng) * 1000);
    const long long before = listed.stats().rebuilds;
    if (call == 30) b.x[k] += 0.3;
    if (call == 45) b.radius[k] *= 1.01;
    if (call == 60) {  // the longest core's particle, turned by 1 rad: its ends move by more than the skin
      int longest = k;
      for (int m = 0; m < b.size(); ++m)
        if (b.shape[m] != nscd::ShapeKind::wall && b.half_length[m] > b.half_length[longest]) longest = m;
      b.theta[longest] += 1.0;
    }
    if (call == 30 || call == 45 || call == 60) {
      listed.detect(b, with_list, a, threads);
      grid.detect(b, without, c, threads);
      CHECK(listed.stats().list_rebuilt);
      CHECK(listed.stats().rebuilds == before + 1);
      REQUIRE(identical(a, c));
    }
  }
  // The moves add up to the skin within some calls (a random walk), so the list is
  // rebuilt now and then, besides the three forced rebuilds, and reused on most calls.
  CHECK(reused > 40);
  CHECK(listed.stats().rebuilds >= 1 + 3 + 3);
  // Adding a body rebuilds; a skin of 0 is the grid every call.
  const long long before = listed.stats().rebuilds;
  b.add_disk(b.x[10] + 0.9, b.y[10], 0.45, 1.0);
  listed.detect(b, with_list, a, threads);
  grid.detect(b, without, c, threads);
  CHECK(listed.stats().rebuilds == before + 1);
  REQUIRE(identical(a, c));
  listed.detect(b, without, a, threads);
  CHECK(listed.stats().list_rebuilt);
  CHECK(listed.stats().listed_pairs == 0);
  REQUIRE(identical(a, c));
}

TEST_CASE("keys are stable under a tiny translation of all bodies", "[detection]") {
  std::mt19937_64 rng(99);
  Bodies b = random_packing(Mix::mixed, 800, 0.8, true, rng);
  const DetectionOptions options = with_alert(0.05);
  nscd::ContactDetector detector;
  Contacts before, after;
  detector.detect(b, options, before);
  for (int k = 0; k < b.size(); ++k) {
    b.x[k] += 1e-9;
    b.y[k] -= 2e-9;
  }
  detector.detect(b, options, after);
  REQUIRE(before.size() == after.size());
  CHECK(before.key == after.key);
  CHECK(before.type == after.type);
  CHECK(before.group == after.group);
}

TEST_CASE("grid edge cases: no particles, one, all in one cell, far apart", "[detection]") {
  nscd::ContactDetector detector;
  Contacts c, brute;
  const DetectionOptions options = with_alert(0.01);
  SECTION("empty and walls only") {
    Bodies b;
    detector.detect(b, options, c);
    CHECK(c.size() == 0);
    b.add_wall(0.0, 0.0, 1.0, 0.0, 0.1);
    b.add_wall(0.0, 0.0, 0.0, 1.0, 0.1);
    detector.detect(b, options, c);
    CHECK(c.size() == 0);
    CHECK(detector.stats().candidate_pairs == 0);
  }
  SECTION("one particle, alone and on a wall") {
    Bodies b;
    b.add_rcr(0.0, 0.3, 0.1, 0.2, 0.5, 1.0);
    detector.detect(b, options, c);
    CHECK(c.size() == 0);
    b.add_wall(-1.0, 0.0, 1.0, 0.0, 0.2);
    detector.detect(b, options, c);
    CHECK(c.size() == 1);
    CHECK(detector.stats().cells_x * detector.stats().cells_y == 1);
  }
  SECTION("all particles at one point") {
    Bodies b;
    for (int k = 0; k < 30; ++k) b.add_rcr(1.0, 1.0, 0.2 * k, 0.3, 0.1 * (k % 3), 1.0);
    detector.detect(b, options, c);
    nscd::detect_contacts_brute_force(b, options, brute);
    CHECK(difference(c, brute) == "");
    CHECK(c.size() >= 30 * 29 / 2);
    for (int k = 0; k < c.size(); ++k) CHECK(std::isfinite(c.nx[k] + c.ny[k] + c.px[k] + c.py[k] + c.gap[k]));
  }
  SECTION("far apart: the grid stays within 4 N cells") {
    Bodies b;
    b.add_disk(0.0, 0.0, 0.5, 1.0);
    b.add_disk(0.9, 0.0, 0.5, 1.0);
    b.add_disk(1e9, -1e9, 0.5, 1.0);
    b.add_disk(1e9 + 0.5, -1e9 + 0.5, 0.5, 1.0);
    b.add_disk(-3e8, 5e8, 0.5, 1.0);
    detector.detect(b, options, c);
    nscd::detect_contacts_brute_force(b, options, brute);
    CHECK(difference(c, brute) == "");
    CHECK(c.size() == 2);
    CHECK(detector.stats().cells_x * detector.stats().cells_y <= 4 * 5);
  }
}

TEST_CASE("detection time on 2000 RCR (eta 0.4), dense random packing", "[detection]") {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const int n = 2000;
  const double cap = 0.6 * 0.5, half = 0.4 * 0.5;  // R = 0.5, eta = 0.4
  const double side = std::sqrt(n * (pi * cap * cap + 4.0 * cap * half) / 0.85);
  Bodies b;
  for (int k = 0; k < n; ++k) b.add_rcr(side * unit(rng), side * unit(rng), 2.0 * pi * unit(rng), cap, half, 1.0);
  const DetectionOptions options = with_alert(0.01);
  nscd::ContactDetector detector;
  Contacts c, brute;
  detector.detect(b, options, c);
  nscd::detect_contacts_brute_force(b, options, brute);
  REQUIRE(difference(c, brute) == "");
  // Best and mean of 20 batches of 10 calls (the best is the one a busy machine disturbs least).
  double best = std::numeric_limits<double>::infinity(), total = 0.0;
  for (int batch = 0; batch < 20; ++batch) {
    const auto start = std::chrono::steady_clock::now();
    for (int k = 0; k < 10; ++k) detector.detect(b, options, c);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() / 10;
    best = std::min(best, seconds);
    total += seconds;
  }
  WARN("detect() on " << n << " RCR (eta 0.4, " << c.size() << " contacts, " << detector.stats().candidate_pairs
                      << " candidate pairs, grid " << detector.stats().cells_x << " x " << detector.stats().cells_y
                      << "): best " << best * 1e3 << " ms per call (" << best / n * 1e6 << " us per particle), mean "
                      << total / 20 * 1e3 << " ms");
}
