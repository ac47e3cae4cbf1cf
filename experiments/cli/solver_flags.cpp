#include "experiments/cli/solver_flags.hpp"

#include <sstream>

namespace nscd::cli {

namespace {

using cli::number;

SweepOrder parse_sweep(const std::string& s) {
  SweepOrder order = SweepOrder::forward;
  if (!parse_sweep_order(s, order))
    throw UsageError("option --sweep: '" + s + "' is not one of forward, backward, symmetric, shuffled, coloured, domains");
  return order;
}

}  // namespace

std::vector<OptionSpec> nsgs_flag_specs(const SolverOptions::Nsgs& d) {
  const std::string anderson = d.anderson_memory == 0 ? "0: off" : std::to_string(d.anderson_memory);
  return {
      {"relaxation", true, "nsgs: over-relaxation omega in (0, 2) (default " + number(d.relaxation) + ")", "W"},
      {"anderson", true, "nsgs: Anderson acceleration memory, sweeps (default " + anderson + ")", "M"},
      {"anderson-growth", true,
       "nsgs: clear the Anderson memory when the sweep change grows this many times (default " +
           number(d.anderson_restart_growth) + ")",
       "G"},
      {"sweep", true,
       std::string("nsgs: forward | backward | symmetric | shuffled | coloured | domains (the last two in parallel) (default ") + sweep_order_name(d.sweep) + ")",
       "ORDER"},
      {"seed", true, "nsgs: seed of the shuffled sweep (default " + std::to_string(d.seed) + ")", "S"},
      {"domains", true, "nsgs: ranges of contacts of the domains sweep (default " + std::to_string(d.domains) + ")", "K"},
      {"skip-after", true,
       "nsgs: skip a contact whose impulse stayed 0 for K updates (default " + std::to_string(d.skip_after) +
           (d.skip_after == 0 ? ": never)" : ")"),
       "K"},
      {"step-rule", true,
       std::string("nsgs: per-contact update exact | spectral | trace | normal (default ") +
           step_rule_name(d.step_rule) + ")",
       "RULE"},
      {"pair-correlation", true,
       "nsgs: update two contacts jointly and exactly when their normal rows of W correlate above C, "
       "2D, sequential sweeps (default " +
           number(d.pair_correlation) + (d.pair_correlation == 0.0 ? ": off)" : ")"),
       "C"},
      {"projection-steps", true,
       "nsgs: projected steps per contact update for a step rule (default " + std::to_string(d.projection_steps) +
           ")",
       "K"},
  };
}

void apply_nsgs_flags(const Arguments& args, SolverOptions::Nsgs& nsgs) {
  if (args.has("relaxation")) nsgs.relaxation = args.real("relaxation", nsgs.relaxation);
  if (args.has("anderson")) nsgs.anderson_memory = args.integer("anderson", nsgs.anderson_memory, 0);
  if (args.has("anderson-growth"))
    nsgs.anderson_restart_growth = args.real("anderson-growth", nsgs.anderson_restart_growth);
  if (args.has("sweep")) nsgs.sweep = parse_sweep(args.text("sweep", ""));
  if (args.has("seed")) nsgs.seed = static_cast<std::uint64_t>(args.integer("seed", 1, 0));
  if (args.has("domains")) nsgs.domains = args.integer("domains", nsgs.domains, 1);
  if (args.has("skip-after")) nsgs.skip_after = args.integer("skip-after", nsgs.skip_after, 0);
  if (args.has("step-rule")) {
    const std::string rule = args.text("step-rule", "");
    if (!parse_step_rule(rule, nsgs.step_rule))
      throw UsageError("option --step-rule: '" + rule + "' is not one of exact, spectral, trace, normal");
  }
  if (args.has("pair-correlation")) nsgs.pair_correlation = args.real("pair-correlation", nsgs.pair_correlation);
  if (args.has("projection-steps"))
    nsgs.projection_steps = args.integer("projection-steps", nsgs.projection_steps, 1);
}

}  // namespace nscd::cli

namespace nscd::cli {

OptionSpec threads_flag_spec(int defaults) {
  return {"threads", true,
          "threads of the solve (and of the engine's steps): 0 = OMP_NUM_THREADS if set, else 1 (default " +
              std::to_string(defaults) + ")",
          "N"};
}

int threads_flag(const Arguments& args, int defaults) { return args.integer("threads", defaults, 0); }

}  // namespace nscd::cli
