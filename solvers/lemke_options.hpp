#pragma once
// The options of the lemke backend (solvers/lemke.cpp): SolverOptions::lemke, of type
// SolverOptions::Lemke. Defined and checked with the backend; ignored by the others.

#include <string>

#pragma GCC visibility push(default)  // the public API (built with -fvisibility=hidden)
namespace nscd {

struct LemkeOptions {
  // Relative round-off threshold of the pivoting: entries of the entering column at or
  // below it (times the column's largest magnitude) are not pivots, and lexicographic
  // ratios closer than it (relative to the key column's magnitude) are ties.
  double zero_tolerance = 1e-12;         // dimensionless, in (0, 1e-3]

  // Empty if valid, else one line naming the option (lemke.field) and what is wrong.
  std::string validate() const;
};

}  // namespace nscd
#pragma GCC visibility pop
