#pragma once
// `nscd sweep`: biaxial runs over a range of eta (and seeds) as parallel processes, on
// one machine or, under mpirun / srun, over the ranks of an MPI job; then the comparison
// with the paper (scripts/sweep_report.py).
namespace nscd {
int sweep_command(int argc, char** argv);

// In a process that `nscd sweep` started for one run: asks the kernel to kill this
// process (SIGKILL) when the sweep that started it dies, and exits at once if it
// already has. Does nothing in a process started otherwise.
void exit_with_parent_if_asked();
}
