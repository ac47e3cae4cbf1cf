#pragma once
// `nscd solve`: one FCLIB problem, one backend, one JSON line.
namespace nscd {
int solve_command(int argc, char** argv);  // argv[0] = "nscd", argv[1] = "solve"
}
