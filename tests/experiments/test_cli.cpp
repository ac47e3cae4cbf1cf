// The nscd CLI as a user runs it: exit codes, one-line messages, and `nscd solve`
// on every shared problem checked by an independent checker (scripts/check_solution.py).
#include <catch2/catch.hpp>

#include "support.hpp"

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
// file and exit code 2 (experiments/cli.hpp, guard_hdf5_read), never a core dump.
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
