// nscd: the command-line entry point. Each subcommand lives in experiments/cli/ (the
// benchmarks' in experiments/bench/).
// Exit codes: 0 success, 2 bad input (one line on stderr), 3 a solver that did not
// converge, 1 an unexpected internal error.

#include "contact/snapshot.hpp"
#include "experiments/bench/bench_command.hpp"
#include "experiments/bench/bench_step_command.hpp"
#include "experiments/cli/biaxial_command.hpp"
#include "experiments/cli/cli.hpp"
#include "experiments/cli/drop_command.hpp"
#include "experiments/cli/perturb_command.hpp"
#include "experiments/cli/solve_command.hpp"
#include "experiments/cli/stress_command.hpp"
#include "experiments/cli/sweep_command.hpp"
#include "experiments/granular/input_error.hpp"
#include "formulation/fclib.hpp"
#include "solvers/solver.hpp"

#include <cstring>
#include <exception>
#include <iostream>

namespace {

void print_help() {
  std::cout <<
      "nscd: non-smooth contact dynamics for granular materials\n\n"
      "usage: nscd COMMAND [options]     (nscd COMMAND --help for its options)\n\n"
      "commands:\n"
      "  solve PROBLEM.hdf5   solve one FCLIB problem (local or global, 2D or 3D) with one backend\n"
      "  biaxial              the biaxial compression test of Azema & Radjai (2010) on one packing\n"
      "  sweep                biaxial runs over eta (parallel), then the comparison with the paper\n"
      "  bench PROBLEMS...    run time against error: every solver, problem and tolerance; CSV, plots\n"
      "  bench-step           the engine's cost per particle and step, by phase; shortcuts vs general path\n"
      "  drop                 particles dropped into a box under gravity: snapshots and a picture of the pile\n"
      "  perturb PROBLEM.hdf5 a perturbed copy of a problem (friction scaled, q or f, w noised), guess kept\n"
      "  stress               every backend on families of hard hand-made local problems; honesty checks\n"
      "  solvers              list the registered backends\n"
      "  help                 this text\n";
}

int list_solvers() {
  for (const auto& e : nscd::solver_registry())
    std::cout << e.name << (e.supports_2d ? "  2D" : "    ") << (e.supports_3d ? " 3D" : "   ") << "  "
              << e.description << '\n';
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  nscd::exit_with_parent_if_asked();
  if (argc < 2) {
    print_help();
    return 2;
  }
  const std::string command = argv[1];
  try {
    if (command == "--help" || command == "-h" || command == "help") {
      print_help();
      return 0;
    }
    if (command == "solve") return nscd::solve_command(argc, argv);
    if (command == "bench") return nscd::bench_command(argc, argv);
    if (command == "biaxial") return nscd::biaxial_command(argc, argv);
    if (command == "sweep") return nscd::sweep_command(argc, argv);
    if (command == "bench-step") return nscd::bench_step_command(argc, argv);
    if (command == "drop") return nscd::drop_command(argc, argv);
    if (command == "perturb") return nscd::perturb_command(argc, argv);
    if (command == "stress") return nscd::stress_command(argc, argv);
    if (command == "solvers") return list_solvers();
    std::cerr << "nscd: unknown command '" << command << "' (see nscd --help)\n";
    return 2;
  } catch (const nscd::cli::UsageError& e) {
    std::cerr << "nscd " << command << ": " << e.what() << '\n';
    return 2;
  } catch (const nscd::InputError& e) {  // bad input to the granular science (parameters, run folders)
    std::cerr << "nscd " << command << ": " << e.what() << '\n';
    return 2;
  } catch (const nscd::FclibError& e) {
    std::cerr << "nscd " << command << ": " << e.what() << '\n';
    return 2;
  } catch (const nscd::SnapshotError& e) {  // an unreadable or inconsistent snapshot / checkpoint
    std::cerr << "nscd " << command << ": " << e.what() << '\n';
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "nscd " << command << ": internal error: " << e.what() << '\n';
    return 1;
  }
}
