#pragma once
// The nsgs command-line flags shared by `nscd solve` and `nscd bench-step`: one list of
// specs (their help shows the caller's defaults) and one parser that overrides only the
// flags given, so each command keeps its own defaults (standalone solves or the engine's).

#include "experiments/cli/cli.hpp"
#include "solvers/options.hpp"

#include <vector>

namespace nscd::cli {

// --relaxation, --anderson, --anderson-growth, --sweep, --seed, --skip-after,
// --step-rule, --projection-steps; the help text quotes `defaults`.
std::vector<OptionSpec> nsgs_flag_specs(const SolverOptions::Nsgs& defaults);

// Sets the fields of `nsgs` whose flags are in `args`; throws UsageError naming the flag
// when a value is not valid.
void apply_nsgs_flags(const Arguments& args, SolverOptions::Nsgs& nsgs);

// --threads N (0 = OMP_NUM_THREADS if set, else 1), for the commands that solve or
// step; the help quotes `defaults` (the command's SolverOptions::threads), and
// threads_flag() reads it (that default when not given), throwing UsageError when N < 0.
OptionSpec threads_flag_spec(int defaults);
int threads_flag(const Arguments& args, int defaults);

}  // namespace nscd::cli
