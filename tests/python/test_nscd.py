"""Tests of the Python module nscd (run by ctest: PYTHONPATH has the module, NSCD_CLI is
the nscd command-line tool, NSCD_PROBLEMS the folder of shared FCLIB problems)."""

import json
import os
import subprocess
import threading

import numpy as np
import pytest
import scipy.sparse as sp

import nscd

PROBLEMS = os.environ.get("NSCD_PROBLEMS", "")
CLI = os.environ.get("NSCD_CLI", "")


def shared(name):
    path = os.path.join(PROBLEMS, name)
    if not os.path.exists(path):
        pytest.skip(f"shared problem {name} not found (NSCD_PROBLEMS)")
    return path


def one_contact(dimension=2, q_t=0.5, mu=0.3, W=None):
    """W = I, q = (-1, q_t[, 0]): r_N = 1, sliding with r_T = -mu when |q_t| > mu."""
    q = np.zeros(dimension)
    q[0], q[1] = -1.0, q_t
    return nscd.LocalProblem(W=sp.identity(dimension, format="csc") if W is None else W, q=q, mu=[mu])


def test_solvers_lists_the_registered_backends():
    names = nscd.solvers()
    assert names[0] == "nsgs"
    assert {"nsgs", "fb-newton", "pg", "lemke"} <= set(names)
    assert nscd.solver_info("lemke")["supports_3d"] is False
    assert nscd.__version__.count(".") == 2


@pytest.mark.parametrize("dimension", [2, 3])
@pytest.mark.parametrize("solver", ["nsgs", "fb-newton", "pg"])
def test_hand_built_local_problem_has_the_known_answer(dimension, solver):
    result = nscd.solve(one_contact(dimension), solver=solver, tol=1e-10)
    assert result.report.status == "converged"
    expected = np.zeros(dimension)
    expected[0], expected[1] = 1.0, -0.3
    np.testing.assert_allclose(result.r, expected, atol=1e-8)
    assert result.u[1] == pytest.approx(0.2, abs=1e-8)  # sliding speed
    assert result.v is None


def test_dense_numpy_and_each_scipy_format_give_the_same_problem():
    W = np.array([[2.0, 0.5], [0.5, 1.0]])
    answers = [nscd.solve(one_contact(W=matrix), tol=1e-12).r
               for matrix in (W, sp.csr_matrix(W), sp.coo_matrix(W), sp.csc_matrix(W))]
    for r in answers[1:]:
        np.testing.assert_array_equal(r, answers[0])
    p = one_contact(W=sp.coo_matrix(W))
    assert isinstance(p.W, sp.csc_matrix)
    np.testing.assert_array_equal(p.W.toarray(), W)


def test_hand_built_global_problem_a_disk_resting_on_the_floor():
    # One 2D body (x, y), one contact with the floor: normal along y, tangent along x.
    m, g, h = 2.0, 9.81, 1e-3
    problem = nscd.GlobalProblem(M=sp.diags([m, m]), H=np.array([[0.0, 1.0], [1.0, 0.0]]),
                                 f=np.array([0.0, -m * g * h]), w=np.zeros(2), mu=[0.5])
    result = nscd.solve(problem, solver="nsgs", tol=1e-12)
    assert result.converged
    np.testing.assert_allclose(result.r, [m * g * h, 0.0], atol=1e-14)
    np.testing.assert_allclose(result.v, [0.0, 0.0], atol=1e-14)
    local = problem.reduce()
    np.testing.assert_allclose(local.W.toarray(), np.eye(2) / m)


def test_report_has_status_error_iterations_seconds_and_history_arrays():
    report = nscd.solve(one_contact(), solver="pg", tol=1e-10).report
    history = report.history
    assert set(history) == {"iteration", "seconds", "error"}
    assert len(history["iteration"]) == len(history["error"]) > 0
    assert history["error"].dtype == np.float64 and history["iteration"].dtype.kind == "i"
    assert history["error"][-1] == pytest.approx(report.error, rel=1e-6) or report.error <= 1e-10
    assert report.iterations >= 1 and report.seconds >= 0.0 and report.message


def test_errors_are_python_exceptions_with_the_library_message():
    with pytest.raises(ValueError, match=r'unknown solver "nsg" \(registered: nsgs'):
        nscd.solve(one_contact(), solver="nsg")
    with pytest.raises(ValueError, match="lemke does not support 3D"):
        nscd.solve(one_contact(3), solver="lemke")
    with pytest.raises(ValueError, match="q has 3 entries, expected 2"):
        nscd.LocalProblem(W=np.eye(2), q=np.zeros(3), mu=[0.3], dimension=2)
    with pytest.raises(ValueError, match="tolerance"):
        nscd.solve(one_contact(), tol=-1.0)
    with pytest.raises(ValueError, match="warm_start has 5 entries"):
        nscd.solve(one_contact(), warm_start=np.zeros(5))
    with pytest.raises(TypeError, match="nsgs has no option 'relax'"):
        nscd.solve(one_contact(), relax=1.0)
    with pytest.raises(nscd.FclibError, match="no_such_file.hdf5"):
        nscd.read_fclib("no_such_file.hdf5")


def test_on_evaluation_sees_each_iterate_and_can_stop_the_solve():
    rng = np.random.default_rng(3)
    B = rng.standard_normal((16, 16))
    W = B @ B.T / 16 + np.eye(16)
    q = np.tile([-1.0, 0.3], 8) + 0.1 * rng.standard_normal(16)
    p = nscd.LocalProblem(W=W, q=q, mu=[0.3] * 8, dimension=2)
    seen = []

    def callback(iteration, error, r):
        seen.append((iteration, error, np.array(r)))
        return len(seen) == 3  # stop at the third evaluation

    result = nscd.solve(p, solver="pg", tol=1e-300, max_iter=1000, check_every=1, on_evaluation=callback)
    assert result.report.status == "stopped" and len(seen) == 3
    for iteration, error, r in seen:
        assert r.shape == (16,)
        assert nscd.local_error(p, r) == pytest.approx(error, rel=1e-9)
    # A callback returning None never stops; None as the option means no callback.
    quiet = nscd.solve(p, solver="nsgs", tol=1e-10, on_evaluation=lambda i, e, r: None)
    assert quiet.converged
    assert nscd.solve(p, solver="nsgs", tol=1e-10, on_evaluation=None).converged
    with pytest.raises(TypeError, match="on_evaluation must be callable"):
        nscd.solve(p, on_evaluation=3)


def test_backend_options_by_name_reach_the_backend():
    p = one_contact()
    plain = nscd.solve(p, solver="nsgs", tol=1e-12, relaxation=0.5, sweep="backward", anderson_memory=0)
    default = nscd.solve(p, solver="nsgs", tol=1e-12)
    assert plain.converged and default.converged
    assert plain.report.iterations > default.report.iterations  # under-relaxed: slower
    assert nscd.solve(p, solver="fb-newton", linear_solver="umfpack").converged
    # ipm's options too, in 2D and 3D: a step fraction of one half takes more iterations.
    for d in (2, 3):
        q = one_contact(d)
        full = nscd.solve(q, solver="ipm", tol=1e-10)
        halved = nscd.solve(q, solver="ipm", tol=1e-10, step_fraction=0.5)
        assert full.converged and halved.converged
        assert halved.report.iterations > full.report.iterations
    with pytest.raises(ValueError, match="ipm.step_fraction"):
        nscd.solve(p, solver="ipm", step_fraction=1.5)


def test_a_solver_object_re_solves_with_a_new_q_and_a_warm_start():
    solver = nscd.Solver("nsgs", tol=1e-10)
    p = one_contact()
    r = None
    for q_t in (0.1, 0.2, 0.5, -0.5):
        q = p.q
        q[1] = q_t
        p.q = q
        result = solver.solve(p, warm_start=r)
        r = result.r
        assert result.converged
        assert r[1] == pytest.approx(-q_t if abs(q_t) <= 0.3 else -0.3 * np.sign(q_t), abs=1e-9)
    assert solver.solve(p, warm_start=r).report.iterations <= 1


def test_write_and_read_fclib_round_trip(tmp_path):
    p = one_contact(3)
    result = nscd.solve(p)
    for storage in ("csc", "csr", "triplet"):
        path = str(tmp_path / f"one_{storage}.hdf5")
        nscd.write_fclib(path, p, solution=result, storage=storage)
        f = nscd.read_fclib(path)
        assert f.kind == "local" and f.dimension == 3 and f.contacts == 1
        np.testing.assert_array_equal(f.problem.W.toarray(), p.W.toarray())
        np.testing.assert_array_equal(f.solution.r, result.r)
    with pytest.raises(ValueError, match="storage"):
        nscd.write_fclib(str(tmp_path / "x.hdf5"), p, storage="dense")


def test_solves_release_the_gil():
    # Two solves in threads on a problem that takes a while: both finish with the same answer.
    f = nscd.read_fclib(shared("fc2d_granularflowonwall_02020_00213.hdf5"))
    results = [None, None]

    def work(k):
        results[k] = nscd.solve(f, solver="nsgs", tol=1e-6)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    np.testing.assert_array_equal(results[0].r, results[1].r)


CASES = [
    ("Capsules-i125-1213.hdf5", "nsgs"), ("Capsules-i125-1213.hdf5", "fb-newton"),
    ("Capsules-i125-1213.hdf5", "pg"),
    ("Box_Stacks-i0122-82-5.hdf5", "nsgs"), ("Box_Stacks-i0122-82-5.hdf5", "fb-newton"),
    ("fc2d_granularflowonwall_00667_00000.hdf5", "nsgs"),
    ("gfc2d_granularflowonwall_00069_00350.hdf5", "nsgs"), ("gfc2d_granularflowonwall_00069_00350.hdf5", "lemke"),
    ("FC2D_SliderCrankLagrangian00000.hdf5", "nsgs"), ("FC2D_SliderCrankLagrangian00000.hdf5", "nlopt"),
    ("fc2d_granularflowonwall_02020_00213.hdf5", "nsgs"), ("fc2d_granularflowonwall_02020_00213.hdf5", "fb-newton"),
]


@pytest.mark.parametrize("name,solver", CASES)
def test_python_solve_matches_the_cli(tmp_path, name, solver):
    if not CLI:
        pytest.skip("NSCD_CLI is not set")
    if solver not in nscd.solvers():
        pytest.skip(f"{solver} is not built")
    path = shared(name)
    out = str(tmp_path / "solution.hdf5")
    run = subprocess.run([CLI, "solve", path, "--solver", solver, "--tol", "1e-6", "--out", out],
                         capture_output=True, text=True)
    assert run.returncode in (0, 3), run.stderr
    line = json.loads(run.stdout.strip().splitlines()[-1])
    cli_r = nscd.read_fclib(out).solution.r

    f = nscd.read_fclib(path)
    result = nscd.solve(f, solver=solver, tol=1e-6)
    assert result.report.status == line["status"]
    assert result.report.iterations == line["iterations"]
    assert result.report.error == pytest.approx(line["error"], rel=1e-9, abs=1e-300)
    np.testing.assert_allclose(result.r, cli_r, rtol=0, atol=1e-12 * max(1.0, np.abs(cli_r).max()))
    assert (result.v is not None and len(result.v) == f.problem.dofs) if f.kind == "global" else result.v is None


def test_a_verlet_skin_changes_no_bit_of_a_falling_pile(tmp_path):
    def pile():
        bodies = nscd.Bodies()
        for k in range(12):
            bodies.add_rcr(x=1.5e-3 + 2.6e-3 * (k % 4), y=1.5e-3 + 2.6e-3 * (k // 4), theta=0.3 * k,
                           cap_radius=0.6e-3, half_length=0.5e-3, density=2600.0)
        bodies.add_wall(-2e-3, -1e-3, 14e-3, -1e-3, 2e-3)
        bodies.add_wall(-1e-3, -2e-3, -1e-3, 14e-3, 2e-3)
        bodies.add_wall(11e-3, -2e-3, 11e-3, 14e-3, 2e-3)
        return bodies
    runs = []
    for skin in (0.0, 3e-4):
        options = nscd.StepOptions()
        options.alert_distance = 1e-4
        options.verlet_skin = skin
        simulation = nscd.Simulation(pile(), options)
        simulation.run(600)
        runs.append(simulation)
    plain, listed = runs
    assert listed.options.verlet_skin == 3e-4
    assert len(listed.contacts) >= 12
    np.testing.assert_array_equal(listed.bodies.x, plain.bodies.x)
    np.testing.assert_array_equal(listed.bodies.theta, plain.bodies.theta)
    np.testing.assert_array_equal(listed.contacts.rn, plain.contacts.rn)
    path = str(tmp_path / "listed.h5")
    nscd.write_snapshot(path, listed, {})
    restored, _ = nscd.read_snapshot(path)
    assert restored.options.verlet_skin == 3e-4


def test_engine_drops_disks_in_a_box_and_snapshots_round_trip(tmp_path):
    bodies = nscd.Bodies()
    for k in range(6):
        bodies.add_disk(x=1.5e-3 + 2.5e-3 * (k % 3), y=1.5e-3 + 2.5e-3 * (k // 3), radius=1e-3, density=2600.0)
    weight = 9.81 * bodies.mass.sum()
    floor = bodies.add_wall(-2e-3, -1e-3, 10e-3, -1e-3, 2e-3)
    bodies.add_wall(-1e-3, -2e-3, -1e-3, 10e-3, 2e-3)
    bodies.add_wall(8.5e-3, -2e-3, 8.5e-3, 10e-3, 2e-3)
    options = nscd.StepOptions()
    options.alert_distance = 2e-4
    simulation = nscd.Simulation(bodies, options)
    report = simulation.run(2500)
    assert report.solver.status == "converged"
    assert len(simulation.contacts) >= 6
    forces = simulation.contact_forces()
    assert -forces["fy"][[floor, floor + 1, floor + 2]].sum() == pytest.approx(weight, rel=1e-3)
    assert nscd.kinetic_energy(simulation.bodies) < 1e-9 * weight
    path = str(tmp_path / "snapshot.h5")
    nscd.write_snapshot(path, simulation, {"case": "box"})
    restored, metadata = nscd.read_snapshot(path)
    assert metadata == {"case": "box"}
    np.testing.assert_array_equal(restored.bodies.y, simulation.bodies.y)
    a, b = simulation.step(), restored.step()
    assert a.solver.iterations == b.solver.iterations
    np.testing.assert_array_equal(restored.bodies.y, simulation.bodies.y)
    with pytest.raises(nscd.SnapshotError):
        nscd.read_snapshot(str(tmp_path / "missing.h5"))
