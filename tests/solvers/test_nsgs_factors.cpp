// nsgs on the factors W = H^T G (SolverOptions::Nsgs::use_factors): the same Gauss-Seidel
// iterates as on W's rows, so the same sweeps and the same impulses to round-off, on the
// shared global problems (block-diagonal M, 2D and 3D) and with every nsgs variant.
#include <catch2/catch.hpp>

#include "formulation/delassus.hpp"
#include "formulation/error.hpp"
#include "formulation/fclib.hpp"
#include "solvers/solver.hpp"
#include "support.hpp"

#include <Eigen/Dense>
#include <random>

using namespace nscd;

namespace {

LocalProblem reduced(const std::string& name) {
  const FclibFile file = read_fclib(test::shared_problem(name));
  REQUIRE(file.kind == FclibKind::global);
  DelassusAssembler assembler;
  LocalProblem local;
  REQUIRE(assembler.reduce(file.global, local));
  REQUIRE_FALSE(local.factors.empty());
  return local;
}

}  // namespace

TEST_CASE("nsgs on the factors of W: the same sweeps and impulses as on W", "[nsgs][factors]") {
  const std::string name = GENERATE(as<std::string>{}, "Box_Stacks-i0122-82-5.hdf5",
                                    "gfc2d_granularflowonwall_00069_00350.hdf5");
  const int variant = GENERATE(0, 1, 2, 3, 4);
  const bool packed = GENERATE(true, false);  // the packed records (default) or the CSC factors
  INFO(name << ", variant " << variant << (packed ? ", packed" : ", CSC"));
  const LocalProblem local = reduced(name);
  SolverOptions options;
  options.nsgs.pack_factors = packed;
  options.tolerance = 1e-8;
  options.max_iterations = 5000;
  if (variant == 1) options.nsgs.relaxation = 1.2;
  if (variant == 2) options.nsgs.skip_after = 3;
  if (variant == 3) options.nsgs.sweep = SweepOrder::symmetric;
  if (variant == 4) options.nsgs.anderson_memory = 2;  // Anderson acceleration
  auto solver = find_solver("nsgs")->make();
  SolverOptions on_w = options;
  on_w.nsgs.use_factors = false;
  Solution a, b;
  const SolverReport with_factors = solver->solve(local, options, a);
  const SolverReport with_w = solver->solve(local, on_w, b);
  INFO(with_factors.iterations << " sweeps on the factors, " << with_w.iterations << " on W; errors "
                               << with_factors.error << " and " << with_w.error);
  REQUIRE(with_w.converged());
  CHECK(with_factors.converged());
  CHECK(std::abs(with_factors.iterations - with_w.iterations) <= 1);
  CHECK((a.r - b.r).norm() <= 1e-6 * b.r.norm());
  // The reported error is recomputed from W, not from the factors.
  CHECK(local_error(local, a.r).error == Approx(with_factors.error).epsilon(1e-9).margin(1e-15));
}

TEST_CASE("nsgs on the factors: a warm start at the solution takes no sweep", "[nsgs][factors]") {
  const LocalProblem local = reduced("gfc2d_granularflowonwall_00069_00350.hdf5");
  auto solver = find_solver("nsgs")->make();
  SolverOptions options;
  options.tolerance = 1e-8;
  Solution first, second;
  REQUIRE(solver->solve(local, options, first).converged());
  const SolverReport report = solver->solve(local, options, first.r, second);
  CHECK(report.converged());
  CHECK(report.iterations == 0);
}

TEST_CASE("factors of the wrong shape or with non-finite values are an invalid input", "[nsgs][factors]") {
  LocalProblem local = reduced("gfc2d_granularflowonwall_00069_00350.hdf5");
  auto solver = find_solver("nsgs")->make();
  Solution s;
  SECTION("G with another number of rows") {
    local.factors.G = SparseMatrix(local.factors.G.rows() + 1, local.factors.G.cols());
    const SolverReport report = solver->solve(local, SolverOptions{}, s);
    CHECK(report.status == SolverStatus::invalid_input);
    CHECK(report.message.find("factors of W") != std::string::npos);
  }
  SECTION("a NaN in H") {
    local.factors.H.valuePtr()[0] = std::numeric_limits<double>::quiet_NaN();
    const SolverReport report = solver->solve(local, SolverOptions{}, s);
    CHECK(report.status == SolverStatus::invalid_input);
    CHECK(report.message == "the factors of W contain a non-finite value");
  }
}

TEST_CASE("a problem given by its factors only: nsgs solves it, backends that read W refuse it", "[nsgs][factors]") {
  const LocalProblem full = reduced("gfc2d_granularflowonwall_00069_00350.hdf5");
  LocalProblem factors_only = full;
  factors_only.W.resize(0, 0);
  SolverOptions options;
  options.tolerance = 1e-8;
  Solution a, b;
  const SolverReport with_w = find_solver("nsgs")->make()->solve(full, options, a);
  const SolverReport without = find_solver("nsgs")->make()->solve(factors_only, options, b);
  REQUIRE(with_w.converged());
  CHECK(without.converged());
  CHECK(without.iterations == with_w.iterations);
  CHECK((b.r - a.r).norm() == 0.0);
  CHECK((b.u - (full.W * b.r + full.q)).norm() <= 1e-12 * full.q.norm());
  CHECK(local_error(full, b.r).error == Approx(without.error).epsilon(1e-6).margin(1e-15));

  SolverOptions on_w = options;
  on_w.nsgs.use_factors = false;
  const SolverReport refused = find_solver("nsgs")->make()->solve(factors_only, on_w, b);
  CHECK(refused.status == SolverStatus::invalid_input);
  CHECK(refused.message.find("W is not assembled") != std::string::npos);
  for (const SolverEntry& entry : solver_registry()) {
    if (entry.uses_factors) continue;
    INFO(entry.name);
    Solution s;
    const SolverReport report = entry.make()->solve(factors_only, options, s);
    CHECK(report.status == SolverStatus::invalid_input);
    CHECK(report.message == entry.name + " needs W assembled (the problem carries only its factors H^T G)");
  }
}

TEST_CASE("nsgs on factors that do not pack: more DOFs per contact than a rigid pair, or a full mass block",
          "[nsgs][factors]") {
  // 2D, 4 contacts on 9 generalised velocities; every contact touches all 9 (a deformable
  // body's nodes: more than the 6 of two rigid bodies), or (full_mass) 3 bodies' worth
  // with a non-diagonal M: on every body, or on the last body only (the first contact
  // then sees a diagonal M, the second does not: the packing keeps G from there on).
  const int mass = GENERATE(0, 1, 2);
  const bool full_mass = mass > 0;
  INFO((mass == 0 ? "9 DOFs per contact" : mass == 1 ? "block mass" : "block mass on the last body"));
  std::mt19937_64 rng(7);
  std::normal_distribution<double> N(0.0, 1.0);
  const int ndof = 9, nc = 4;
  Eigen::MatrixXd H(ndof, 2 * nc), Minv = Eigen::MatrixXd::Zero(ndof, ndof);
  for (int i = 0; i < ndof; ++i)
    for (int c = 0; c < 2 * nc; ++c) H(i, c) = N(rng);
  if (full_mass) {
    // Contact a touches bodies a % 3 and (a + 1) % 3 only (6 DOFs), M has full 3 x 3 blocks.
    for (int a = 0; a < nc; ++a)
      for (int i = 0; i < ndof; ++i)
        if (i / 3 != a % 3 && i / 3 != (a + 1) % 3) H(i, 2 * a) = H(i, 2 * a + 1) = 0.0;
    for (int b = 0; b < 3; ++b) {
      Eigen::Matrix3d R = Eigen::Matrix3d::Random();
      Minv.block<3, 3>(3 * b, 3 * b) = R * R.transpose() + Eigen::Matrix3d::Identity();
      if (mass == 2 && b < 2) Minv.block<3, 3>(3 * b, 3 * b) = Eigen::Matrix3d::Identity();
    }
  } else {
    for (int i = 0; i < ndof; ++i) Minv(i, i) = 0.5 + std::abs(N(rng));
  }
  LocalProblem local;
  local.dimension = 2;
  local.factors.H = H.sparseView();
  local.factors.G = (Minv * H).sparseView();
  local.W = (H.transpose() * Minv * H).sparseView();
  local.q.resize(2 * nc);
  for (int a = 0; a < nc; ++a) {
    local.q[2 * a] = -1.0 - std::abs(N(rng));
    local.q[2 * a + 1] = N(rng);
  }
  local.mu = Vector::Constant(nc, 0.3);
  SolverOptions options;
  options.tolerance = 1e-10;
  options.max_iterations = 20000;
  auto solver = find_solver("nsgs")->make();
  Solution packed, csc, rows;
  SolverOptions no_pack = options, on_w = options;
  no_pack.nsgs.pack_factors = false;
  on_w.nsgs.use_factors = false;
  const SolverReport a = solver->solve(local, options, packed);
  const SolverReport b = solver->solve(local, no_pack, csc);
  const SolverReport c = solver->solve(local, on_w, rows);
  INFO(a.iterations << " / " << b.iterations << " / " << c.iterations << " sweeps; errors " << a.error << " "
                    << b.error << " " << c.error);
  REQUIRE(c.converged());
  CHECK(a.converged());
  CHECK(b.converged());
  CHECK(std::abs(a.iterations - c.iterations) <= 1);
  CHECK((packed.r - rows.r).norm() <= 1e-8 * rows.r.norm());
  CHECK((csc.r - rows.r).norm() <= 1e-8 * rows.r.norm());
  CHECK(local_error(local, packed.r).error <= 1e-10);
}
