// ipm (solvers/ipm.cpp, solvers/ipm_soc.cpp): tight tolerances on the shared 2D and 3D problems, the body form on
// factors and on a global problem against the contact form, normal-only problems, and an
// honest status when the (kept for comparison) lagged friction term stalls.
#include <catch2/catch.hpp>

#include "formulation/error.hpp"
#include "formulation/fclib.hpp"
#include "solvers/solver.hpp"
#include "problems.hpp"
#include "support.hpp"

#include <random>

using namespace nscd;

namespace {

SolverOptions tight(double tolerance) {
  SolverOptions options;
  options.tolerance = tolerance;
  options.max_iterations = 200;
  return options;
}

// A random 2D rigid-body problem in body form: nb bodies (m, m, I), nc contacts between
// random pairs with unit normals, H built as the engine builds it (formulation.md §1).
GlobalProblem random_rigid_problem(int bodies, int contacts, double mu, std::mt19937& rng) {
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::uniform_int_distribution<int> pick(0, bodies - 1);
  GlobalProblem p;
  p.dimension = 2;
  const int n = 3 * bodies;
  p.M.resize(n, n);
  std::vector<Eigen::Triplet<double, int>> mass, h;
  for (int b = 0; b < bodies; ++b) {
    const double m = 0.5 + uniform(rng);
    mass.emplace_back(3 * b, 3 * b, m);
    mass.emplace_back(3 * b + 1, 3 * b + 1, m);
    mass.emplace_back(3 * b + 2, 3 * b + 2, 0.1 * m);
  }
  p.M.setFromTriplets(mass.begin(), mass.end());
  for (int a = 0; a < contacts; ++a) {
    const int i = pick(rng);
    int j = pick(rng);
    if (j == i) j = (i + 1) % bodies;
    const double angle = 6.283185307179586 * uniform(rng);
    const double nx = std::cos(angle), ny = std::sin(angle), tx = -ny, ty = nx;
    const double arm = 0.2 + 0.3 * uniform(rng), offset = 0.2 * (uniform(rng) - 0.5);
    // Contact point at arm along n from i's centre (and offset along t); u = v_j - v_i at it.
    for (int side = 0; side < 2; ++side) {
      const int b = side == 0 ? j : i;
      const double sign = side == 0 ? 1.0 : -1.0;
      const double rx = (side == 0 ? -arm : arm) * nx + offset * tx, ry = (side == 0 ? -arm : arm) * ny + offset * ty;
      // velocity of the point: v + omega x r = (vx - omega ry, vy + omega rx)
      h.emplace_back(3 * b, 2 * a, sign * nx);
      h.emplace_back(3 * b + 1, 2 * a, sign * ny);
      h.emplace_back(3 * b + 2, 2 * a, sign * (-ry * nx + rx * ny));
      h.emplace_back(3 * b, 2 * a + 1, sign * tx);
      h.emplace_back(3 * b + 1, 2 * a + 1, sign * ty);
      h.emplace_back(3 * b + 2, 2 * a + 1, sign * (-ry * tx + rx * ty));
    }
  }
  p.H.resize(n, 2 * contacts);
  p.H.setFromTriplets(h.begin(), h.end());
  std::normal_distribution<double> normal;
  p.f = Vector::NullaryExpr(n, [&] { return normal(rng); });
  p.w = Vector::NullaryExpr(2 * contacts, [&] { return 0.1 * normal(rng); });
  p.mu = Vector::Constant(contacts, mu);
  return p;
}

}  // namespace

TEST_CASE("ipm reaches 1e-10 on the shared 2D and 3D problems", "[ipm]") {
  const std::string name = GENERATE(as<std::string>{}, "fc2d_granularflowonwall_02020_00213.hdf5",
                                    "gfc2d_granularflowonwall_00069_00350.hdf5",
                                    "FC2D_SliderCrankLagrangian00000.hdf5", "Box_Stacks-i0122-82-5.hdf5",
                                    "Capsules-i125-1213.hdf5");
  INFO(name);
  const FclibFile file = read_fclib(test::shared_problem(name));
  Solution s;
  const SolverReport report = test::solve_file(file, "ipm", tight(1e-10), s);
  INFO(report.message << ", " << report.iterations << " iterations");
  CHECK(report.status == SolverStatus::converged);
  CHECK(report.error <= 1e-10);
  // Recomputed independently of the report.
  if (file.kind == FclibKind::local) CHECK(local_error(file.local, s.r).error <= 1e-10);
  else CHECK(report.equation_residual <= 1e-12);
}

TEST_CASE("ipm body form on factors and on the global problem agrees with the contact form", "[ipm]") {
  std::mt19937 rng(7);
  // mu = 1 on this hyperstatic network stalls near 1e-4 (docs/solvers.md, ipm's limits):
  // see the honesty test below.
  for (const double mu : {0.0, 0.3}) {
    INFO("mu " << mu);
    const GlobalProblem global = random_rigid_problem(30, 70, mu, rng);  // hyperstatic: 140 > 90 DOFs
    // The same problem as a local problem: W assembled, and with its factors only.
    const Vector minv = global.M.diagonal().cwiseInverse();
    LocalProblem assembled;
    assembled.dimension = 2;
    assembled.mu = global.mu;
    const SparseMatrix G = minv.asDiagonal() * global.H;
    assembled.W = global.H.transpose() * G;
    assembled.q = global.H.transpose() * (minv.cwiseProduct(global.f)) + global.w;
    LocalProblem factored = assembled;
    factored.W.resize(0, 0);
    factored.factors.H = global.H;
    factored.factors.G = G;
    auto solver = find_solver("ipm")->make();
    const SolverOptions options = tight(1e-10);
    Solution a, b, c;
    const SolverReport contact_form = solver->solve(assembled, options, a);
    const SolverReport body_form = solver->solve(factored, options, b);
    const SolverReport global_form = solver->solve_global(global, options, c);
    INFO(contact_form.message << " / " << body_form.message << " / " << global_form.message);
    CHECK(contact_form.status == SolverStatus::converged);
    CHECK(body_form.status == SolverStatus::converged);
    CHECK(global_form.status == SolverStatus::converged);
    CHECK(local_error(assembled, b.r).error <= 1e-10);
    CHECK(local_error(assembled, c.r).error <= 1e-10);
    // u is unique where r is not (hyperstatic): the three forms give the same velocities.
    CHECK((a.u - b.u).norm() <= 1e-7 * (1.0 + a.u.norm()));
    CHECK((a.u - c.u).norm() <= 1e-7 * (1.0 + a.u.norm()));
  }
}

TEST_CASE("ipm reports a stall on a hyperstatic network with mu = 1 honestly, in every form", "[ipm]") {
  std::mt19937 rng(7);
  random_rigid_problem(30, 70, 0.0, rng);  // the same draws as the test above
  random_rigid_problem(30, 70, 0.3, rng);
  const GlobalProblem global = random_rigid_problem(30, 70, 1.0, rng);
  Solution s;
  const SolverReport report = find_solver("ipm")->make()->solve_global(global, tight(1e-10), s);
  INFO(report.message);
  // Whatever the outcome, the status tells the truth about the returned iterate.
  CHECK(report.converged() == (report.error <= 1e-10));
  CHECK(std::isfinite(report.error));
  CHECK(s.r.allFinite());
}

TEST_CASE("ipm solves a global problem with a non-diagonal mass matrix", "[ipm]") {
  std::mt19937 rng(11);
  GlobalProblem global = random_rigid_problem(10, 20, 0.5, rng);
  // Couple neighbouring DOFs: M + 0.1 (E + E^T), still SPD (diagonally dominant).
  const int n = global.dofs();
  SparseMatrix coupling(n, n);
  std::vector<Eigen::Triplet<double, int>> t;
  for (int i = 0; i + 1 < n; ++i) {
    t.emplace_back(i, i + 1, 0.05);
    t.emplace_back(i + 1, i, 0.05);
  }
  coupling.setFromTriplets(t.begin(), t.end());
  global.M += coupling;
  Solution s;
  const SolverReport report = find_solver("ipm")->make()->solve_global(global, tight(1e-10), s);
  INFO(report.message);
  CHECK(report.status == SolverStatus::converged);
  CHECK(report.error <= 1e-10);
  CHECK(report.equation_residual <= 1e-12);
}

TEST_CASE("ipm solves normal-only (d = 1) problems", "[ipm]") {
  std::mt19937 rng(3);
  const LocalProblem two_d = zoo::random_dense(20, 0.0, 0.0, rng);
  LocalProblem normal;
  normal.dimension = 1;
  normal.mu = two_d.mu;
  const int nc = two_d.contacts();
  Eigen::MatrixXd W(nc, nc);
  normal.q.resize(nc);
  const Eigen::MatrixXd dense(two_d.W);
  for (int a = 0; a < nc; ++a) {
    normal.q[a] = two_d.q[2 * a];
    for (int b = 0; b < nc; ++b) W(a, b) = dense(2 * a, 2 * b);
  }
  normal.W = W.sparseView();
  Solution s;
  const SolverReport report = find_solver("ipm")->make()->solve(normal, tight(1e-12), s);
  INFO(report.message);
  CHECK(report.status == SolverStatus::converged);
  CHECK(local_error(normal, s.r).error <= 1e-12);
}

TEST_CASE("ipm with the lagged friction term reports its stall as a status", "[ipm]") {
  const FclibFile file = read_fclib(test::shared_problem("fc2d_granularflowonwall_02020_00213.hdf5"));
  SolverOptions options = tight(1e-10);
  options.ipm.linearise_friction = false;
  options.max_iterations = 60;
  Solution s;
  const SolverReport report = find_solver("ipm")->make()->solve(file.local, options, s);
  CHECK(report.status == SolverStatus::max_iterations);
  CHECK(report.error > 1e-10);
  CHECK(report.error == Approx(local_error(file.local, s.r).error));
}

// ------------------------------------------------------------------ 3D (solvers/ipm_soc.cpp)

namespace {

// A 3D problem built from a known solution: each contact separating, sticking or sliding
// (in turn), a dense symmetric positive definite W, q = u* - W r*.
struct Known3D {
  LocalProblem problem;
  Vector r, u;
};

Known3D known_3d_problem(int contacts, double mu, std::mt19937& rng) {
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> uniform(0.2, 1.0);
  const int m = 3 * contacts;
  const Eigen::MatrixXd B = Eigen::MatrixXd::NullaryExpr(m, m, [&] { return normal(rng); });
  const Eigen::MatrixXd W = B * B.transpose() / m + Eigen::MatrixXd::Identity(m, m);
  Known3D k;
  k.r = Vector::Zero(m);
  k.u = Vector::Zero(m);
  for (int a = 0; a < contacts; ++a) {
    const double angle = 6.283185307179586 * uniform(rng);
    const Eigen::Vector2d t(std::cos(angle), std::sin(angle));
    switch (a % 3) {
      case 0:  // separating: r = 0, u_N > 0
        k.u.segment<3>(3 * a) << uniform(rng), normal(rng), normal(rng);
        break;
      case 1:  // sticking: |r_T| < mu r_N, u = 0
        k.r[3 * a] = uniform(rng);
        k.r.segment<2>(3 * a + 1) = 0.5 * mu * k.r[3 * a] * t;
        break;
      default:  // sliding: r_T = -mu r_N t, u_N = 0, u_T = |u_T| t
        k.r[3 * a] = uniform(rng);
        k.r.segment<2>(3 * a + 1) = -mu * k.r[3 * a] * t;
        k.u.segment<2>(3 * a + 1) = uniform(rng) * t;
    }
  }
  k.problem.dimension = 3;
  k.problem.W = W.sparseView();
  k.problem.q = k.u - W * k.r;
  k.problem.mu = Vector::Constant(contacts, mu);
  return k;
}

}  // namespace

TEST_CASE("ipm (3D) finds a known solution with every contact state to 1e-10", "[ipm]") {
  std::mt19937 rng(11);
  const Known3D k = known_3d_problem(30, 0.3, rng);
  REQUIRE(local_error(k.problem, k.r).error <= 1e-14);
  Solution s;
  const SolverReport report = find_solver("ipm")->make()->solve(k.problem, tight(1e-10), s);
  INFO(report.message << ", " << report.iterations << " iterations");
  CHECK(report.status == SolverStatus::converged);
  CHECK(local_error(k.problem, s.r).error <= 1e-10);
  CHECK((s.r - k.r).norm() <= 1e-6 * k.r.norm());
}

TEST_CASE("ipm (3D) solves frictionless contacts among frictional ones, and q = 0 at once", "[ipm]") {
  std::mt19937 rng(5);
  Known3D k = known_3d_problem(12, 0.3, rng);
  // Contacts 4 and 7 frictionless and pressed: r_T = 0, u_N = 0, u_T free.
  const Eigen::MatrixXd W(k.problem.W);
  for (const int a : {4, 7}) {
    k.problem.mu[a] = 0.0;
    k.r.segment<2>(3 * a + 1).setZero();
    k.r[3 * a] = 0.7;
    k.u.segment<3>(3 * a) << 0.0, 0.3, -0.2;
  }
  k.problem.q = k.u - W * k.r;
  REQUIRE(local_error(k.problem, k.r).error <= 1e-14);
  Solution s;
  const SolverReport report = find_solver("ipm")->make()->solve(k.problem, tight(1e-10), s);
  INFO(report.message << ", " << report.iterations << " iterations");
  CHECK(report.status == SolverStatus::converged);
  CHECK((s.r - k.r).norm() <= 1e-6 * k.r.norm());
  CHECK(s.r.segment<2>(13).norm() == 0.0);  // r_T = mu x_T exactly 0 at a frictionless contact

  k.problem.q.setZero();
  const SolverReport at_rest = find_solver("ipm")->make()->solve(k.problem, tight(1e-10), s);
  CHECK(at_rest.status == SolverStatus::converged);
  CHECK(at_rest.iterations == 0);
  CHECK(s.r.norm() == 0.0);
}

TEST_CASE("ipm reaches 1e-8 on the corpus' perturbed public problems, 2D and Box_Stacks, both halves", "[ipm][corpus]") {
  // The committed corpus (data/corpus/README.md). ipm does not reach 1e-8 on the engine's
  // steps, nor on three of the four perturbed Capsules (docs/results/corpus.md; the two
  // with mu x 0.5 are kept here with an honesty check only).
  const std::string half = GENERATE(as<std::string>{}, "tune", "report");
  const std::string seed = half == "tune" ? "s1" : "s2";
  const std::string stem = GENERATE(as<std::string>{}, "fc2d_granularflowonwall_02020_00213_mu0.5",
                                    "fc2d_granularflowonwall_02020_00213_mu2",
                                    "gfc2d_granularflowonwall_00069_00350_mu0.5",
                                    "gfc2d_granularflowonwall_00069_00350_mu2",
                                    "FC2D_SliderCrankLagrangian00000_mu0.5", "FC2D_SliderCrankLagrangian00000_mu2",
                                    "Box_Stacks-i0122-82-5_mu0.5", "Box_Stacks-i0122-82-5_mu2",
                                    "Capsules-i125-1213_mu0.5");
  const std::string name = stem + "_noise1e-3_" + seed + ".hdf5";
  INFO(half << "/" << name);
  const FclibFile file = read_fclib(test::source_dir() + "/data/corpus/" + half + "/" + name);
  Solution s;
  SolverOptions options = tight(1e-8);
  options.max_iterations = 300;
  const SolverReport report = test::solve_file(file, "ipm", options, s);
  INFO(report.message << ", " << report.iterations << " iterations, err " << report.error);
  if (stem.rfind("Capsules", 0) == 0) {
    // Not reached today (1.2e-8 and 2.0e-6): whatever it reaches, the status and the error are honest.
    CHECK((report.status == SolverStatus::converged) == (report.error <= 1e-8));
    if (file.kind == FclibKind::local) CHECK(report.error == Approx(local_error(file.local, s.r).error));
    return;
  }
  CHECK(report.status == SolverStatus::converged);
  CHECK(report.error <= 1e-8);
  if (file.kind == FclibKind::local) CHECK(local_error(file.local, s.r).error <= 1e-8);
}

TEST_CASE("ipm (3D) with use_warm_start starts near a close guess: fewer iterations than cold", "[ipm]") {
  std::mt19937 rng(17);
  const Known3D k = known_3d_problem(30, 0.3, rng);
  auto solver = find_solver("ipm")->make();
  Solution cold_s, warm_s;
  const SolverReport cold = solver->solve(k.problem, tight(1e-10), cold_s);
  SolverOptions options = tight(1e-10);
  options.ipm.use_warm_start = true;
  const Vector guess = 1.01 * k.r;  // near the solution, off it
  REQUIRE(local_error(k.problem, guess).error > 1e-10);
  const SolverReport warm = solver->solve(k.problem, options, guess, warm_s);
  INFO("cold " << cold.iterations << ", warm " << warm.iterations << ": " << warm.message);
  CHECK(cold.status == SolverStatus::converged);
  CHECK(warm.status == SolverStatus::converged);
  CHECK(warm.iterations < cold.iterations);
  CHECK((warm_s.r - k.r).norm() <= 1e-6 * k.r.norm());
}
