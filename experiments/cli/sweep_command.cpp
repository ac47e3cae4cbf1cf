// nscd sweep --preset P --eta 0:0.7:0.1 [--seeds N] [--jobs N] --out DIR
//
// Each (eta, seed) is one `nscd biaxial` process in DIR/eta_E_seed_S/ (its log in
// log.txt there). A sweep that is run again picks up where it stopped: finished runs
// (summary.toml present) are kept, interrupted ones are resumed from their checkpoints.
// Then scripts/sweep_report.py writes DIR/comparison.md, DIR/comparison.csv and DIR/plots/.
//
// Two ways to run it:
// - alone: a local pool of at most --jobs child processes (one per core by default);
// - under mpirun or srun with more than one rank: a dynamic task farm over MPI_COMM_WORLD.
//   Every rank runs at most --jobs runs at a time (1 by default), each as a child
//   process; rank 0 also hands out the runs: the first round is static (slot s of rank r
//   takes the (r * jobs + s)-th run still to do), then a rank asks rank 0 for the next run
//   whenever a slot frees. Rank 0 writes the report after MPI_Finalize. DIR must be on a
//   file system that all ranks see.
//
// A run is a child process rather than a call inside the rank: a run that crashes costs
// that run only, and its process is the same `nscd biaxial` as in the local pool, so the
// two ways give the same run folders. The child is made by posix_spawn (vfork semantics,
// then exec): unlike fork, no copy-on-write copy of the MPI process's memory (registered
// with the network) is made, and the child never calls MPI. The child is told (NSCD_EXIT_WITH_PARENT) to die with
// its parent (PR_SET_PDEATHSIG), so a killed sweep, local or MPI, leaves no run behind
// that would write into a folder a restarted sweep resumes.

#include "experiments/cli/sweep_command.hpp"

#include "experiments/cli/cli.hpp"
#include "experiments/granular/biaxial.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <fcntl.h>
// The C API only (not the deprecated C++ bindings that mpi.h would pull in).
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#include <sched.h>
#include <spawn.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

extern char** environ;

namespace nscd {

namespace fs = std::filesystem;

namespace {

constexpr const char* kExitWithParent = "NSCD_EXIT_WITH_PARENT";

// The defaults of the options, read by the help and by the parsing.
constexpr const char* kDefaultEtas = "0:0.7:0.1";  // the paper's eta range
constexpr int kDefaultSeeds = 1;                   // seeds per eta
constexpr int kDefaultJobsPerRank = 1;             // under MPI (alone: one per core)
constexpr double kDefaultProgressEvery = 300.0;    // s between the lines on the running runs
constexpr double kRunLogEvery = 60.0;              // s between a run's progress lines in its log.txt
constexpr auto kIdle = std::chrono::milliseconds(50);  // polling interval (runs last seconds to hours)

const std::vector<cli::OptionSpec>& sweep_options() {
  static const std::vector<cli::OptionSpec> specs = {
      {"preset", true, "one of " + biaxial_preset_names() + " (nscd biaxial --help lists their values; default " +
                           biaxial_presets().front().name + ")", "P"},
      {"eta", true, std::string("values of eta: a list 0,0.2,0.4 or a range FIRST:LAST:STEP (default ") + kDefaultEtas + ")",
       "SPEC"},
      {"seeds", true, "seeds per eta: 1..N (default " + std::to_string(kDefaultSeeds) + ")", "N"},
      {"jobs", true,
       "runs at a time (default: the number of cores; under MPI: per rank, default " +
           std::to_string(kDefaultJobsPerRank) + ")",
       "N"},
      {"solver", true, "contact solver backend (default the preset's, " + biaxial_presets().front().parameters.solver + ")", "NAME"},
      {"tol", true, "solver tolerance per step", "T"},
      {"set", true, "parameter overrides passed to every run: key=value[,key=value...]", "K=V,..."},
      {"out", true, "the sweep's folder (created)", "DIR"},
      {"progress-every", true,
       "seconds between the lines on the running runs (each run's latest progress, from its log.txt; default " +
           cli::number(kDefaultProgressEvery) + ")",
       "S"},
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
};

// What every run of the sweep is given, from the command line (the same on every rank).
struct SweepSettings {
  std::string preset;
  std::string solver, tol, overrides;  // empty: not given
  fs::path out;
  double progress_every = kDefaultProgressEvery;  // s
  std::string self;  // this executable
  std::vector<Run> runs;
};

bool finished(const Run& run) { return fs::exists(run.folder / "summary.toml"); }

// The `nscd biaxial` command of one run: a resume when the run left a checkpoint,
// a fresh start otherwise (then its folder is created).
std::vector<std::string> biaxial_argv(const SweepSettings& s, const Run& run) {
  std::vector<std::string> a = {s.self, "biaxial", "--out", run.folder.string(), "--quiet", "--no-plots",
                                 "--log-every", cli::number(std::min(kRunLogEvery, s.progress_every))};
  if (fs::exists(run.folder / "checkpoint.h5")) {
    a.push_back("--resume");
  } else {
    char eta[32];
    std::snprintf(eta, sizeof eta, "%.10g", run.eta);
    a.insert(a.end(), {"--preset", s.preset, "--eta", eta, "--seed", std::to_string(run.seed)});
    if (!s.solver.empty()) a.insert(a.end(), {"--solver", s.solver});
    if (!s.tol.empty()) a.insert(a.end(), {"--tol", s.tol});
    if (!s.overrides.empty()) a.insert(a.end(), {"--set", s.overrides});
    fs::create_directories(run.folder);
  }
  return a;
}

// Starts argv[0] with stdout and stderr appended to `log`, and NSCD_EXIT_WITH_PARENT set
// to this process's id; -1 when it cannot be started. The sweep's parallelism is its runs:
// each run gets OMP_NUM_THREADS=1 (one thread per run, StepOptions::threads) unless the
// sweep's environment sets OMP_NUM_THREADS.
pid_t spawn(const std::vector<std::string>& argv, const fs::path& log) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const std::string parent = std::string(kExitWithParent) + "=" + std::to_string(::getpid());
  std::vector<char*> env;
  for (char** e = environ; *e; ++e)
    if (std::strncmp(*e, kExitWithParent, std::strlen(kExitWithParent)) != 0) env.push_back(*e);
  env.push_back(const_cast<char*>(parent.c_str()));
  static char one_thread[] = "OMP_NUM_THREADS=1";
  if (std::getenv("OMP_NUM_THREADS") == nullptr) env.push_back(one_thread);
  env.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, args[0], &actions, nullptr, args.data(), env.data());
  posix_spawn_file_actions_destroy(&actions);
  return rc == 0 ? pid : -1;
}

struct Outcome {
  int run = -1;  // index in SweepSettings::runs
  bool ok = false;
  double seconds = 0.0;
};

// The runs this process is running, as child processes.
class ChildPool {
 public:
  // rank: shown in the log lines under MPI (-1: a local sweep).
  ChildPool(const SweepSettings& settings, int rank) : settings_(settings), rank_(rank) {}

  int running() const { return static_cast<int>(children_.size()); }

  void start(int index) {
    const Run& run = settings_.runs[static_cast<std::size_t>(index)];
    const pid_t pid = spawn(biaxial_argv(settings_, run), run.folder / "log.txt");
    if (pid < 0) throw cli::UsageError("cannot start " + settings_.self);
    if (rank_ < 0)
      std::fprintf(stderr, "[sweep] started %s (pid %d)\n", run.folder.filename().c_str(), pid);
    else
      std::fprintf(stderr, "[sweep] started %s on rank %d (pid %d)\n", run.folder.filename().c_str(), rank_, pid);
    children_[pid] = {index, std::chrono::steady_clock::now()};
  }

  // The children that ended (without waiting: the loops poll). Only this
  // pool's own children are waited for (under MPI the library may have its own).
  std::vector<Outcome> reap() {
    std::vector<Outcome> out;
    int status = 0;
    std::vector<pid_t> ended;
    for (const auto& [pid, child] : children_) {
      if (::waitpid(pid, &status, WNOHANG) == pid) {
        ended.push_back(pid);
        statuses_[pid] = status;
      }
    }
    for (pid_t pid : ended) collect(pid, statuses_[pid], out);
    statuses_.clear();
    return out;
  }

  // Every settings_.progress_every seconds, one line per running run: its latest progress
  // line, the last line of its log.txt (nscd biaxial --log-every).
  void report_running() {
    const auto now = std::chrono::steady_clock::now();
    if (std::chrono::duration<double>(now - last_report_).count() < settings_.progress_every) return;
    last_report_ = now;
    for (const auto& [pid, child] : children_) {
      const Run& run = settings_.runs[static_cast<std::size_t>(child.index)];
      const double minutes = std::chrono::duration<double>(now - child.started).count() / 60.0;
      std::fprintf(stderr, "[sweep] running %s (%.0f min): %s\n", run.folder.filename().c_str(), minutes,
                   last_line(run.folder / "log.txt").c_str());
    }
  }

 private:
  // The last non-empty line of a file, from its last 4 KiB ("no progress yet" when none).
  static std::string last_line(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return "no progress yet";
    in.seekg(0, std::ios::end);
    const std::streamoff size = in.tellg();
    const std::streamoff start = std::max<std::streamoff>(0, size - 4096);
    in.seekg(start);
    std::string tail(static_cast<std::size_t>(size - start), '\0');
    in.read(tail.data(), static_cast<std::streamsize>(tail.size()));
    std::string line, last;
    std::istringstream lines(tail);
    while (std::getline(lines, line))
      if (!line.empty() && line.find_first_not_of(" \r") != std::string::npos) last = line;
    return last.empty() ? "no progress yet" : last;
  }

  struct Child {
    int index;
    std::chrono::steady_clock::time_point started;
  };
  void collect(pid_t pid, int status, std::vector<Outcome>& out) {
    auto it = children_.find(pid);
    if (it == children_.end()) return;
    Outcome o;
    o.run = it->second.index;
    o.ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
    o.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - it->second.started).count();
    children_.erase(it);
    out.push_back(o);
  }

  const SweepSettings& settings_;
  int rank_;
  std::map<pid_t, Child> children_;
  std::map<pid_t, int> statuses_;
  std::chrono::steady_clock::time_point last_report_ = std::chrono::steady_clock::now();
};

// The progress lines and the counts of the final line.
struct Progress {
  const SweepSettings& settings;
  int total = 0, done = 0, failed = 0, already = 0;
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();

  Progress(const SweepSettings& s) : settings(s), total(static_cast<int>(s.runs.size())) {}

  double elapsed() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); }

  void finished_earlier(const Run& run) {
    std::fprintf(stderr, "[sweep] %s: already finished\n", run.folder.filename().c_str());
    ++done;
    ++already;
  }

  void record(const Outcome& o, int rank) {
    const Run& run = settings.runs[static_cast<std::size_t>(o.run)];
    ++done;
    if (!o.ok) ++failed;
    const std::string where = rank < 0 ? "" : " on rank " + std::to_string(rank);
    std::fprintf(stderr, "[sweep] %d/%d %s %s in %.0f s%s (sweep %.0f s elapsed)%s\n", done, total,
                 run.folder.filename().c_str(), o.ok ? "finished" : "FAILED", o.seconds, where.c_str(), elapsed(),
                 o.ok ? "" : (" see " + (run.folder / "log.txt").string()).c_str());
  }

  void print_final() const {
    if (already > 0)
      std::printf("nscd sweep: %d runs (%d finished earlier, %d failed), this invocation %.0f s; folder %s\n", total,
                  already, failed, elapsed(), settings.out.c_str());
    else
      std::printf("nscd sweep: %d runs (%d failed) in %.0f s; folder %s\n", total, failed, elapsed(),
                  settings.out.c_str());
    std::fflush(stdout);
  }
};

// Local pool: at most `jobs` children at a time.
void run_local(const SweepSettings& settings, int jobs, Progress& progress) {
  std::vector<int> queue;
  for (std::size_t i = 0; i < settings.runs.size(); ++i) {
    if (finished(settings.runs[i]))
      progress.finished_earlier(settings.runs[i]);
    else
      queue.push_back(static_cast<int>(i));
  }
  ChildPool pool(settings, -1);
  std::size_t next = 0;
  while (next < queue.size() || pool.running() > 0) {
    while (next < queue.size() && pool.running() < jobs) pool.start(queue[next++]);
    const std::vector<Outcome> ended = pool.reap();
    for (const Outcome& o : ended) progress.record(o, -1);
    pool.report_running();
    if (ended.empty()) std::this_thread::sleep_for(kIdle);
  }
}

// ---------------------------------------------------------------------------- MPI farm
// Messages: a worker sends rank 0 {kind, run, ok, seconds} (kRequest: give me a run;
// kResult: that run ended), with one tag so that a result arrives before the request
// that follows it. Rank 0 answers a request with a run index, or -1: nothing left, stop.
constexpr int kTagToRoot = 1, kTagAssign = 2;
constexpr double kRequest = 0.0, kResult = 1.0;

void check_mpi(int rc, const char* what) {
  if (rc != MPI_SUCCESS) throw std::runtime_error(std::string("MPI: ") + what + " failed");
}

// The runs still to do, decided by rank 0 (which also prints the finished ones) and
// broadcast, so every rank knows the first round.
std::vector<int> runs_to_do(const SweepSettings& settings, int rank, Progress& progress) {
  std::vector<int> todo;
  if (rank == 0)
    for (std::size_t i = 0; i < settings.runs.size(); ++i) {
      if (finished(settings.runs[i]))
        progress.finished_earlier(settings.runs[i]);
      else
        todo.push_back(static_cast<int>(i));
    }
  int count = static_cast<int>(todo.size());
  check_mpi(MPI_Bcast(&count, 1, MPI_INT, 0, MPI_COMM_WORLD), "MPI_Bcast");
  todo.resize(static_cast<std::size_t>(count));
  if (count > 0) check_mpi(MPI_Bcast(todo.data(), count, MPI_INT, 0, MPI_COMM_WORLD), "MPI_Bcast");
  return todo;
}

void farm_root(const SweepSettings& settings, const std::vector<int>& todo, int jobs, int ranks, Progress& progress) {
  ChildPool pool(settings, 0);
  const int total = static_cast<int>(todo.size());
  for (int s = 0; s < jobs && s < total; ++s) pool.start(todo[static_cast<std::size_t>(s)]);
  int next = std::min(total, ranks * jobs);  // the first round went out statically
  int reported = 0, stopped = 0;
  while (reported < total || stopped < ranks - 1) {
    bool busy = false;
    for (const Outcome& o : pool.reap()) {
      progress.record(o, 0);
      ++reported;
      busy = true;
    }
    pool.report_running();
    while (pool.running() < jobs && next < total) {
      pool.start(todo[static_cast<std::size_t>(next++)]);
      busy = true;
    }
    for (;;) {
      int flag = 0;
      MPI_Status status;
      check_mpi(MPI_Iprobe(MPI_ANY_SOURCE, kTagToRoot, MPI_COMM_WORLD, &flag, &status), "MPI_Iprobe");
      if (!flag) break;
      busy = true;
      double message[4];
      check_mpi(MPI_Recv(message, 4, MPI_DOUBLE, status.MPI_SOURCE, kTagToRoot, MPI_COMM_WORLD, MPI_STATUS_IGNORE),
                "MPI_Recv");
      if (message[0] == kResult) {
        Outcome o;
        o.run = static_cast<int>(message[1]);
        o.ok = message[2] != 0.0;
        o.seconds = message[3];
        progress.record(o, status.MPI_SOURCE);
        ++reported;
      } else {
        int assigned = -1;
        if (next < total)
          assigned = todo[static_cast<std::size_t>(next++)];
        else
          ++stopped;
        check_mpi(MPI_Send(&assigned, 1, MPI_INT, status.MPI_SOURCE, kTagAssign, MPI_COMM_WORLD), "MPI_Send");
      }
    }
    if (!busy) std::this_thread::sleep_for(kIdle);
  }
}

void farm_worker(const SweepSettings& settings, const std::vector<int>& todo, int jobs, int rank) {
  ChildPool pool(settings, rank);
  const int total = static_cast<int>(todo.size());
  for (int s = 0; s < jobs && rank * jobs + s < total; ++s) pool.start(todo[static_cast<std::size_t>(rank * jobs + s)]);
  bool stop = false, asking = false;
  int assigned = -1;
  MPI_Request reply = MPI_REQUEST_NULL;
  while (!stop || pool.running() > 0) {
    bool busy = false;
    for (const Outcome& o : pool.reap()) {
      double message[4] = {kResult, static_cast<double>(o.run), o.ok ? 1.0 : 0.0, o.seconds};
      check_mpi(MPI_Send(message, 4, MPI_DOUBLE, 0, kTagToRoot, MPI_COMM_WORLD), "MPI_Send");
      busy = true;
    }
    pool.report_running();
    if (!stop && !asking && pool.running() < jobs) {
      double message[4] = {kRequest, -1.0, 0.0, 0.0};
      check_mpi(MPI_Send(message, 4, MPI_DOUBLE, 0, kTagToRoot, MPI_COMM_WORLD), "MPI_Send");
      check_mpi(MPI_Irecv(&assigned, 1, MPI_INT, 0, kTagAssign, MPI_COMM_WORLD, &reply), "MPI_Irecv");
      asking = true;
      busy = true;
    }
    if (asking) {
      int flag = 0;
      check_mpi(MPI_Test(&reply, &flag, MPI_STATUS_IGNORE), "MPI_Test");
      if (flag) {
        asking = false;
        busy = true;
        if (assigned < 0)
          stop = true;
        else
          pool.start(assigned);
      }
    }
    if (!busy) std::this_thread::sleep_for(kIdle);
  }
}

// The number of processes the launcher says it started (0: not said).
int launcher_world_size() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"})
    if (const char* v = std::getenv(name)) return std::atoi(v);
  return 0;
}

bool started_by_mpi_launcher() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"})
    if (std::getenv(name)) return true;
  return false;
}

// This process's rank as the launcher states it (before MPI_Init), 0 when not said.
int launcher_rank() {
  for (const char* name : {"OMPI_COMM_WORLD_RANK", "PMIX_RANK", "PMI_RANK"})
    if (const char* v = std::getenv(name)) return std::atoi(v);
  return 0;
}

int cores_of_this_process() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) != 0) return static_cast<int>(std::thread::hardware_concurrency());
  return CPU_COUNT(&set);
}

// The comparison with the paper (scripts/sweep_report.py), in a child that dies with this
// process like the runs do (called in the local pool, or on rank 0 after MPI_Finalize).
int write_report(const SweepSettings& settings, const Progress& progress) {
  progress.print_final();
  const std::string python = "/usr/bin/python3";
  const std::string script = std::string(NSCD_SOURCE_DIR) + "/scripts/sweep_report.py";
  const std::string out = settings.out.string();
  char* const argv[] = {const_cast<char*>(python.c_str()), const_cast<char*>(script.c_str()),
                        const_cast<char*>(out.c_str()), nullptr};
  const pid_t parent = ::getpid();
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {  // only async-signal-safe calls until exec
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) _exit(127);
    ::execve(argv[0], argv, environ);
    _exit(127);
  }
  int status = 0;
  const bool ok = pid > 0 && ::waitpid(pid, &status, 0) == pid && WIFEXITED(status) && WEXITSTATUS(status) == 0;
  if (!ok) {
    std::fprintf(stderr, "nscd sweep: the report failed (%s %s %s)\n", python.c_str(), script.c_str(), out.c_str());
    return 1;
  }
  return progress.failed ? 3 : 0;
}

}  // namespace

void exit_with_parent_if_asked() {
  const char* parent = std::getenv(kExitWithParent);
  if (!parent) return;
  const pid_t expected = static_cast<pid_t>(std::atol(parent));
  ::unsetenv(kExitWithParent);
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (::getppid() != expected) _exit(1);  // the parent died before the line above
}

int sweep_command(int argc, char** argv) {
  const bool under_mpi = started_by_mpi_launcher();
  // Bad input is reported once (by rank 0), before MPI starts.
  try {
    cli::Arguments args(argc, argv, 2, sweep_options());
    if (args.has("help")) {
      if (launcher_rank() != 0) return 0;
      std::cout << "usage: nscd sweep --preset P --eta " << kDefaultEtas << " [--seeds N] [--jobs N] --out DIR\n"
                   "       mpirun -n K nscd sweep ... --out DIR      (K ranks, --jobs runs at a time each)\n\n"
                   "Runs `nscd biaxial` for every eta and seed (parallel processes), then writes\n"
                   "DIR/comparison.md and DIR/comparison.csv (our values beside the paper's) and\n"
                   "DIR/plots/. Running the same command again resumes an interrupted sweep.\n"
                   "Under mpirun or srun the runs are handed out over the ranks (rank 0 deals them\n"
                   "and writes the report); DIR must be on a file system every rank sees.\n\noptions:\n"
                << cli::help_text(sweep_options());
      return 0;
    }
    if (!args.positional().empty()) throw cli::UsageError("unexpected argument '" + args.positional()[0] + "'");
    if (!args.has("out")) throw cli::UsageError("option --out is required");
    SweepSettings settings;
    const std::vector<double> etas = parse_etas(args.text("eta", kDefaultEtas));
    const int seeds = args.integer("seeds", kDefaultSeeds, 1);
    const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    const int local_jobs = args.integer("jobs", cores, 1);
    const int rank_jobs = args.integer("jobs", kDefaultJobsPerRank, 1);
    settings.preset = args.text("preset", biaxial_presets().front().name);
    if (!find_biaxial_preset(settings.preset))
      throw cli::UsageError("option --preset: '" + settings.preset + "' is not one of " + biaxial_preset_names());
    settings.solver = args.text("solver", "");
    settings.tol = args.text("tol", "");
    settings.overrides = args.text("set", "");
    settings.out = args.text("out", "");
    settings.progress_every = args.positive("progress-every", kDefaultProgressEvery);
    cli::check_output_folder(settings.out.string(), "out");
    settings.self = fs::read_symlink("/proc/self/exe").string();
    for (double eta : etas)
      for (int seed = 1; seed <= seeds; ++seed) {
        char name[64];
        std::snprintf(name, sizeof name, "eta_%.2f_seed_%d", eta, seed);
        settings.runs.push_back({eta, seed, settings.out / name});
      }

    if (!under_mpi) {
      fs::create_directories(settings.out);
      Progress progress(settings);
      run_local(settings, local_jobs, progress);
      return write_report(settings, progress);
    }

    // ------------------------------------------------------------------ under MPI
    check_mpi(MPI_Init(&argc, &argv), "MPI_Init");
    int rank = 0, ranks = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &ranks);
    const int stated = launcher_world_size();
    if (ranks == 1 && stated > 1) {
      MPI_Finalize();
      throw cli::UsageError("started as one of " + std::to_string(stated) +
                            " processes, but MPI sees only this one: start it with the mpirun of OpenMPI, the MPI "
                            "nscd is built with (or srun --mpi=pmix)");
    }
    if (ranks == 1) {  // mpirun -n 1, srun -n 1: the local pool
      MPI_Finalize();
      fs::create_directories(settings.out);
      Progress progress(settings);
      run_local(settings, local_jobs, progress);
      return write_report(settings, progress);
    }
    Progress progress(settings);
    try {
      if (rank == 0) fs::create_directories(settings.out);
      const int usable = cores_of_this_process();
      if (rank_jobs > usable)
        std::fprintf(stderr,
                     "[sweep] rank %d: --jobs %d, but this rank is bound to %d core(s); start it with "
                     "mpirun --bind-to none, or give each rank %d cores (srun --cpus-per-task=%d)\n",
                     rank, rank_jobs, usable, rank_jobs, rank_jobs);
      const std::vector<int> todo = runs_to_do(settings, rank, progress);
      if (rank == 0)
        farm_root(settings, todo, rank_jobs, ranks, progress);
      else
        farm_worker(settings, todo, rank_jobs, rank);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "nscd sweep: rank %d: %s\n", rank, e.what());
      MPI_Abort(MPI_COMM_WORLD, 1);
      return 1;
    }
    MPI_Finalize();
    if (rank != 0) return 0;
    return write_report(settings, progress);
  } catch (const cli::UsageError&) {
    if (under_mpi && launcher_rank() != 0) return 2;  // rank 0 says it
    throw;
  }
}

}  // namespace nscd
