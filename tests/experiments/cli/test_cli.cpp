// The nscd CLI as a user runs it: exit codes, one-line messages, and `nscd solve`
// on every shared problem checked by an independent checker (scripts/check_solution.py).
#include <catch2/catch.hpp>

#include "support.hpp"

#include "formulation/error.hpp"
#include "formulation/fclib.hpp"
#include "solvers/defaults.hpp"

#include <filesystem>
#include <fstream>
#include <regex>

using namespace nscd::test;

namespace {

// The number after "key": in a one-line JSON object.
double json_number(const std::string& line, const std::string& key) {
  std::smatch m;
  const std::regex re("\"" + key + "\": ([-+0-9.eE]+)");
  REQUIRE(std::regex_search(line, m, re));
  return std::stod(m[1]);
}
std::string json_string(const std::string& line, const std::string& key) {
  std::smatch m;
  const std::regex re("\"" + key + "\": \"([^\"]*)\"");
  REQUIRE(std::regex_search(line, m, re));
  return m[1];
}
bool have_h5py() { return run_command("/usr/bin/python3 -c 'import h5py, numpy'").exit_code == 0; }

using Triplet = Eigen::Triplet<double, int>;

// A hand-built 2D global problem: 6 dofs, M tridiagonal SPD (a deformable body's
// consistent mass), 2 contacts on dofs 0-1 and 3-4, pressed closed by w_N < 0.
nscd::GlobalProblem tridiagonal_global_problem() {
  nscd::GlobalProblem p;
  p.dimension = 2;
  std::vector<Triplet> m;
  for (int i = 0; i < 6; ++i) {
    m.emplace_back(i, i, 4.0 + 0.3 * i);
    if (i + 1 < 6) {
      m.emplace_back(i, i + 1, 1.0 - 0.1 * i);
      m.emplace_back(i + 1, i, 1.0 - 0.1 * i);
    }
  }
  p.M.resize(6, 6);
  p.M.setFromTriplets(m.begin(), m.end());
  const std::vector<Triplet> h = {{0, 0, 1.0}, {1, 1, 1.0}, {0, 1, 0.2}, {3, 2, 1.0}, {4, 3, 1.0}, {5, 2, -0.3}};
  p.H.resize(6, 4);
  p.H.setFromTriplets(h.begin(), h.end());
  p.f = (nscd::Vector(6) << 0.1, -0.2, 0.05, 0.3, -0.1, 0.2).finished();
  p.w = (nscd::Vector(4) << -1.0, 0.4, -0.5, -0.2).finished();
  p.mu = nscd::Vector::Constant(2, 0.3);
  p.info.title = "tridiagonal";
  p.info.description = "hand-built global problem";
  p.info.math_info = "none";
  return p;
}

// The upper (or lower) triangle of A, diagonal included.
nscd::SparseMatrix triangle(const nscd::SparseMatrix& A, bool upper) {
  std::vector<Triplet> t;
  for (int j = 0; j < A.outerSize(); ++j)
    for (nscd::SparseMatrix::InnerIterator it(A, j); it; ++it)
      if (upper ? it.row() <= it.col() : it.row() >= it.col()) t.emplace_back(it.row(), it.col(), it.value());
  nscd::SparseMatrix T(A.rows(), A.cols());
  T.setFromTriplets(t.begin(), t.end());
  return T;
}

std::string write_global(const TempDir& tmp, const std::string& name, const nscd::GlobalProblem& problem) {
  nscd::FclibFile file;
  file.kind = nscd::FclibKind::global;
  file.global = problem;
  const std::string path = tmp.file(name);
  nscd::write_fclib(path, file);
  return path;
}

}  // namespace

TEST_CASE("nscd --help and nscd solve --help describe the commands", "[cli]") {
  auto top = run_command(nscd_binary() + " --help");
  CHECK(top.exit_code == 0);
  CHECK_THAT(top.output, Catch::Matchers::Contains("solve"));
  auto solve = run_command(nscd_binary() + " solve --help");
  CHECK(solve.exit_code == 0);
  for (const char* opt : {"--solver", "--tol", "--max-iter", "--time-limit", "--out", "--history"})
    CHECK_THAT(solve.output, Catch::Matchers::Contains(opt));
}

TEST_CASE("nscd solve: bad input is one line and exit code 2", "[cli]") {
  TempDir tmp;
  const std::string problem = shared_problem("FC2D_SliderCrankLagrangian00000.hdf5");
  struct Case {
    std::string args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"solve " + tmp.file("missing.hdf5"), "missing.hdf5"},
      {"solve " + problem + " --tol -1", "--tol"},
      {"solve " + problem + " --tol abc", "--tol"},
      {"solve " + problem + " --max-iter 0", "--max-iter"},
      {"solve " + problem + " --solver nope", "unknown backend"},
      {"solve " + problem + " --bogus", "unknown option --bogus"},
      {"solve " + problem + " --out /nonexistent-folder/x.hdf5", "--out"},
      {"solve " + problem + " --relaxation 3", "relaxation"},
      {"solve", "exactly one problem file"},
      {"frobnicate", "unknown command"},
  };
  for (const auto& c : cases) {
    INFO("nscd " << c.args);
    auto r = run_command(nscd_binary() + " " + c.args);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.output, Catch::Matchers::Contains(c.message));
    // One line.
    CHECK(std::count(r.output.begin(), r.output.end(), '\n') == 1);
  }
  // A text file given as a problem.
  const std::string text = tmp.file("not-hdf5.hdf5");
  std::ofstream(text) << "hello\n";
  auto r = run_command(nscd_binary() + " solve " + text);
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.output, Catch::Matchers::Contains("not-hdf5.hdf5"));
  // Nothing half-written: a failed run leaves no output file.
  const std::string out = tmp.file("out.hdf5");
  run_command(nscd_binary() + " solve " + text + " --out " + out);
  CHECK(!std::filesystem::exists(out));
}

TEST_CASE("nscd solve on every shared problem: the independent checker agrees", "[cli][shared]") {
  if (!have_h5py()) {
    WARN("skipped: /usr/bin/python3 lacks h5py or numpy");
    return;
  }
  TempDir tmp;
  for (const auto& name : shared_problem_files()) {
    INFO(name);
    const std::string out = tmp.file(name), history = tmp.file(name + ".csv");
    auto r = run_command(nscd_binary() + " solve " + shared_problem(name) +
                         " --solver nsgs --tol 1e-6 --out " + out + " --history " + history);
    REQUIRE(r.exit_code == 0);
    CHECK(json_string(r.output, "status") == "converged");
    const double err = json_number(r.output, "error");
    CHECK(err <= 1e-6);
    CHECK(json_number(r.output, "contacts") > 0);
    auto check = run_command("/usr/bin/python3 " + source_dir() + "/scripts/check_solution.py " + out);
    REQUIRE(check.exit_code == 0);
    const double independent = json_number(check.output, "error");
    CHECK(independent == Approx(err).epsilon(1e-6).margin(1e-15));
    CHECK(independent <= 1e-6 * (1 + 1e-6));
    // The history file: header and one row per check, ending at the final error.
    std::ifstream h(history);
    std::string header;
    std::getline(h, header);
    CHECK(header == "iteration,seconds,error");
  }
}

TEST_CASE("nscd stress: no backend returns non-finite values or claims an unreached tolerance", "[cli][stress]") {
  TempDir tmp;
  const std::string csv = tmp.file("stress.csv");
  auto r = run_command(nscd_binary() + " stress --out " + csv);
  INFO(r.output);
  CHECK(r.exit_code == 0);
  CHECK_THAT(r.output, Catch::Matchers::Contains("Non-finite, dishonest or throwing results: 0"));
  CHECK_THAT(r.output, Catch::Matchers::Contains("reached 1e-08 on every problem of every family: yes"));
  CHECK(std::filesystem::exists(csv));
  auto bad = run_command(nscd_binary() + " stress --tol -1");
  CHECK(bad.exit_code == 2);
}

// Files on which libhdf5 1.10 itself crashes (found by scripts/fuzz, kept in
// tests/fuzz/libhdf5/): nscd solve and nscd bench still answer with one line naming the
// file and exit code 2 (experiments/cli/cli.hpp, guard_hdf5_read), never a core dump.
TEST_CASE("nscd solve and bench: files that crash libhdf5 are one line and exit code 2", "[cli]") {
  for (const char* name : {"segv-H5G__node_sumup.h5", "segv-H5HL_protect.h5", "segv-H5VM_memcpyvv.h5"}) {
    const std::string path = source_dir() + "/tests/fuzz/libhdf5/" + name;
    INFO(path);
    REQUIRE(std::filesystem::exists(path));
    const auto solved = run_command(nscd_binary() + " solve " + path);
    INFO(solved.output);
    CHECK(solved.exit_code == 2);
    CHECK_THAT(solved.output, Catch::Matchers::Contains(path) && Catch::Matchers::Contains("libhdf5 failed"));
    CHECK(std::count(solved.output.begin(), solved.output.end(), '\n') == 1);
    TempDir tmp;
    const auto bench = run_command(nscd_binary() + " bench " + path + " --solvers nsgs --out " + tmp.file("bench"));
    CHECK(bench.exit_code == 2);
    CHECK_THAT(bench.output, Catch::Matchers::Contains("libhdf5 failed"));
    CHECK(!std::filesystem::exists(tmp.file("bench")));
  }
}

TEST_CASE("nscd solve --help states the defaults it uses (standalone_solver_options)", "[cli]") {
  const nscd::SolverOptions d = nscd::standalone_solver_options();
  auto help = run_command(nscd_binary() + " solve --help");
  CHECK(help.exit_code == 0);
  CHECK_THAT(help.output, Catch::Matchers::Contains("(default " + std::to_string(d.check_every) + ")"));
  CHECK_THAT(help.output, Catch::Matchers::Contains("(default " + std::to_string(d.max_iterations) + ")"));
  CHECK_THAT(help.output, Catch::Matchers::Contains("(default 1e-08)"));
  CHECK_THAT(help.output, Catch::Matchers::Contains("(default symmetric)"));
  const nscd::SolverOptions b = nscd::bench_solver_options();
  auto bench = run_command(nscd_binary() + " bench --help");
  CHECK(bench.exit_code == 0);
  CHECK_THAT(bench.output, Catch::Matchers::Contains("(default " + std::to_string(b.max_iterations) + ")"));
  CHECK_THAT(bench.output, Catch::Matchers::Contains("(default " + std::to_string(b.check_every) + ")"));
}

TEST_CASE("nscd solve: a global M that is one triangle or non-symmetric is solved, and says how M was read",
          "[cli]") {
  TempDir tmp;
  const nscd::GlobalProblem full = tridiagonal_global_problem();
  nscd::GlobalProblem upper = full, lower = full, skew = full;
  upper.M = triangle(full.M, true);
  lower.M = triangle(full.M, false);
  skew.M.coeffRef(2, 1) += 0.5;  // both triangles, M_21 != M_12
  const std::string full_path = write_global(tmp, "full.hdf5", full);
  struct Case {
    std::string name;
    nscd::GlobalProblem problem;
    std::string flags;
    std::string reading;
  };
  const std::vector<Case> cases = {
      {"full", full, "", "M read as given: symmetric"},
      {"upper", upper, "", "M read as the upper triangle of a symmetric matrix (mirrored)"},
      {"lower", lower, "", "M read as the lower triangle of a symmetric matrix (mirrored)"},
      {"upper-as-given", upper, "--triangular-mass as-given", "M read as given: upper triangular (non-symmetric), UMFPACK LU"},
      {"skew", skew, "", "M read as given: non-symmetric, UMFPACK LU"},
  };
  nscd::Vector full_r;
  for (const auto& c : cases) {
    INFO(c.name);
    const std::string in = write_global(tmp, c.name + ".hdf5", c.problem), out = tmp.file(c.name + "-out.hdf5");
    auto r = run_command(nscd_binary() + " solve " + in + " " + c.flags + " --out " + out);
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    CHECK(json_string(r.output, "status") == "converged");
    CHECK_THAT(json_string(r.output, "message"), Catch::Matchers::Contains(c.reading));
    CHECK(json_number(r.output, "equation_residual") <= 1e-12);
    const nscd::FclibFile solved = nscd::read_fclib(out);
    REQUIRE(solved.solution.has_value());
    // Read as the symmetric M it halves, a triangle gives the full M's solution.
    if (c.name == "full") full_r = solved.solution->r;
    if (c.name == "upper" || c.name == "lower") {
      CHECK((solved.solution->r - full_r).norm() <= 1e-9 * full_r.norm());
      CHECK(solved.global.M.nonZeros() == full.M.nonZeros());  // --out writes M as read: in full
    }
    // The file written is the problem solved: the checker (which solves with M as stored) agrees.
    if (have_h5py()) {
      auto check = run_command("/usr/bin/python3 " + source_dir() + "/scripts/check_solution.py " + out);
      REQUIRE(check.exit_code == 0);
      CHECK(json_number(check.output, "error") <= 1.01e-8);
    }
  }
  auto bad = run_command(nscd_binary() + " solve " + full_path + " --triangular-mass both");
  CHECK(bad.exit_code == 2);
  CHECK_THAT(bad.output, Catch::Matchers::Contains("--triangular-mass"));
}

TEST_CASE("nscd solve --out on an unconverged or failed solve: JSON line, exit 3, the best iterate written",
          "[cli]") {
  TempDir tmp;
  SECTION("unconverged: the best iterate, whose error is the one printed") {
    const std::string in = shared_problem("fc2d_granularflowonwall_02020_00213.hdf5"), out = tmp.file("out.hdf5");
    auto r = run_command(nscd_binary() + " solve " + in + " --max-iter 3 --tol 1e-12 --out " + out);
    INFO(r.output);
    CHECK(r.exit_code == 3);
    CHECK(std::count(r.output.begin(), r.output.end(), '\n') == 1);
    CHECK(json_string(r.output, "status") == "max_iterations");
    const nscd::FclibFile solved = nscd::read_fclib(out);
    REQUIRE(solved.solution.has_value());
    const double error = nscd::local_error(solved.local, solved.solution->r).error;
    CHECK(error == Approx(json_number(r.output, "error")).epsilon(1e-5));
    CHECK(error > 1e-12);
  }
  SECTION("failed (M singular): the problem without /solution, not its input's reference") {
    nscd::GlobalProblem singular = tridiagonal_global_problem();
    std::vector<Triplet> m = {{0, 0, 1.0}, {0, 1, 2.0}, {1, 0, 0.5}, {1, 1, 1.0}};  // det 0, non-symmetric
    for (int i = 2; i < 6; ++i) m.emplace_back(i, i, 3.0);
    singular.M.setFromTriplets(m.begin(), m.end());
    nscd::FclibFile file;
    file.kind = nscd::FclibKind::global;
    file.global = singular;
    file.solution = nscd::Solution{nscd::Vector::Zero(4), nscd::Vector::Zero(4), nscd::Vector::Zero(6)};
    const std::string in = tmp.file("singular.hdf5"), out = tmp.file("singular-out.hdf5");
    nscd::write_fclib(in, file);
    auto r = run_command(nscd_binary() + " solve " + in + " --out " + out);
    INFO(r.output);
    CHECK(r.exit_code == 3);
    CHECK(std::count(r.output.begin(), r.output.end(), '\n') == 1);
    CHECK(json_string(r.output, "status") == "linear_solve_failed");
    CHECK_THAT(json_string(r.output, "message"), Catch::Matchers::Contains("numerically singular") &&
                                                      Catch::Matchers::Contains("without /solution"));
    const nscd::FclibFile written = nscd::read_fclib(out);
    CHECK_FALSE(written.solution.has_value());
    CHECK(written.global.M.nonZeros() == singular.M.nonZeros());
  }
  SECTION("bad input: exit 2, nothing written") {
    const std::string in = shared_problem("FC2D_SliderCrankLagrangian00000.hdf5"), out = tmp.file("bad.hdf5");
    const std::string history = tmp.file("bad.csv");
    auto r = run_command(nscd_binary() + " solve " + in + " --check-every 0 --out " + out + " --history " + history);
    CHECK(r.exit_code == 2);
    CHECK(!std::filesystem::exists(out));
    CHECK(!std::filesystem::exists(history));
  }
}

TEST_CASE("nscd solve --ipm-warm-start: ipm starts from the --guess, and only then", "[cli]") {
  // A corpus copy whose /guesses/1 is the original's reference solution: near this problem's.
  const std::string in = source_dir() + "/data/corpus/tune/gfc2d_granularflowonwall_00069_00350_mu2_noise1e-3_s1.hdf5";
  const std::string base = nscd_binary() + " solve " + in + " --solver ipm --tol 1e-10 --guess 1";
  const auto cold = run_command(base);
  const auto warm = run_command(base + " --ipm-warm-start");
  INFO(cold.output << warm.output);
  REQUIRE(cold.exit_code == 0);
  REQUIRE(warm.exit_code == 0);
  CHECK(json_number(warm.output, "error") <= 1e-10);
  // Without the flag the guess is not used: the iterations are those of a start from r = 0.
  const auto none = run_command(nscd_binary() + " solve " + in + " --solver ipm --tol 1e-10");
  CHECK(json_number(none.output, "iterations") == json_number(cold.output, "iterations"));
  CHECK(json_number(warm.output, "iterations") != json_number(cold.output, "iterations"));
}
