// Compiled into every target that links nscd::nlopt (the target's INTERFACE_SOURCES,
// solvers/CMakeLists.txt): a reference to the nlopt backend's registry entry from the
// program's own objects. The registry refers to it only weakly (solvers/solver.cpp), and
// a linker keeps a shared library, under --as-needed, only for a strong reference from
// the program; this one keeps libnscd_nlopt.so, as --undefined does a static archive's
// member, and the registry then lists nlopt.
namespace nscd {
struct SolverEntry;
}
extern "C" const nscd::SolverEntry* nscd_nlopt_solver_entry();

namespace {
[[gnu::used]] const nscd::SolverEntry* (*const nlopt_backend_anchor)() = &nscd_nlopt_solver_entry;
}
