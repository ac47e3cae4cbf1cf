#pragma once
// `nscd bench`: run time against error for every (problem, solver, tolerance).
namespace nscd {
int bench_command(int argc, char** argv);  // argv[1] = "bench"
}
