"""nscd: frictional contact problems, their solvers and a 2D granular engine.

    import nscd, numpy as np, scipy.sparse as sp
    problem = nscd.LocalProblem(W=sp.identity(2, format="csc"), q=np.array([-1.0, 0.5]), mu=[0.3])
    result = nscd.solve(problem, solver="nsgs", tol=1e-10)
    result.r, result.u, result.report.status, result.report.history["error"]

Problems are built from numpy arrays and scipy.sparse (or dense) matrices, local
(u = W r + q) or global (M v = H r + f, u = H^T v + w), in 2D or 3D; components per
contact are ordered normal first. Bad input raises ValueError with the library's
message; FCLIB files raise FclibError. Solves release the GIL.
"""

import numpy as _np

from ._nscd import (Bodies, ContactSolver as _ContactSolver, Contacts, FclibError, FclibFile, GlobalProblem,
                    LinearSolver, LocalProblem, NsgsStepRule, ShapeKind, Simulation, SnapshotError, Solution,
                    SolverOptions, SolverReport, StepOptions, StepReport, SweepOrder, __version__, kinetic_energy,
                    local_error, read_fclib, read_snapshot, solver_info, solvers, unsupported_reason,
                    write_snapshot)
from . import _nscd

__all__ = ["Bodies", "Contacts", "FclibError", "FclibFile", "GlobalProblem", "LocalProblem", "Result",
           "Simulation", "SnapshotError", "Solution", "Solver", "SolverOptions", "SolverReport", "StepOptions",
           "StepReport", "kinetic_energy", "local_error", "options", "read_fclib", "read_snapshot", "solve",
           "solver_info", "solvers", "unsupported_reason", "write_fclib", "write_snapshot", "__version__"]

# The options sub-struct each backend reads (SolverOptions.<field>).
_BACKEND_OPTIONS = {"nsgs": "nsgs", "fb-newton": "fb_newton", "lemke": "lemke", "nlopt": "nlopt", "pg": "pg",
                    "ipm": "ipm"}
_ENUMS = {"sweep": SweepOrder, "step_rule": NsgsStepRule, "linear_solver": LinearSolver}
_COMMON = ("check_every", "verbosity", "record_history")


def _fields(obj):
    return sorted(name for name in dir(obj) if not name.startswith("_") and not callable(getattr(obj, name)))


def options(solver="nsgs", tol=1e-8, max_iter=10000, time_limit=None, **backend_options):
    """SolverOptions for `solver`, from the options `nscd solve` uses (the library's
    defaults with check_every = 25): tolerance, iteration cap, wall-time limit (s) and the
    backend's own options by name (e.g. relaxation=1.2, anderson_memory=0 for nsgs;
    linear_solver="umfpack" for fb-newton), or check_every, verbosity, record_history, and
    on_evaluation: f(iteration, error, r) called at each error evaluation, a true result
    stops the solve (status "stopped")."""
    o = _nscd.standalone_solver_options()  # as `nscd solve`: check_every = 25
    o.tolerance = float(tol)
    o.max_iterations = int(max_iter)
    if time_limit is not None:
        o.time_limit = float(time_limit)
    sub = getattr(o, _BACKEND_OPTIONS[solver]) if solver in _BACKEND_OPTIONS else None
    for key, value in backend_options.items():
        if key == "on_evaluation":
            # f(iteration, error, r) -> truthy to stop (status 'stopped'), as scipy's callbacks
            if value is not None and not callable(value):
                raise TypeError("on_evaluation must be callable as f(iteration, error, r) or None")
            o.on_evaluation = None if value is None else (lambda i, e, r, f=value: bool(f(i, e, r)))
            continue
        if key in _COMMON:
            setattr(o, key, value)
            continue
        if sub is None or not hasattr(sub, key) or key.startswith("_"):
            known = (_fields(sub) if sub is not None else []) + list(_COMMON)
            raise TypeError(f"{solver} has no option '{key}' (its options: {', '.join(known)})")
        if key in _ENUMS and isinstance(value, str):
            members = _ENUMS[key].__members__
            if value not in members:
                raise ValueError(f"{key} must be one of {', '.join(members)} (got '{value}')")
            value = members[value]
        setattr(sub, key, value)
    message = o.validate()
    if message:
        raise ValueError(message)
    return o


def _problem(problem):
    if isinstance(problem, FclibFile):
        return problem.problem
    if not isinstance(problem, (LocalProblem, GlobalProblem)):
        raise TypeError(f"expected nscd.LocalProblem, nscd.GlobalProblem or nscd.FclibFile, got {type(problem).__name__}")
    return problem


def _warm(warm_start, size):
    if warm_start is None:
        return _np.empty(0)
    r = _np.asarray(warm_start, dtype=float).reshape(-1)
    if r.size != size:
        raise ValueError(f"warm_start has {r.size} entries, the problem has {size}")
    return r


class Result:
    """One solve: r, u (d * contacts), v (dofs, global problems; None for local ones)
    and the report (status, error, iterations, seconds, history)."""

    def __init__(self, result, is_global):
        self.r = result.solution.r
        self.u = result.solution.u
        self.v = result.solution.v if is_global else None
        self.report = result.report

    @property
    def converged(self):
        return self.report.converged

    def __repr__(self):
        return f"<nscd.Result {self.report!r}>"


class Solver:
    """A backend set up once and solved many times (the time-stepping use: a new q per
    solve, warm-started from the last r). Options as for options()."""

    def __init__(self, solver="nsgs", tol=1e-8, max_iter=10000, time_limit=None, **backend_options):
        self._solver = _ContactSolver(solver, options(solver, tol, max_iter, time_limit, **backend_options))

    @property
    def name(self):
        return self._solver.name

    def solve(self, problem, warm_start=None):
        problem = _problem(problem)
        warm = _warm(warm_start, problem.size)
        if isinstance(problem, GlobalProblem):
            return Result(self._solver.solve_global(problem, warm), True)
        return Result(self._solver.solve_local(problem, warm), False)


def solve(problem, solver="nsgs", tol=1e-8, max_iter=10000, warm_start=None, time_limit=None, **backend_options):
    """Solves a LocalProblem, GlobalProblem or FclibFile with a registered backend
    (solvers()); returns a Result. Raises ValueError on an unknown backend, invalid
    options or a problem the backend does not take."""
    return Solver(solver, tol, max_iter, time_limit, **backend_options).solve(problem, warm_start)


def write_fclib(path, problem, solution=None, guesses=(), storage="csc"):
    """Writes a problem (and optionally a Solution or Result as /solution, and guesses)
    as an FCLIB file, atomically. storage: "csc", "csr" or "triplet"."""
    if storage not in ("csc", "csr", "triplet"):
        raise ValueError(f"storage must be csc, csr or triplet (got '{storage}')")
    problem = _problem(problem)

    def as_solution(s):
        if s is None or isinstance(s, Solution):
            return s
        if isinstance(s, Result):
            return Solution(s.r, s.u, s.v if s.v is not None else _np.empty(0))
        raise TypeError("solution must be an nscd.Solution or nscd.Result")

    guesses = [as_solution(g) for g in guesses]
    if isinstance(problem, GlobalProblem):
        _nscd._write_fclib_global(path, problem, as_solution(solution), guesses, storage)
    else:
        _nscd._write_fclib_local(path, problem, as_solution(solution), guesses, storage)
