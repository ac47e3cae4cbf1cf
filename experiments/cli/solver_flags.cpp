#include "experiments/cli/solver_flags.hpp"

#include <sstream>

namespace nscd::cli {

namespace {

std::string number(double x) {
  std::ostringstream s;
  s << x;
  return s.str();
}

SweepOrder parse_sweep(const std::string& s) {
  if (s == "forward") return SweepOrder::forward;
  if (s == "backward") return SweepOrder::backward;
  if (s == "symmetric") return SweepOrder::symmetric;
  if (s == "shuffled") return SweepOrder::shuffled;
  throw UsageError("option --sweep: '" + s + "' is not one of forward, backward, symmetric, shuffled");
}

const char* sweep_order_name(SweepOrder order) {
  switch (order) {
    case SweepOrder::forward: return "forward";
    case SweepOrder::backward: return "backward";
    case SweepOrder::symmetric: return "symmetric";
    case SweepOrder::shuffled: return "shuffled";
  }
  return "?";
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
       std::string("nsgs: forward | backward | symmetric | shuffled (default ") + sweep_order_name(d.sweep) + ")",
       "ORDER"},
      {"seed", true, "nsgs: seed of the shuffled sweep (default " + std::to_string(d.seed) + ")", "S"},
      {"skip-after", true,
       "nsgs: skip a contact whose impulse stayed 0 for K updates (default " + std::to_string(d.skip_after) +
           (d.skip_after == 0 ? ": never)" : ")"),
       "K"},
      {"step-rule", true,
       std::string("nsgs: per-contact update exact | spectral | trace | normal (default ") +
           step_rule_name(d.step_rule) + ")",
       "RULE"},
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
  if (args.has("skip-after")) nsgs.skip_after = args.integer("skip-after", nsgs.skip_after, 0);
  if (args.has("step-rule")) {
    const std::string rule = args.text("step-rule", "");
    if (!parse_step_rule(rule, nsgs.step_rule))
      throw UsageError("option --step-rule: '" + rule + "' is not one of exact, spectral, trace, normal");
  }
  if (args.has("projection-steps")) nsgs.projection_steps = args.integer("projection-steps", 1, 1);
}

}  // namespace nscd::cli
