// nscd sweep --preset P --eta 0:0.7:0.1 [--seeds N] [--jobs N] --out DIR
//
// Each (eta, seed) is one `nscd biaxial` process in DIR/eta_E_seed_S/ (its log in
// log.txt there), at most --jobs at a time (one per core by default). A sweep that is
// run again picks up where it stopped: finished runs (summary.toml present) are kept,
// interrupted ones are resumed from their checkpoints. Then scripts/sweep_report.py
// writes DIR/comparison.md, DIR/comparison.csv and DIR/plots/.

#include "experiments/sweep_command.hpp"

#include "experiments/cli.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

extern char** environ;

namespace nscd {

namespace fs = std::filesystem;

namespace {

const std::vector<cli::OptionSpec>& sweep_options() {
  static const std::vector<cli::OptionSpec> specs = {
      {"preset", true, "quick | small | paper (see nscd biaxial --help; default quick)", "P"},
      {"eta", true, "values of eta: a list 0,0.2,0.4 or a range FIRST:LAST:STEP (default 0:0.7:0.1)", "SPEC"},
      {"seeds", true, "seeds per eta: 1..N (default 1)", "N"},
      {"jobs", true, "parallel processes (default: the number of cores)", "N"},
      {"solver", true, "contact solver backend (default nsgs)", "NAME"},
      {"tol", true, "solver tolerance per step", "T"},
      {"set", true, "parameter overrides passed to every run: key=value[,key=value...]", "K=V,..."},
      {"out", true, "the sweep's folder (created)", "DIR"},
      {"help", false, "show this help"},
  };
  return specs;
}

std::vector<double> parse_etas(const std::string& spec) {
  std::vector<double> out;
  if (spec.find(':') != std::string::npos) {
    double v[3];
    std::size_t start = 0;
    for (int k = 0; k < 3; ++k) {
      const std::size_t end = k < 2 ? spec.find(':', start) : spec.size();
      if (end == std::string::npos) throw cli::UsageError("option --eta: a range is FIRST:LAST:STEP (got '" + spec + "')");
      v[k] = cli::parse_real("eta", spec.substr(start, end - start));
      start = end + 1;
    }
    if (!(v[2] > 0.0) || v[1] < v[0]) throw cli::UsageError("option --eta: the range needs LAST >= FIRST and STEP > 0");
    for (int k = 0; v[0] + k * v[2] <= v[1] + 1e-9; ++k) out.push_back(std::round((v[0] + k * v[2]) * 1e9) / 1e9);
  } else {
    std::size_t start = 0;
    while (start <= spec.size()) {
      std::size_t end = spec.find(',', start);
      if (end == std::string::npos) end = spec.size();
      out.push_back(cli::parse_real("eta", spec.substr(start, end - start)));
      start = end + 1;
    }
  }
  for (double e : out)
    if (!(e >= 0.0 && e < 1.0)) throw cli::UsageError("option --eta: every eta must be in [0, 1) (got " + std::to_string(e) + ")");
  return out;
}

struct Run {
  double eta;
  int seed;
  fs::path folder;
  pid_t pid = -1;
  std::chrono::steady_clock::time_point started;
};

pid_t spawn(const std::vector<std::string>& argv, const fs::path& log) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  return rc == 0 ? pid : -1;
}

}  // namespace

int sweep_command(int argc, char** argv) {
  cli::Arguments args(argc, argv, 2, sweep_options());
  if (args.has("help")) {
    std::cout << "usage: nscd sweep --preset P --eta 0:0.7:0.1 [--seeds N] [--jobs N] --out DIR\n\n"
                 "Runs `nscd biaxial` for every eta and seed (parallel processes), then writes\n"
                 "DIR/comparison.md and DIR/comparison.csv (our values beside the paper's) and\n"
                 "DIR/plots/. Running the same command again resumes an interrupted sweep.\n\noptions:\n"
              << cli::help_text(sweep_options());
    return 0;
  }
  if (!args.positional().empty()) throw cli::UsageError("unexpected argument '" + args.positional()[0] + "'");
  if (!args.has("out")) throw cli::UsageError("option --out is required");
  const std::vector<double> etas = parse_etas(args.text("eta", "0:0.7:0.1"));
  const int seeds = args.integer("seeds", 1, 1);
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int jobs = args.integer("jobs", cores, 1);
  const std::string preset = args.text("preset", "quick");
  if (preset != "quick" && preset != "small" && preset != "paper")
    throw cli::UsageError("option --preset: '" + preset + "' is not one of quick, small, paper");
  const fs::path out = args.text("out", "");
  cli::check_output_folder(out.string(), "out");
  fs::create_directories(out);
  const std::string self = fs::read_symlink("/proc/self/exe").string();

  std::vector<Run> pending;
  for (double eta : etas)
    for (int seed = 1; seed <= seeds; ++seed) {
      char name[64];
      std::snprintf(name, sizeof name, "eta_%.2f_seed_%d", eta, seed);
      Run run;
      run.eta = eta;
      run.seed = seed;
      run.folder = out / name;
      pending.push_back(run);
    }
  const int total = static_cast<int>(pending.size());
  std::map<pid_t, Run> running;
  int finished = 0, failed = 0, already = 0;
  const auto start = std::chrono::steady_clock::now();
  std::size_t next = 0;
  auto launch = [&](Run run) {
    if (fs::exists(run.folder / "summary.toml")) {
      std::fprintf(stderr, "[sweep] %s: already finished\n", run.folder.filename().c_str());
      ++finished;
      ++already;
      return;
    }
    std::vector<std::string> a = {self, "biaxial", "--out", run.folder.string(), "--quiet", "--no-plots"};
    if (fs::exists(run.folder / "checkpoint.h5")) {
      a.push_back("--resume");
    } else {
      char eta[32];
      std::snprintf(eta, sizeof eta, "%.10g", run.eta);
      a.insert(a.end(), {"--preset", preset, "--eta", eta, "--seed", std::to_string(run.seed)});
      if (args.has("solver")) a.insert(a.end(), {"--solver", args.text("solver", "")});
      if (args.has("tol")) a.insert(a.end(), {"--tol", args.text("tol", "")});
      if (args.has("set")) a.insert(a.end(), {"--set", args.text("set", "")});
      fs::create_directories(run.folder);
    }
    run.started = std::chrono::steady_clock::now();
    run.pid = spawn(a, run.folder / "log.txt");
    if (run.pid < 0) throw cli::UsageError("cannot start " + self);
    std::fprintf(stderr, "[sweep] started %s (pid %d)\n", run.folder.filename().c_str(), run.pid);
    running[run.pid] = run;
  };
  while (next < pending.size() || !running.empty()) {
    while (next < pending.size() && static_cast<int>(running.size()) < jobs) launch(pending[next++]);
    if (running.empty()) continue;
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, 0);
    if (pid < 0) break;
    auto it = running.find(pid);
    if (it == running.end()) continue;
    const Run run = it->second;
    running.erase(it);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - run.started).count();
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
    ++finished;
    if (!ok) ++failed;
    std::fprintf(stderr, "[sweep] %d/%d %s %s in %.0f s (sweep %.0f s elapsed)%s\n", finished, total,
                 run.folder.filename().c_str(), ok ? "finished" : "FAILED", seconds, elapsed,
                 ok ? "" : (" see " + (run.folder / "log.txt").string()).c_str());
  }
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (already > 0)
    std::printf("nscd sweep: %d runs (%d finished earlier, %d failed), this invocation %.0f s; folder %s\n", total,
                already, failed, elapsed, out.c_str());
  else
    std::printf("nscd sweep: %d runs (%d failed) in %.0f s; folder %s\n", total, failed, elapsed, out.c_str());
  const std::string report =
      "/usr/bin/python3 '" + std::string(NSCD_SOURCE_DIR) + "/scripts/sweep_report.py' '" + out.string() + "'";
  if (std::system(report.c_str()) != 0) {
    std::fprintf(stderr, "nscd sweep: the report failed (%s)\n", report.c_str());
    return 1;
  }
  return failed ? 3 : 0;
}

}  // namespace nscd
