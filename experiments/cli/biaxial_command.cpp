// nscd biaxial: the command line of the biaxial test (the driver and its stages:
// experiments/granular/biaxial.hpp): a new run, --resume, --summarize.

#include "experiments/cli/biaxial_command.hpp"

#include "contact/stepper.hpp"
#include "experiments/cli/cli.hpp"
#include "experiments/granular/biaxial.hpp"
#include "experiments/granular/biaxial_summary.hpp"
#include "experiments/granular/config.hpp"
#include "solvers/options.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

namespace nscd {

namespace fs = std::filesystem;

namespace {

using cli::number;

// The defaults the help quotes are the first preset's (BiaxialParameters' in-class values).
const std::vector<cli::OptionSpec>& biaxial_options() {
  static const std::vector<cli::OptionSpec> specs = [] {
    const BiaxialParameters& d = biaxial_presets().front().parameters;
    return std::vector<cli::OptionSpec>{
        {"preset", true, "one of " + biaxial_preset_names() + " (default " + d.preset + "; their values below)", "P"},
        {"eta", true, "elongation of the particles, in [0, 1) (default " + number(d.eta) + ")", "E"},
        {"seed", true, "seed of the deposition and orientations (default " + std::to_string(d.seed) + ")", "S"},
        {"solver", true, "contact solver backend (default " + d.solver + ")", "NAME"},
        {"tol", true, "solver tolerance per step (default " + number(d.tolerance) + ")", "T"},
        {"packing", true, "shear the compacted packing of an earlier run (its folder) instead of preparing one; "
                          "the sample's parameters (particles, eta, seed, sizes, density, sigma0) must be its", "RUN"},
        {"config", true, "a parameter file (key = value lines); see parameters.toml of any run", "FILE"},
        {"set", true, "override parameters: key=value[,key=value...]", "K=V,..."},
        {"out", true, "the run's folder (created)", "DIR"},
        {"resume", false, "continue the run in --out from its checkpoint (parameters from DIR/parameters.toml)"},
        {"quiet", false, "no progress line"},
        {"log-every", true, "also a full progress line every S seconds, kept in a log (what nscd sweep passes its runs)", "S"},
        {"summarize", false, "recompute DIR/summary.toml, the pdf CSVs and the plots of a finished run in --out"},
        {"dump-step", true, "write these steps' local problems as FCLIB files DIR/dumps/step_N.hdf5 (global step numbers)", "N,..."},
        {"no-plots", false, "skip the matplotlib plots (scripts/plot_biaxial.py)"},
        {"help", false, "show this help"},
    };
  }();
  return specs;
}

// A config value as the help shows it: numbers to 15 digits (0.2, not its exact 17).
std::string shown(const std::string& value) {
  char* end = nullptr;
  const double x = std::strtod(value.c_str(), &end);
  if (value.empty() || *end != '\0') return value;
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.15g", x);
  return buf;
}

// Every parameter of every preset, one line per key (the keys of parameters.toml and --set).
std::string presets_table() {
  const std::vector<BiaxialPreset>& presets = biaxial_presets();
  std::vector<Config> configs;
  for (const BiaxialPreset& preset : presets) configs.push_back(biaxial_preset_config(preset.name));
  std::ostringstream out;
  out << "presets:\n";
  for (const BiaxialPreset& preset : presets) out << "  " << preset.name << ": " << preset.summary << "\n";
  char line[160];
  std::snprintf(line, sizeof line, "\n  %-28s", "parameter");
  out << line;
  for (const BiaxialPreset& preset : presets) {
    std::snprintf(line, sizeof line, " %12s", preset.name.c_str());
    out << line;
  }
  out << "\n";
  for (const auto& [key, value] : configs.front().values()) {
    if (key == "preset") continue;
    std::snprintf(line, sizeof line, "  %-28s", key.c_str());
    out << line;
    for (const Config& c : configs) {
      std::snprintf(line, sizeof line, " %12s", shown(c.values().at(key)).c_str());
      out << line;
    }
    out << "\n";
  }
  return out.str();
}

std::string format_duration(double s) {
  char buf[32];
  if (s >= 3600) std::snprintf(buf, sizeof buf, "%dh%02dm", int(s / 3600), int(std::fmod(s, 3600) / 60));
  else if (s >= 60) std::snprintf(buf, sizeof buf, "%dm%02ds", int(s / 60), int(std::fmod(s, 60)));
  else std::snprintf(buf, sizeof buf, "%.0fs", s);
  return buf;
}


// The summary, the pdf CSVs and (unless --no-plots) the plots of a finished run.
std::string summarize_run(const BiaxialParameters& parameters, const std::string& out, bool plots, const char* complete) {
  const std::string check = write_biaxial_summary(parameters, out);
  const std::string plot = "/usr/bin/python3 '" + std::string(NSCD_SOURCE_DIR) + "/scripts/plot_biaxial.py' '" + out +
                           "' > /dev/null";
  if (plots && std::system(plot.c_str()) != 0)
    std::fprintf(stderr, "nscd biaxial: plotting failed (%s); the %s\n", plot.c_str(), complete);
  return check;
}

// --summarize: everything from DIR/parameters.toml of a finished run.
int summarize_command(const cli::Arguments& args, const std::string& out) {
  for (const char* o : {"preset", "eta", "seed", "solver", "tol", "config", "set", "resume", "dump-step", "packing"})
    if (args.has(o)) throw cli::UsageError(std::string("option --") + o + ": --summarize takes everything from " + out + "/parameters.toml");
  const fs::path params = fs::path(out) / "parameters.toml";
  if (!fs::exists(params)) throw cli::UsageError("option --summarize: " + params.string() + " does not exist");
  Config config;
  config.read_file(params.string());
  const BiaxialParameters parameters = BiaxialParameters::from_config(config);
  const std::string check = summarize_run(parameters, out, !args.has("no-plots"), "summary is complete");
  std::printf("nscd biaxial: summary of %s rewritten (summary.toml, pdf_fn.csv, pdf_ft.csv%s); %s\n", out.c_str(),
              args.has("no-plots") ? "" : ", plots/", check.c_str());
  return 0;
}

BiaxialExtras run_extras(const cli::Arguments& args) {
  BiaxialExtras extras;
  if (args.has("dump-step"))
    for (const std::string& text : args.list("dump-step", "")) {
      char* end = nullptr;
      const long long n = std::strtoll(text.c_str(), &end, 10);
      if (text.empty() || *end != '\0' || n < 1)
        throw cli::UsageError("option --dump-step: '" + text + "' is not a step number >= 1");
      extras.dump_steps.push_back(n);
    }
  extras.guard_read = [](const std::string& path, const std::function<void()>& read) { cli::guard_hdf5_read(path, read); };
  return extras;
}

// The run's parameters: a resumed run's DIR/parameters.toml; for a new one the preset,
// the config file, the options and the --set overrides, in that order.
Config run_config(const cli::Arguments& args, const std::string& out, bool resume) {
  Config config;
  if (resume) {
    for (const char* o : {"preset", "eta", "seed", "solver", "tol", "config", "set", "packing"})
      if (args.has(o)) throw cli::UsageError(std::string("option --") + o + ": a resumed run takes its parameters from " + out + "/parameters.toml");
    const fs::path params = fs::path(out) / "parameters.toml";
    if (!fs::exists(params)) throw cli::UsageError("option --resume: " + params.string() + " does not exist");
    if (!fs::exists(fs::path(out) / "checkpoint.h5")) throw cli::UsageError("option --resume: " + out + "/checkpoint.h5 does not exist");
    config.read_file(params.string());
    complete_resumed_config(config);
    return config;
  }
  cli::check_output_folder(out, "out");
  if (fs::exists(fs::path(out) / "checkpoint.h5"))
    throw cli::UsageError("option --out: " + out + " already holds a run (use --resume, or another folder)");
  if (args.has("config")) config.read_file(args.text("config", ""));
  if (args.has("preset")) config.set("preset", args.text("preset", ""));
  if (args.has("eta")) config.set("eta", args.text("eta", ""));
  if (args.has("seed")) config.set("seed", args.text("seed", ""));
  if (args.has("solver")) config.set("solver", args.text("solver", ""));
  if (args.has("tol")) config.set("tolerance", args.text("tol", ""));
  if (args.has("packing")) config.set("packing", args.text("packing", ""));
  if (args.has("set"))
    for (const auto& kv : args.list("set", "")) config.set_from_argument(kv);
  // The packing as an absolute path: parameters.toml says which packing, from wherever it is read.
  if (config.has("packing") && !config.values().at("packing").empty())
    config.set_text("packing", fs::absolute(config.values().at("packing")).lexically_normal().string());
  return config;
}

// parameters.toml: every parameter of the run (the preset's values and the overrides),
// and, as comments, the step solver's options that are the engine's, not parameters.
std::string parameters_toml(const BiaxialParameters& parameters, const Config& config) {
  const SolverOptions solver = biaxial_step_options(parameters).solver_options;
  std::ostringstream out;
  out << "# nscd biaxial: every parameter of this run\n"
      << "# the step solver: tolerance, max_iterations and anderson_memory below, the rest the engine's\n"
      << "# (time_stepping_solver_options): check_every = " << solver.check_every
      << ", nsgs.skip_after = " << solver.nsgs.skip_after << ", nsgs.relaxation = " << number(solver.nsgs.relaxation)
      << "\n"
      << config.to_toml();
  return out.str();
}

// The progress line on stderr: rewritten in place (none with --quiet), and with
// log_every > 0 a newline-terminated line at most every log_every seconds (for a log file:
// nscd sweep's runs write theirs to RUN/log.txt).
std::function<void(const BiaxialProgress&)> progress_line(bool quiet, double eps_q_max, double log_every) {
  return [quiet, eps_q_max, log_every, last_logged = std::chrono::steady_clock::now()](const BiaxialProgress& pr) mutable {
    char line[256];
    if (pr.stage == BiaxialStage::compaction)
      std::snprintf(line, sizeof line, "[compaction] step %lld  nu %.4f", pr.step, pr.solid_fraction);
    else
      std::snprintf(line, sizeof line, "[biaxial] step %lld  eps_q %.4f/%.3f  q/p %.3f  nu %.4f  I %.1e  %.1f steps/s  ETA %s",
                    pr.step, pr.eps_q, eps_q_max, pr.q_over_p, pr.solid_fraction, pr.inertia_number, pr.steps_per_second,
                    format_duration(std::max(0.0, pr.eta_seconds)).c_str());
    if (!quiet) std::fprintf(stderr, "\r%s    ", line);
    const auto now = std::chrono::steady_clock::now();
    if (log_every > 0 && std::chrono::duration<double>(now - last_logged).count() >= log_every) {
      last_logged = now;
      std::fprintf(stderr, quiet ? "%s\n" : "\n%s\n", line);
    }
    std::fflush(stderr);
  };
}

}  // namespace

int biaxial_command(int argc, char** argv) {
  cli::Arguments args(argc, argv, 2, biaxial_options());
  if (args.has("help")) {
    std::cout << "usage: nscd biaxial --preset P --eta E [--seed S] [--solver NAME --tol T] --out DIR [--resume | --summarize]\n\n"
                 "Prepares a packing (geometric deposition, isotropic compaction) and runs the biaxial\n"
                 "compression test of Azema & Radjai (2010). Writes DIR/parameters.toml, DIR/series.csv,\n"
                 "DIR/snapshots/*.h5 and DIR/checkpoint.h5; a killed run continues with --resume.\n\noptions:\n"
              << cli::help_text(biaxial_options()) << "\n"
              << presets_table();
    return 0;
  }
  if (!args.positional().empty()) throw cli::UsageError("unexpected argument '" + args.positional()[0] + "'");
  if (!args.has("out")) throw cli::UsageError("option --out is required");
  const std::string out = args.text("out", "");
  const bool resume = args.has("resume");
  if (args.has("summarize")) return summarize_command(args, out);
  const BiaxialExtras extras = run_extras(args);
  Config config = run_config(args, out, resume);
  const BiaxialParameters parameters = BiaxialParameters::from_config(config);
  if (!resume) {
    if (!parameters.packing.empty()) resolve_packing(parameters);  // before anything is written
    fs::create_directories(out);
    cli::write_text_atomically((fs::path(out) / "parameters.toml").string(), parameters_toml(parameters, config));
  }
  const bool quiet = args.has("quiet");
  const double log_every = args.has("log-every") ? args.positive("log-every", 60.0) : 0.0;
  const BiaxialResult r =
      run_biaxial(parameters, out, resume, progress_line(quiet, parameters.eps_q_max, log_every), extras);
  if (!quiet) std::fprintf(stderr, "\n");
  const char* compaction_note = r.compaction_converged ? "" : " (compaction stopped at its step limit before equilibrium)";
  if (parameters.eps_q_max == 0.0) {
    // Compaction only: the packing for later runs (nscd bench-step --from), no shear to summarize.
    std::printf("nscd biaxial: compaction only (eps_q_max = 0), %lld steps in %s%s; the packing is %s\n", r.steps,
                format_duration(r.seconds).c_str(), compaction_note, (fs::path(out) / "snapshots" / "compacted.h5").c_str());
    return 0;
  }
  const std::string check = summarize_run(parameters, out, !args.has("no-plots"), "data are complete");
  std::printf("nscd biaxial: %lld steps in %s%s; results in %s (summary.toml, series.csv, plots/, snapshots/); %s\n",
              r.steps, format_duration(r.seconds).c_str(), compaction_note, out.c_str(), check.c_str());
  return 0;
}

}  // namespace nscd
