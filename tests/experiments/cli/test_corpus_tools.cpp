// The tools behind the hard-problem corpus (scripts/make-corpus): bench-step's global
// dumps (the same problem as the local dump, in M, H, f, w) and its dumps of the steps
// that end above the tolerance, and nscd perturb.
#include <catch2/catch.hpp>

#include "formulation/delassus.hpp"
#include "formulation/fclib.hpp"
#include "support.hpp"

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

using namespace nscd;
using namespace nscd::test;
namespace fs = std::filesystem;

TEST_CASE("bench-step --dump-form global writes the local dump's problem - --dump-unconverged the capped steps",
          "[corpus]") {
  TempDir tmp;
  const std::string run = tmp.file("packing");
  // With a 300-sweep cap the first shear steps of this packing end above 1e-4 (1 to 3 of
  // the first 6 with the current nsgs; the CSV says which).
  const auto r = run_command(nscd_binary() +
                             " biaxial --preset quick --eta 0.3 --set particles=40,eps_q_max=0,max_iterations=300 --quiet"
                             " --no-plots --out " + run);
  INFO(r.output);
  REQUIRE(r.exit_code == 0);

  const auto local = run_command(nscd_binary() + " bench-step --from " + run + " --steps 2 --dump-steps 2");
  INFO(local.output);
  REQUIRE(local.exit_code == 0);
  fs::rename(run + "/dumps/shear_step_2.hdf5", tmp.file("local.hdf5"));
  const std::string csv = tmp.file("steps.csv");
  const auto global = run_command(nscd_binary() + " bench-step --from " + run +
                                  " --steps 6 --dump-steps 2 --dump-form global --dump-unconverged 2 --per-step " + csv);
  INFO(global.output);
  REQUIRE(global.exit_code == 0);

  // The reduced global problem is the local one: W = H^T M^-1 H, q = H^T M^-1 f + w.
  const FclibFile l = read_fclib(tmp.file("local.hdf5"));
  const FclibFile g = read_fclib(run + "/dumps/shear_step_2.hdf5");
  REQUIRE(l.kind == FclibKind::local);
  REQUIRE(g.kind == FclibKind::global);
  CHECK(!g.solution);
  REQUIRE(g.contacts() == l.contacts());
  LocalProblem reduced;
  DelassusAssembler assembler;
  REQUIRE(assembler.reduce(g.global, reduced));
  CHECK((Eigen::MatrixXd(reduced.W) - Eigen::MatrixXd(l.local.W)).norm() <= 1e-12 * Eigen::MatrixXd(l.local.W).norm());
  CHECK((reduced.q - l.local.q).norm() <= 1e-12 * (1 + l.local.q.norm()));
  CHECK(g.global.mu == l.local.mu);
  // The same warm start, completed with v = M^-1 (H r + f) and u = H^T v + w.
  REQUIRE(g.guesses.size() == 1);
  REQUIRE(l.guesses.size() == 1);
  CHECK(g.guesses[0].r == l.guesses[0].r);
  CHECK((g.guesses[0].u - l.guesses[0].u).norm() <= 1e-12 * (1 + l.guesses[0].u.norm()));
  CHECK(g.guesses[0].v.size() == g.global.dofs());

  // --dump-unconverged 2: the first two steps other than step 2 that did not converge.
  const auto rows = read_csv(csv);
  REQUIRE(rows.size() == 7);
  std::set<std::string> expected{"shear_step_2.hdf5"};
  int unconverged = 0;
  for (std::size_t k = 1; k < rows.size(); ++k)
    if (rows[k][5] == "0" && rows[k][1] != "2" && unconverged < 2) {
      ++unconverged;
      expected.insert("shear_step_" + rows[k][1] + ".hdf5");
    }
  CHECK(unconverged >= 1);  // the option is exercised
  std::set<std::string> dumped;
  for (const auto& e : fs::directory_iterator(run + "/dumps")) dumped.insert(e.path().filename().string());
  CHECK(dumped == expected);

  // Bad values are refused before anything runs.
  const auto form = run_command(nscd_binary() + " bench-step --from " + run + " --dump-form dense");
  CHECK(form.exit_code == 2);
  CHECK_THAT(form.output, Catch::Matchers::Contains("option --dump-form: 'dense' is not local or global"));
  const auto orphan = run_command(nscd_binary() + " bench-step --dump-unconverged 2");
  CHECK(orphan.exit_code == 2);
  CHECK_THAT(orphan.output, Catch::Matchers::Contains("option --dump-unconverged: needs --from"));
}

TEST_CASE("nscd perturb: friction scaled, q noised within the bound, the reference as the guess, deterministic",
          "[corpus]") {
  TempDir tmp;
  const std::string source = shared_problem("fc2d_granularflowonwall_02020_00213.hdf5");
  const std::string a = tmp.file("a.hdf5"), b = tmp.file("b.hdf5"), c = tmp.file("c.hdf5");
  const std::string base = nscd_binary() + " perturb " + source + " --mu-scale 2 --noise 1e-3 ";
  REQUIRE(run_command(base + "--noise-seed 3 --out " + a).exit_code == 0);
  REQUIRE(run_command(base + "--noise-seed 3 --out " + b).exit_code == 0);
  REQUIRE(run_command(base + "--noise-seed 4 --out " + c).exit_code == 0);
  const FclibFile original = read_fclib(source);
  const FclibFile pa = read_fclib(a), pb = read_fclib(b), pc = read_fclib(c);
  REQUIRE(pa.kind == FclibKind::local);
  CHECK(pa.local.mu == 2.0 * original.local.mu);
  CHECK((Eigen::MatrixXd(pa.local.W) - Eigen::MatrixXd(original.local.W)).norm() == 0.0);
  const Vector ratio = pa.local.q.cwiseQuotient(original.local.q) - Vector::Ones(original.local.q.size());
  const Eigen::Array<bool, Eigen::Dynamic, 1> defined = original.local.q.array() != 0.0;
  double largest = 0.0;
  for (Eigen::Index i = 0; i < ratio.size(); ++i)
    if (defined[i]) largest = std::max(largest, std::abs(ratio[i]));
  CHECK(largest <= 1e-3);
  CHECK(largest > 5e-4);  // 4040 draws in [-1, 1): the largest is near 1
  CHECK(pa.local.q == pb.local.q);    // the same seed, the same numbers
  CHECK(!(pa.local.q == pc.local.q));  // another seed, others
  CHECK(!pa.solution);
  REQUIRE(pa.guesses.size() == 1);
  CHECK(pa.guesses[0].r == original.solution->r);
  CHECK((pa.guesses[0].u - (pa.local.W * pa.guesses[0].r + pa.local.q)).norm() <= 1e-12 * (1 + pa.local.q.norm()));

  // A global problem: f and w noised, v and u of the guess recomputed.
  const std::string g = tmp.file("g.hdf5");
  REQUIRE(run_command(nscd_binary() + " perturb " + shared_problem("gfc2d_granularflowonwall_00069_00350.hdf5") +
                      " --mu-scale 0.5 --noise 1e-3 --out " + g)
              .exit_code == 0);
  const FclibFile pg = read_fclib(g);
  REQUIRE(pg.kind == FclibKind::global);
  REQUIRE(pg.guesses.size() == 1);
  const Solution& guess = pg.guesses[0];
  CHECK((pg.global.M * guess.v - pg.global.H * guess.r - pg.global.f).norm() <= 1e-10 * (1 + pg.global.f.norm()));
  CHECK((guess.u - pg.global.H.transpose() * guess.v - pg.global.w).norm() <= 1e-10 * (1 + pg.global.w.norm()));

  // Bad input: one line, exit code 2, nothing written.
  const auto noise = run_command(nscd_binary() + " perturb " + source + " --noise 1.5 --out " + tmp.file("x.hdf5"));
  CHECK(noise.exit_code == 2);
  CHECK_THAT(noise.output, Catch::Matchers::Contains("option --noise: must be in [0, 1)"));
  CHECK(!fs::exists(tmp.file("x.hdf5")));
  const auto out = run_command(nscd_binary() + " perturb " + source);
  CHECK(out.exit_code == 2);
  CHECK_THAT(out.output, Catch::Matchers::Contains("option --out is required"));
  const auto missing = run_command(nscd_binary() + " perturb " + tmp.file("none.hdf5") + " --out " + tmp.file("y.hdf5"));
  CHECK(missing.exit_code == 2);
  CHECK(!fs::exists(tmp.file("y.hdf5")));
}
