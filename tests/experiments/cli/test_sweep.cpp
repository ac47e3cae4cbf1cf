// `nscd sweep` end to end on two tiny runs: the MPI task farm (two ranks under mpirun)
// writes the report the local process pool writes; a sweep run again keeps its finished
// runs; an MPI sweep killed part way leaves no run process behind and, started again,
// ends with the same report.
#include <catch2/catch.hpp>

#include "support.hpp"

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

using namespace nscd::test;
namespace fs = std::filesystem;

namespace {

// Two tiny runs (40 particles, eps_q up to 0.02), as in the biaxial tests.
std::string sweep_args(const std::string& out) {
  return " sweep --preset quick --eta 0.2,0.4 --set particles=40,eps_q_max=0.02,checkpoint_every=50,series_every=10"
         " --out " + out;
}

// mpirun with K ranks on this machine, whatever its cores (and as root, as CI runs).
// In a sanitizer build the ranks do not check for leaks: OpenMPI keeps allocations past
// MPI_Finalize in plugins it has unloaded, which LeakSanitizer can neither name nor be
// told to suppress (the other tests check nscd's own code for leaks).
std::string mpirun(int ranks) {
  std::string m = "ASAN_OPTIONS='";
  if (const char* asan = std::getenv("ASAN_OPTIONS")) m += asan;
  m += ":detect_leaks=0' ";
  m += NSCD_MPIEXEC;
  m += " -n " + std::to_string(ranks) + " --oversubscribe";
  if (::geteuid() == 0) m += " --allow-run-as-root";
  return m + " ";
}

// Processes (other than this one) whose command line mentions `text`.
int processes_mentioning(const std::string& text) {
  int count = 0;
  for (const auto& entry : fs::directory_iterator("/proc")) {
    const std::string name = entry.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos || name == std::to_string(::getpid())) continue;
    std::string cmdline = read_file(entry.path() / "cmdline");
    for (char& c : cmdline)
      if (c == '\0') c = ' ';
    if (cmdline.find(text) != std::string::npos && cmdline.find("/bin/sh -c") == std::string::npos) ++count;
  }
  return count;
}

void require_same_report(const std::string& a, const std::string& b) {
  for (const char* file : {"comparison.md", "comparison.csv", "eta_0.20_seed_1/summary.toml", "eta_0.40_seed_1/summary.toml"}) {
    INFO(file);
    const std::string x = read_file(fs::path(a) / file), y = read_file(fs::path(b) / file);
    REQUIRE(!x.empty());
    REQUIRE(x == y);
  }
}

}  // namespace

TEST_CASE("sweep under mpirun: two ranks share the runs and write the local pool's report", "[sweep][mpi]") {
  TempDir tmp;
  const std::string local = tmp.file("local"), farmed = tmp.file("mpi");
  const auto l = run_command(nscd_binary() + sweep_args(local) + " --jobs 2");
  INFO(l.output);
  REQUIRE(l.exit_code == 0);

  const auto m = run_command(mpirun(2) + nscd_binary() + sweep_args(farmed));
  INFO(m.output);
  REQUIRE(m.exit_code == 0);
  // The first round is static: rank r takes the r-th run; rank 0 alone reports.
  CHECK(m.output.find("started eta_0.20_seed_1 on rank 0") != std::string::npos);
  CHECK(m.output.find("started eta_0.40_seed_1 on rank 1") != std::string::npos);
  CHECK(m.output.find("2/2 eta_") != std::string::npos);
  std::size_t finals = 0;
  for (std::size_t at = m.output.find("nscd sweep: 2 runs"); at != std::string::npos;
       at = m.output.find("nscd sweep: 2 runs", at + 1))
    ++finals;
  CHECK(finals == 1);
  require_same_report(local, farmed);

  // Started again: nothing to run, the same report.
  const std::string before = read_file(fs::path(farmed) / "comparison.md");
  const auto again = run_command(mpirun(2) + nscd_binary() + sweep_args(farmed));
  INFO(again.output);
  REQUIRE(again.exit_code == 0);
  CHECK(again.output.find("eta_0.40_seed_1: already finished") != std::string::npos);
  CHECK(again.output.find("started") == std::string::npos);
  CHECK(read_file(fs::path(farmed) / "comparison.md") == before);
}

TEST_CASE("sweep under mpirun: bad input is one line from rank 0, exit code 2, nothing written", "[sweep][mpi]") {
  TempDir tmp;
  const std::string out = tmp.file("bad");
  const auto r = run_command(mpirun(2) + nscd_binary() + sweep_args(out) + " --preset huge");
  INFO(r.output);
  CHECK(r.exit_code == 2);
  std::size_t lines = 0;
  for (std::size_t at = r.output.find("nscd sweep: option --preset"); at != std::string::npos;
       at = r.output.find("nscd sweep: option --preset", at + 1))
    ++lines;
  CHECK(lines == 1);
  CHECK(!fs::exists(out));
}

TEST_CASE("sweep under mpirun: a sweep killed part way resumes to the local pool's report", "[sweep][mpi][resume]") {
  TempDir tmp;
  const std::string local = tmp.file("local"), killed = tmp.file("killed");
  const auto l = run_command(nscd_binary() + sweep_args(local) + " --jobs 2");
  INFO(l.output);
  REQUIRE(l.exit_code == 0);

  // SIGTERM to mpirun (what Ctrl-C and Slurm's scancel send): mpirun passes it to the
  // ranks, and the runs die with their rank. The signal goes once a rank has started a run
  // (the ranks are past MPI_Init): OpenMPI 4.1's mpirun, signalled while it
  // is still launching the ranks, can wait forever on ranks that have died (its launch
  // tracker, open-mpi/ompi#9371), which is mpirun's doing, not the sweep's. mpirun must then
  // exit within 30 s; if it does not, it is killed and the test fails.
  int interrupted = 0;
  for (double delay : {0.0, 0.4}) {
    std::string shell = "(";
    const std::string out = tmp.file("mpirun.out");
    shell += mpirun(2) + nscd_binary() + sweep_args(killed) + " > " + out + " 2>&1";
    shell += " & pid=$!; for i in $(seq 1000); do grep -q 'started eta_' " + out + " && break; sleep 0.02; done;"
             " sleep " + std::to_string(delay) + "; kill -TERM $pid 2>/dev/null && echo sent;"
             " for i in $(seq 300); do kill -0 $pid 2>/dev/null || break; sleep 0.1; done;"
             " if kill -0 $pid 2>/dev/null; then echo mpirun-did-not-exit; kill -KILL $pid; fi; wait $pid; cat " + out + ")";
    const auto k = run_command(shell);
    INFO(k.output);
    CHECK(k.output.find("mpirun-did-not-exit") == std::string::npos);
    if (k.output.find("sent") != std::string::npos) ++interrupted;
    // No run of the killed sweep may go on writing into its folder.
    int left = -1;
    for (int tries = 0; tries < 50 && left != 0; ++tries) {
      left = processes_mentioning(killed);
      if (left != 0) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    INFO(k.output);
    REQUIRE(left == 0);
  }
  WARN(interrupted << " of 2 MPI sweeps were killed before they finished");
  const auto resumed = run_command(mpirun(2) + nscd_binary() + sweep_args(killed));
  INFO(resumed.output);
  REQUIRE(resumed.exit_code == 0);
  require_same_report(local, killed);
}

TEST_CASE("sweep: the running runs' progress from their logs every --progress-every seconds", "[sweep]") {
  TempDir tmp;
  const std::string out = tmp.file("sweep");
  // One run of a few seconds (300 particles), reported on every 0.5 s.
  const auto r = run_command(nscd_binary() +
                             " sweep --preset quick --eta 0.3 --set particles=300,eps_q_max=0.02 --jobs 1"
                             " --progress-every 0.5 --out " + out);
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  CHECK(r.output.find("[sweep] running eta_0.30_seed_1 (") != std::string::npos);
  // The run's log holds its progress lines, one per line (not the terminal's rewritten line).
  const std::string log = read_file(fs::path(out) / "eta_0.30_seed_1" / "log.txt");
  INFO(log);
  CHECK(log.find("[compaction] step ") != std::string::npos);
  CHECK(log.find("[biaxial] step ") != std::string::npos);
  CHECK(log.find('\r') == std::string::npos);
  // And the sweep's lines quote them.
  CHECK((r.output.find(": [compaction] step ") != std::string::npos ||
         r.output.find(": [biaxial] step ") != std::string::npos));
  // A bad value is one line naming the option.
  const auto bad = run_command(nscd_binary() + " sweep --preset quick --progress-every 0 --out " + tmp.file("bad"));
  CHECK(bad.exit_code == 2);
  CHECK(bad.output.find("--progress-every") != std::string::npos);
  CHECK(!fs::exists(tmp.file("bad")));
}
