// Geometric deposition (paper section II.C): no overlaps, every disk supported, sizes
// uniform by volume fraction.
#include <catch2/catch.hpp>

#include "experiments/granular/deposition.hpp"

#include <cmath>

using namespace nscd;

TEST_CASE("polydisperse radii: equal total area per size class", "[deposition]") {
  const double a = 1.0, b = 3.0;
  const auto radii = polydisperse_radii(200000, a, b, 7);
  const int classes = 4;
  std::vector<double> area(classes, 0.0);
  double total = 0.0;
  for (double r : radii) {
    REQUIRE(r >= a);
    REQUIRE(r <= b);
    const int k = std::min(classes - 1, static_cast<int>((r - a) / (b - a) * classes));
    area[k] += r * r;
    total += r * r;
  }
  for (double x : area) CHECK(x / total == Approx(1.0 / classes).epsilon(0.03));
}

TEST_CASE("deposition: no overlaps, every disk supported, inside the box", "[deposition]") {
  DepositionOptions o;
  o.particles = 600;
  o.r_min = 1.0;
  o.seed = 3;
  double width = 0.0;
  const auto disks = deposit_disks(o, &width);
  REQUIRE(static_cast<int>(disks.size()) == o.particles);
  const double tol = 1e-9;
  int on_floor = 0;
  for (std::size_t k = 0; k < disks.size(); ++k) {
    const auto& d = disks[k];
    INFO("disk " << k);
    CHECK(d.x >= d.radius - tol);
    CHECK(d.x <= width - d.radius + tol);
    CHECK(d.y >= d.radius - tol);
    // Supports: the floor, a side wall, and disks placed before it that it touches.
    int supports = 0;
    bool floor = std::abs(d.y - d.radius) < tol;
    bool wall = std::abs(d.x - d.radius) < tol || std::abs(d.x - (width - d.radius)) < tol;
    for (std::size_t j = 0; j < k; ++j) {
      const double dist = std::hypot(d.x - disks[j].x, d.y - disks[j].y);
      CHECK(dist >= d.radius + disks[j].radius - tol);  // no overlap
      if (dist < d.radius + disks[j].radius + tol && disks[j].y < d.y) ++supports;
    }
    on_floor += floor;
    CHECK((floor || (wall && supports >= 1) || supports >= 2));
  }
  CHECK(on_floor > 0);
}

TEST_CASE("deposition is deterministic given the seed", "[deposition]") {
  DepositionOptions o;
  o.particles = 200;
  const auto a = deposit_disks(o), b = deposit_disks(o);
  REQUIRE(a.size() == b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    CHECK(a[k].x == b[k].x);
    CHECK(a[k].y == b[k].y);
  }
  o.seed = 2;
  CHECK(deposit_disks(o)[5].x != a[5].x);
}

TEST_CASE("deposition rejects bad options", "[deposition]") {
  DepositionOptions o;
  o.particles = 0;
  CHECK_THROWS_AS(deposit_disks(o), std::invalid_argument);
  o = DepositionOptions{};
  o.r_min = -1.0;
  CHECK_THROWS_AS(deposit_disks(o), std::invalid_argument);
}
